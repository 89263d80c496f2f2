// winchsim compare / tune: the pieces that make the comparison fair and the
// tuning cost what docs/derivation.md section 9 says.
#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <string>

#include "app/compare.hpp"
#include "loader/config.hpp"

namespace cdpr {
namespace {

const std::filesystem::path kSource = CDPR_SOURCE_DIR;

Metrics tracked(double rms_m, double max_m) {
  Metrics m;
  m.rms_position_error_m = Vec3(rms_m, 0.0, 0.0);
  m.max_position_error_m = Vec3(max_m, 0.0, 0.0);
  m.tension_cmd_smoothness.worst_ripple_N = 0.0;
  m.tension_cmd_smoothness.worst_hf_share = 0.0;
  m.tension_true_smoothness.worst_ripple_N = 0.0;
  m.tension_true_smoothness.worst_hf_share = 0.0;
  return m;
}

TEST(CaseCost, IsMillimetresOfErrorPlusTheWeightedSmoothnessOfBothTensions) {
  Metrics m = tracked(1e-3, 2e-3);
  EXPECT_NEAR(case_cost(m), 1.0 + 0.4, 1e-12);
  m.tension_infeasible_cycles_after_settle = 100;
  EXPECT_NEAR(case_cost(m), 1.4 + 1.0, 1e-12);
  m.tension_cmd_smoothness.worst_ripple_N = 0.1;
  m.tension_true_smoothness.worst_ripple_N = 0.2;
  m.tension_cmd_smoothness.worst_hf_share = 0.5;
  m.tension_true_smoothness.worst_hf_share = 0.9;
  EXPECT_NEAR(case_cost(m), 2.4 + kTuneRippleWeight_per_N * 0.3 + kTuneHfWeight * 1.4, 1e-12);
}

TEST(CaseCost, ADivergedRunOrOneWithoutSmoothnessFiguresIsNotACandidate) {
  Metrics m = tracked(1e-4, 1e-4);
  m.diverged = true;
  EXPECT_EQ(case_cost(m), 1e12);
  m = tracked(1e-4, 1e-4);
  m.tension_true_smoothness.worst_ripple_N = std::nan("");
  EXPECT_EQ(case_cost(m), 1e12);
}

TEST(TuningCases, RigSetIsBothBoxScenariosNominalAndInEveryRobustnessVariant) {
  const RigConfig cfg = load_rig_config(kSource / "config/realistic.yaml");
  const std::vector<CompareCase> cases = tuning_cases(cfg, TuningSet::kRig);
  ASSERT_EQ(cases.size(), 18u);
  std::set<std::string> scenarios;
  int heavier = 0, lighter = 0, stiffer = 0, softer = 0, no_quantise = 0, no_pll = 0, no_meas = 0, no_cmd = 0;
  for (const CompareCase& c : cases) {
    scenarios.insert(c.scenario);
    EXPECT_EQ(c.plant, PlantKind::kWinch) << c.label;
    const SimParams& s = c.sim;
    heavier += s.model_error.mass_fraction == 0.2;
    lighter += s.model_error.mass_fraction == -0.2;
    stiffer += s.model_error.cable_stiffness_fraction == 0.3;
    softer += s.model_error.cable_stiffness_fraction == -0.3;
    no_quantise += !s.sensors.quantise_encoders;
    no_pll += s.sensors.encoder_pll_bandwidth_rad_s == 0.0;
    no_meas += s.sensors.measurement_delay_periods == 0;
    no_cmd += s.sensors.command_delay_periods == 0;
  }
  EXPECT_EQ(scenarios, (std::set<std::string>{"tune-box-lissajous", "tune-box-steps"}));
  // The realistic rig has every sensor effect: each variant turns one off.
  for (int n : {heavier, lighter, stiffer, softer, no_quantise, no_pll, no_meas, no_cmd}) EXPECT_EQ(n, 2);
}

TEST(ReportedCases, RigSetRunsEachTrajectoryAtEachRateThenTheRobustnessCasesAtTheFirst) {
  const RigConfig cfg = load_rig_config(kSource / "config/realistic.yaml");
  const std::vector<CompareCase> cases =
      reported_cases(cfg, TuningSet::kRig, {"a.csv", "b.csv"}, std::vector<double>{1000.0, 500.0, 250.0});
  ASSERT_EQ(cases.size(), 10u);
  EXPECT_EQ(cases[0].trajectory_csv, "a.csv");
  EXPECT_EQ(cases[2].rate_hz, 250.0);
  EXPECT_EQ(cases[3].rate_hz, 1000.0);
  EXPECT_EQ(cases[3].sim.model_error.mass_fraction, 0.2);
  EXPECT_EQ(cases[4].sim.model_error.cable_stiffness_fraction, -0.3);
  EXPECT_EQ(cases[5].trajectory_csv, "b.csv");
  for (const CompareCase& c : cases) EXPECT_EQ(c.settle_s, 2.0) << c.label;
}

TEST(ReplaceSection, ReplacesOnlyBetweenItsOwnMarkersAndAppendsWhenMissing) {
  const std::string doc =
      "# Results\nintro\n<!-- winchsim compare: BEGIN paper -->\nold paper\n<!-- winchsim compare: END paper -->\n"
      "tail\n";
  EXPECT_EQ(replace_section(doc, "paper", "new\n"),
            "# Results\nintro\n<!-- winchsim compare: BEGIN paper -->\nnew\n<!-- winchsim compare: END paper -->\n"
            "tail\n");
  EXPECT_EQ(replace_section("x", "realistic", "r\n"),
            "x\n<!-- winchsim compare: BEGIN realistic -->\nr\n<!-- winchsim compare: END realistic -->\n");
  EXPECT_EQ(replace_section(doc, "realistic", "r\n").substr(0, doc.size()), doc);
}

}  // namespace
}  // namespace cdpr
