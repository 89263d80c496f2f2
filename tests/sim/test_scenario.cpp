// The shipped scenarios and trajectory files pass the before-motion
// verification (control/trajectory_verify.hpp) on the rigs they are meant
// for, at the control period, over the duration they run; a scenario on a
// rig it does not fit is refused with the first offending time.
#include "sim/scenario.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "app/scenario_choice.hpp"
#include "control/trajectory_verify.hpp"
#include "loader/config.hpp"

namespace cdpr {
namespace {

const std::filesystem::path kSource = CDPR_SOURCE_DIR;
constexpr double kControlPeriod_s = 1e-3;  // 1 kHz, the shipped rate

TrajectoryVerdict verify(const RigModel& model, const Scenario& sc) {
  return verify_trajectory(model, *sc.trajectory, sc.duration_s, kControlPeriod_s);
}

TEST(ShippedScenarios, EveryNamedScenarioPassesVerificationOnThePaperRig) {
  const RigConfig cfg = load_rig_config(kSource / "config/paper.yaml");
  for (const std::string& name : scenario_names()) {
    SCOPED_TRACE(name);
    const Scenario sc = make_scenario(name, cfg.model);
    const TrajectoryVerdict v = verify(cfg.model, sc);
    EXPECT_TRUE(v.ok) << v.message;
    EXPECT_GT(v.samples, static_cast<long long>(sc.duration_s / kControlPeriod_s));
  }
}

TEST(ShippedScenarios, BoxTuningScenariosPassVerificationOnTheRealisticRig) {
  // tune-box-* are scaled to each rig's workspace and limits: they must be
  // references the rig accepts (the tuner never sees a refused one).
  const RigConfig cfg = load_rig_config(kSource / "config/realistic.yaml");
  for (const char* name : {"tune-box-lissajous", "tune-box-steps"}) {
    SCOPED_TRACE(name);
    const Scenario sc = make_scenario(name, cfg.model);
    const TrajectoryVerdict v = verify(cfg.model, sc);
    EXPECT_TRUE(v.ok) << v.message;
    EXPECT_GT(v.min_tension_N, cfg.model.tension_min_N);
  }
}

TEST(ShippedScenarios, CornersCsvPassesVerificationOnTheRealisticRig) {
  const RigConfig cfg = load_rig_config(kSource / "config/realistic.yaml");
  const Scenario sc = choose_scenario("csv", cfg.model, kSource / "config/trajectories/realistic_corners.csv");
  const TrajectoryVerdict v = verify(cfg.model, sc);
  EXPECT_TRUE(v.ok) << v.message;
}

TEST(ShippedScenarios, PaperReferencesStayWellInsideTheTensionBoundsOfThePaperRig) {
  const RigConfig cfg = load_rig_config(kSource / "config/paper.yaml");
  for (const char* name : {"paper", "paper-smooth"}) {
    SCOPED_TRACE(name);
    const TrajectoryVerdict v = verify(cfg.model, make_scenario(name, cfg.model));
    ASSERT_TRUE(v.ok) << v.message;
    EXPECT_GT(v.min_tension_N, cfg.model.tension_min_N);
    EXPECT_LT(v.max_tension_N, 0.1 * cfg.model.tension_max_N);
  }
}

TEST(ShippedScenarios, SquareLoopCsvPassesVerificationOnThePaperRig) {
  const RigConfig cfg = load_rig_config(kSource / "config/paper.yaml");
  const Scenario sc = choose_scenario("csv", cfg.model, kSource / "config/trajectories/square.csv");
  const TrajectoryVerdict v = verify(cfg.model, sc);
  EXPECT_TRUE(v.ok) << v.message;
}

TEST(ShippedScenarios, RealisticLoopCsvAndHoldPassVerificationOnTheRealisticRig) {
  const RigConfig cfg = load_rig_config(kSource / "config/realistic.yaml");
  const Scenario loop = choose_scenario("csv", cfg.model, kSource / "config/trajectories/realistic_loop.csv");
  const TrajectoryVerdict v_loop = verify(cfg.model, loop);
  EXPECT_TRUE(v_loop.ok) << v_loop.message;
  EXPECT_LE(v_loop.max_tension_N, cfg.model.tension_max_N);
  const TrajectoryVerdict v_hold = verify(cfg.model, make_scenario("hold", cfg.model));
  EXPECT_TRUE(v_hold.ok) << v_hold.message;
}

TEST(ShippedScenarios, PaperSmoothOnTheRealisticRigIsRefusedAtItsFirstLimitViolation) {
  // The paper's sinusoid spans x in [-1, 3] m at up to pi m/s; the realistic
  // rig allows 1.5 m/s in a box ending at x = 1.2 m. The move into it is too
  // fast before it leaves the box; check_trajectory agrees on the instant.
  const RigConfig cfg = load_rig_config(kSource / "config/realistic.yaml");
  const RigModel& m = cfg.model;
  const Scenario sc = make_scenario("paper-smooth", m);
  const TrajectoryVerdict v = verify(m, sc);
  ASSERT_FALSE(v.ok);
  EXPECT_EQ(v.reason, TrajectoryViolation::kSpeedAboveLimit) << v.message;
  const TrajectoryLimits lim{m.workspace_min_m, m.workspace_max_m, m.max_speed_mps, m.max_accel_mps2};
  const TrajectoryCheck c = check_trajectory(*sc.trajectory, lim, 0.0, sc.duration_s, kControlPeriod_s);
  EXPECT_STREQ(c.reason, "speed above limit");
  EXPECT_EQ(v.first_bad_time_s, c.first_bad_time_s);
  EXPECT_LT(v.first_bad_time_s, 3.0);  // during the 3 s move into the sinusoid
  EXPECT_EQ(v.message.rfind("t = ", 0), 0u) << v.message;
  EXPECT_NE(v.message.find("> max speed 1.5 m/s"), std::string::npos) << v.message;
}

}  // namespace
}  // namespace cdpr
