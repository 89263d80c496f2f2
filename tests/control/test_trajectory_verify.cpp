// verify_trajectory: the paper's reference and a hold pass on the paper rig;
// crafted trajectories fail with the right reason at the first offending
// sample (workspace, speed, acceleration, tension, pulley geometry, NaN);
// the segment end, the trajectory's end time and spline knots are sampled
// exactly; bad arguments are refused without sampling.
#include "control/trajectory_verify.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <string>
#include <tuple>

#include "control/kinematics.hpp"
#include "control/rig_model.hpp"
#include "control/tension_distribution.hpp"
#include "control/trajectory.hpp"
#include "tests/alloc_counter.hpp"

namespace cdpr {
namespace {

using V = TrajectoryViolation;

TrajectorySample at_rest(const Vec3& p) {
  TrajectorySample s;
  s.p_WD_m = p;
  return s;
}

// The earliest t in [a, b] where pred turns true (pred false at a, true at b).
double crossing(const std::function<bool(double)>& pred, double a, double b) {
  for (int i = 0; i < 200; ++i) {
    const double m = 0.5 * (a + b);
    (pred(m) ? b : a) = m;
  }
  return b;
}

// A rest-to-rest quintic's speed and acceleration, written out: the test's
// own oracle, independent of QuinticTrajectory.
double quintic_speed(double D, double T, double t) {
  const double s = t / T;
  return D / T * 30.0 * s * s * (1 - s) * (1 - s);
}
double quintic_accel(double D, double T, double t) {
  const double s = t / T;
  return D / (T * T) * (60.0 * s - 180.0 * s * s + 120.0 * s * s * s);
}

// Fine at home until t_bad, then (from t_bad on, or only at t_bad) one fault.
class JumpAt final : public Trajectory {
 public:
  JumpAt(const TrajectorySample& bad, double t_bad_s, bool only_at_t_bad = false, double end_s = 10.0)
      : bad_(bad), t_bad_s_(t_bad_s), only_(only_at_t_bad), end_s_(end_s) {}
  TrajectorySample sample(double t_s) const noexcept override {
    const bool bad = only_ ? (t_s == t_bad_s_) : (t_s >= t_bad_s_);
    return bad ? bad_ : at_rest(Vec3(0, 0, 1));
  }
  double end_time_s() const noexcept override { return end_s_; }

 private:
  TrajectorySample bad_;
  double t_bad_s_;
  bool only_;
  double end_s_;
};

// ------------------------------------------------------------------ passes

TEST(VerifyTrajectory, PaperSinusoidPassesOnThePaperRigOverTwentySecondsAtOneMillisecond) {
  const TrajectoryVerdict v = verify_trajectory(paper_rig(), SinusoidTrajectory::paper(), 20.0, 1e-3);
  EXPECT_TRUE(v.ok) << v.message;
  EXPECT_EQ(v.reason, V::kNone);
  EXPECT_EQ(v.message, "");
  EXPECT_EQ(v.samples, 20001);  // 0, 1 ms, ..., 19.999 s, and 20 s exactly
  EXPECT_GT(v.min_tension_N, paper_rig().tension_min_N);
  EXPECT_LT(v.max_tension_N, paper_rig().tension_max_N);
}

TEST(VerifyTrajectory, HoldingHomePassesWithTheStaticTensions) {
  const RigModel rig = paper_rig();
  const QuinticTrajectory hold(0.0, 1.0, at_rest(rig.p_WHome), at_rest(rig.p_WHome));
  const TrajectoryVerdict v = verify_trajectory(rig, hold, 10.0, 1e-3);
  EXPECT_TRUE(v.ok) << v.message;
  // Symmetric hold: the four cables carry m g / (4 u_z) each, u_z = 4 / |(5, 2.5, 4)|.
  const double u_z = 4.0 / std::sqrt(25.0 + 6.25 + 16.0);
  EXPECT_NEAR(v.max_tension_N, 9.8 / (4.0 * u_z), 1e-9);
  EXPECT_NEAR(v.min_tension_N, 9.8 / (4.0 * u_z), 1e-9);
}

TEST(VerifyTrajectory, ZeroDurationChecksTheSingleInstantZero) {
  const TrajectoryVerdict v = verify_trajectory(paper_rig(), SinusoidTrajectory::paper(), 0.0, 1e-3);
  EXPECT_TRUE(v.ok) << v.message;
  EXPECT_EQ(v.samples, 1);
}

TEST(VerifyTrajectory, APassingVerificationAllocatesNothing) {
  // Start-up code, but cheap: only a failure's message is allocated.
  const RigModel rig = paper_rig();
  const SinusoidTrajectory wave = SinusoidTrajectory::paper();
  const WaypointTrajectory spline({{0.0, Vec3(0, 0, 1)}, {2.0, Vec3(1, 0.5, 1.5)}, {4.0, Vec3(0, 0, 1)}});
  cdpr::testing::AllocationWindow window;
  const TrajectoryVerdict a = verify_trajectory(rig, wave, 2.0, 1e-3);
  const TrajectoryVerdict b = verify_trajectory(rig, spline, 5.0, 1e-3);
  EXPECT_EQ(window.stop(), 0);
  EXPECT_TRUE(a.ok) << a.message;
  EXPECT_TRUE(b.ok) << b.message;
}

// ------------------------------------------------------------------ each check fails first where it should

TEST(VerifyTrajectory, OutsideTheWorkspaceIsReportedAtTheFirstSampleBeyondTheBox) {
  // Straight up from home to z = 4.5 m (box top 4 m, pulleys at 5 m).
  const RigModel rig = paper_rig();
  const double D = 3.5, T = 6.0, dt = 1e-3;
  const QuinticTrajectory up(0.0, T, at_rest(rig.p_WHome), at_rest(rig.p_WHome + Vec3(0, 0, D)));
  const TrajectoryVerdict v = verify_trajectory(rig, up, 8.0, dt);
  const double t_cross = crossing([&](double t) { return up.sample(t).p_WD_m.z() > 4.0; }, 0.0, T);
  ASSERT_FALSE(v.ok);
  EXPECT_EQ(v.reason, V::kOutsideWorkspace) << v.message;
  EXPECT_EQ(v.axis, 2);
  EXPECT_GE(v.first_bad_time_s, t_cross);
  EXPECT_LT(v.first_bad_time_s, t_cross + dt);
  EXPECT_EQ(v.limit, 4.0);
  EXPECT_GT(v.value, 4.0);
  EXPECT_NE(v.message.find("is outside the workspace (z in [0, 4] m)"), std::string::npos) << v.message;
}

TEST(VerifyTrajectory, TooFastIsReportedWhereTheSpeedFirstExceedsTheLimit) {
  RigModel rig = paper_rig();
  rig.max_speed_mps = 1.5;
  const double D = 2.0, T = 2.0, dt = 1e-3;  // peak 1.875 D / T = 1.875 m/s
  const QuinticTrajectory move(0.0, T, at_rest(rig.p_WHome), at_rest(rig.p_WHome + Vec3(D, 0, 0)));
  const TrajectoryVerdict v = verify_trajectory(rig, move, 3.0, dt);
  const double t_cross = crossing([&](double t) { return quintic_speed(D, T, t) > 1.5; }, 0.0, 0.5 * T);
  ASSERT_FALSE(v.ok);
  EXPECT_EQ(v.reason, V::kSpeedAboveLimit) << v.message;
  EXPECT_GE(v.first_bad_time_s, t_cross - 1e-12);
  EXPECT_LT(v.first_bad_time_s, t_cross + dt);
  EXPECT_NEAR(v.value, quintic_speed(D, T, v.first_bad_time_s), 1e-9);
  EXPECT_EQ(v.limit, 1.5);
  char prefix[32];
  std::snprintf(prefix, sizeof prefix, "t = %.3f s: speed ", v.first_bad_time_s);
  EXPECT_EQ(v.message.rfind(prefix, 0), 0u) << v.message;
  EXPECT_NE(v.message.find("> max speed 1.5 m/s"), std::string::npos) << v.message;
}

TEST(VerifyTrajectory, TooMuchAccelerationIsReportedWhereTheAccelerationFirstExceedsTheLimit) {
  RigModel rig = paper_rig();
  rig.max_accel_mps2 = 1.0;
  const double D = 2.0, T = 2.0, dt = 1e-3;  // peak 5.77 D / T^2 = 2.89 m/s^2
  const QuinticTrajectory move(0.0, T, at_rest(rig.p_WHome), at_rest(rig.p_WHome + Vec3(D, 0, 0)));
  const TrajectoryVerdict v = verify_trajectory(rig, move, 3.0, dt);
  const double t_cross = crossing([&](double t) { return quintic_accel(D, T, t) > 1.0; }, 0.0, 0.2 * T);
  ASSERT_FALSE(v.ok);
  EXPECT_EQ(v.reason, V::kAccelerationAboveLimit) << v.message;
  EXPECT_GE(v.first_bad_time_s, t_cross - 1e-12);
  EXPECT_LT(v.first_bad_time_s, t_cross + dt);
  EXPECT_NE(v.message.find("> max acceleration 1 m/s^2"), std::string::npos) << v.message;
}

TEST(VerifyTrajectory, LimitChecksAgreeWithCheckTrajectoryOnTheSameGrid) {
  RigModel rig = paper_rig();
  rig.workspace_max_m.x() = 2.5;
  const TrajectoryLimits lim{rig.workspace_min_m, rig.workspace_max_m, rig.max_speed_mps, rig.max_accel_mps2};
  const SinusoidTrajectory wave = SinusoidTrajectory::paper();
  const TrajectoryCheck c = check_trajectory(wave, lim, 0.0, 8.0, 0.01);
  const TrajectoryVerdict v = verify_trajectory(rig, wave, 8.0, 0.01);
  ASSERT_FALSE(c.ok);
  ASSERT_FALSE(v.ok);
  EXPECT_EQ(v.reason, V::kOutsideWorkspace);
  EXPECT_EQ(v.axis, c.axis);
  EXPECT_EQ(v.first_bad_time_s, c.first_bad_time_s);
}

TEST(VerifyTrajectory, TensionAboveALowMaximumIsReportedWithTheCableAndTheTensionItWouldNeed) {
  // Straight up from home on a rig with T_max = 5 N: the cables flatten and
  // the symmetric tension m (g + a_z) L / (4 (h - z)) passes 5 N.
  RigModel rig = paper_rig();
  rig.tension_max_N = 5.0;
  rig.tension_reference_N = 2.0;
  const double D = 2.0, T = 4.0, dt = 1e-3;
  const QuinticTrajectory up(0.0, T, at_rest(rig.p_WHome), at_rest(rig.p_WHome + Vec3(0, 0, D)));
  auto symmetric_tension = [&](double t) {
    const TrajectorySample s = up.sample(t);
    const double L = (s.p_WD_m - rig.p_WA[0]).norm();
    return rig.mass_kg * (rig.gravity_mps2 + s.a_WD_mps2.z()) * L / (4.0 * (5.0 - s.p_WD_m.z()));
  };
  ASSERT_LT(symmetric_tension(0.0), 5.0);  // feasible at the start
  const TrajectoryVerdict v = verify_trajectory(rig, up, T, dt);
  const double t_cross = crossing([&](double t) { return symmetric_tension(t) > 5.0; }, 0.0, T);
  ASSERT_FALSE(v.ok);
  EXPECT_EQ(v.reason, V::kTensionInfeasible) << v.message;
  EXPECT_GE(v.first_bad_time_s, t_cross - 1e-9);
  EXPECT_LT(v.first_bad_time_s, t_cross + dt);
  // At x = y = 0 all four need the same: the null space (a diagonal pair
  // against the other) cannot lower the largest one.
  EXPECT_GE(v.cable, 0);
  EXPECT_LT(v.cable, kNumCables);
  EXPECT_NEAR(v.value, symmetric_tension(v.first_bad_time_s), 1e-6);
  EXPECT_EQ(v.limit, 5.0);
  EXPECT_NE(v.message.find("cable " + std::to_string(v.cable + 1) + " would need "), std::string::npos) << v.message;
  EXPECT_NE(v.message.find(" N > tension max 5 N"), std::string::npos) << v.message;
  EXPECT_LE(v.max_tension_N, 5.0);  // what was feasible before
}

TEST(VerifyTrajectory, OutwardAccelerationNearTheFrameEdgeNeedsACableToPush) {
  // Low near the +x edge, accelerating outwards at ~20 m/s^2: the +x cables
  // cannot pull that far sideways without lifting the grab, and the -x ones
  // would have to push. Feasible with the default limits everywhere else.
  const RigModel rig = paper_rig();
  const double dt = 1e-3;
  const QuinticTrajectory out(0.0, 0.5, at_rest(Vec3(3.0, 0.0, 0.2)), at_rest(Vec3(3.9, 0.0, 0.2)));
  const TrajectoryVerdict v = verify_trajectory(rig, out, 1.0, dt);
  ASSERT_FALSE(v.ok);
  EXPECT_EQ(v.reason, V::kTensionInfeasible) << v.message;
  // The first infeasible sample: infeasible there, feasible one step before.
  TensionSettings ts;
  ts.tension_min_N = rig.tension_min_N;
  ts.tension_max_N = rig.tension_max_N;
  ts.tension_reference_N = rig.tension_reference_N;
  auto feasible = [&](double t) {
    const TrajectorySample s = out.sample(t);
    const Vec3 f = rig.mass_kg * (s.a_WD_mps2 + Vec3(0, 0, rig.gravity_mps2));
    return distribute_tensions(structure_matrix(cable_jacobian(rig, s.p_WD_m)), f, ts).feasible;
  };
  EXPECT_FALSE(feasible(v.first_bad_time_s));
  EXPECT_TRUE(feasible(v.first_bad_time_s - dt));
  EXPECT_EQ(v.limit, rig.tension_min_N);
  EXPECT_LT(v.value, rig.tension_min_N);
  EXPECT_TRUE(v.cable == 0 || v.cable == 3) << "a -x cable (A1 or A4) must push; got cable " << v.cable + 1;
  EXPECT_NE(v.message.find("< tension min 0.1 N (cables only pull)"), std::string::npos) << v.message;
}

TEST(VerifyTrajectory, AGrabAboveThePulleysIsRefusedEvenWhenTheBoxAllowsIt) {
  // A hand-made rig whose box reaches above the pulleys (the loader refuses
  // such a file; verify_trajectory does not rely on it).
  RigModel rig = paper_rig();
  rig.workspace_max_m.z() = 6.0;
  const JumpAt tr(at_rest(Vec3(0, 0, 5.5)), 2.5);
  const TrajectoryVerdict v = verify_trajectory(rig, tr, 5.0, 0.1);
  ASSERT_FALSE(v.ok);
  EXPECT_EQ(v.reason, V::kAbovePulleys) << v.message;
  EXPECT_NEAR(v.first_bad_time_s, 2.5, 1e-9);
  EXPECT_EQ(v.value, 5.5);
  EXPECT_EQ(v.limit, 5.0);
  EXPECT_NE(v.message.find("grab at z = 5.5 m is not below the pulleys (height 5 m)"), std::string::npos) << v.message;
}

TEST(VerifyTrajectory, ExactlyAtPulleyHeightIsNotBelowThePulleys) {
  RigModel rig = paper_rig();
  rig.workspace_max_m.z() = 6.0;
  const JumpAt tr(at_rest(Vec3(0, 0, 5.0)), 1.0);
  const TrajectoryVerdict v = verify_trajectory(rig, tr, 2.0, 0.5);
  ASSERT_FALSE(v.ok);
  EXPECT_EQ(v.reason, V::kAbovePulleys) << v.message;
  EXPECT_EQ(v.first_bad_time_s, 1.0);
}

TEST(VerifyTrajectory, AGrabOutsideThePulleyQuadrilateralIsRefusedNamingTheEdge) {
  RigModel rig = paper_rig();
  rig.workspace_max_m.x() = 6.0;  // beyond the pulleys at x = 5: a box the loader refuses
  const JumpAt tr(at_rest(Vec3(5.5, 0, 1)), 1.5);
  const TrajectoryVerdict v = verify_trajectory(rig, tr, 3.0, 0.5);
  ASSERT_FALSE(v.ok);
  EXPECT_EQ(v.reason, V::kOutsidePulleyHull) << v.message;
  EXPECT_EQ(v.first_bad_time_s, 1.5);
  EXPECT_EQ(v.cable, 1);  // edge A2 (5, -2.5) -> A3 (5, 2.5)
  EXPECT_NE(v.message.find("(edge A2-A3)"), std::string::npos) << v.message;
}

TEST(VerifyTrajectory, ANonFiniteSampleIsRefused) {
  TrajectorySample bad = at_rest(Vec3(0, 0, 1));
  bad.v_WD_mps.y() = std::numeric_limits<double>::quiet_NaN();
  const JumpAt tr(bad, 0.7);
  const TrajectoryVerdict v = verify_trajectory(paper_rig(), tr, 2.0, 0.1);
  ASSERT_FALSE(v.ok);
  EXPECT_EQ(v.reason, V::kNonFinite) << v.message;
  EXPECT_NEAR(v.first_bad_time_s, 0.7, 1e-9);
  EXPECT_NE(v.message.find("is not finite"), std::string::npos) << v.message;
}

TEST(VerifyTrajectory, EarliestViolationWinsWhateverTheCheck) {
  // Too fast from 1 s, outside the box from 2 s: the speed at 1 s is reported.
  class TwoFaults final : public Trajectory {
   public:
    TrajectorySample sample(double t) const noexcept override {
      TrajectorySample s = at_rest(Vec3(0, 0, 1));
      if (t >= 1.0) s.v_WD_mps.x() = 11.0;
      if (t >= 2.0) s.p_WD_m.x() = 4.5;
      return s;
    }
    double end_time_s() const noexcept override { return 3.0; }
  } tr;
  const TrajectoryVerdict v = verify_trajectory(paper_rig(), tr, 3.0, 0.25);
  ASSERT_FALSE(v.ok);
  EXPECT_EQ(v.reason, V::kSpeedAboveLimit);
  EXPECT_EQ(v.first_bad_time_s, 1.0);
}

// ------------------------------------------------------------------ instants sampled

TEST(VerifyTrajectory, SamplesTheSegmentEndExactly) {
  // Grid 0, 0.3, ..., 2.7 misses 2.9; the fault exists only at 2.9.
  TrajectorySample fast = at_rest(Vec3(0, 0, 1));
  fast.v_WD_mps.z() = 20.0;
  const JumpAt tr(fast, 2.9, /*only_at_t_bad=*/true, /*end_s=*/10.0);
  const TrajectoryVerdict v = verify_trajectory(paper_rig(), tr, 2.9, 0.3);
  ASSERT_FALSE(v.ok);
  EXPECT_EQ(v.reason, V::kSpeedAboveLimit);
  EXPECT_EQ(v.first_bad_time_s, 2.9);
  EXPECT_EQ(v.samples, 11);
}

TEST(VerifyTrajectory, SamplesTheTrajectorysEndTimeExactly) {
  TrajectorySample fast = at_rest(Vec3(0, 0, 1));
  fast.v_WD_mps.z() = 20.0;
  const JumpAt tr(fast, 1.234, /*only_at_t_bad=*/true, /*end_s=*/1.234);
  const TrajectoryVerdict v = verify_trajectory(paper_rig(), tr, 5.0, 0.5);
  ASSERT_FALSE(v.ok);
  EXPECT_EQ(v.first_bad_time_s, 1.234);
  EXPECT_EQ(v.samples, 4);  // 0, 0.5, 1, 1.234
}

TEST(VerifyTrajectory, SamplesWaypointKnotsWhereTheSplineAccelerationPeaks) {
  // Two rows 0.5 s apart starting at 0.05 s: a(t0) = 6 D / T^2 = 12 m/s^2,
  // falling linearly; on the 0.1 s grid the largest is 9.6 m/s^2.
  RigModel rig = paper_rig();
  rig.max_accel_mps2 = 11.0;
  const WaypointTrajectory tr({{0.05, Vec3(0, 0, 1)}, {0.55, Vec3(0.5, 0, 1)}});
  const TrajectoryVerdict v = verify_trajectory(rig, tr, 1.0, 0.1);
  ASSERT_FALSE(v.ok);
  EXPECT_EQ(v.reason, V::kAccelerationAboveLimit) << v.message;
  EXPECT_EQ(v.first_bad_time_s, 0.05);
  EXPECT_NEAR(v.value, 12.0, 1e-9);
  const TrajectoryLimits lim{rig.workspace_min_m, rig.workspace_max_m, rig.max_speed_mps, rig.max_accel_mps2};
  EXPECT_TRUE(check_trajectory(tr, lim, 0.0, 1.0, 0.1).ok);  // the plain grid misses it
}

// ------------------------------------------------------------------ arguments

TEST(VerifyTrajectory, RefusesUnusableDurationOrStepWithoutSampling) {
  const SinusoidTrajectory tr = SinusoidTrajectory::paper();
  const double inf = std::numeric_limits<double>::infinity();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double bad[][2] = {{1.0, 0.0}, {1.0, -1e-3}, {1.0, nan}, {inf, 1e-3}, {-1.0, 1e-3}, {nan, 1e-3}, {1e6, 1e-9}};
  for (const auto& a : bad) {
    const TrajectoryVerdict v = verify_trajectory(paper_rig(), tr, a[0], a[1]);
    EXPECT_FALSE(v.ok) << a[0] << " " << a[1];
    EXPECT_EQ(v.reason, V::kInvalidArguments);
    EXPECT_EQ(v.samples, 0);
    EXPECT_EQ(v.message.rfind("cannot verify: ", 0), 0u) << v.message;
  }
}

TEST(VerifyTrajectory, EveryViolationHasAName) {
  for (int i = 0; i <= static_cast<int>(V::kTensionInfeasible); ++i) {
    EXPECT_NE(trajectory_violation_name(static_cast<V>(i)), "unknown") << i;
  }
}

}  // namespace
}  // namespace cdpr

namespace cdpr {
namespace {

// The stop and landing paths the firmware would fly from each instant.
StopPathSettings paper_stop_settings() {
  StopPathSettings st;
  st.landing_m = Vec3(0.0, 0.0, 0.0);  // below home on the workspace floor (the paper rig's landing pose)
  return st;
}

TEST(VerifyStopPaths, EveryStopAndLandingFromAPickAndPlaceMoveIsFlyable) {
  const RigModel m = paper_rig();
  const QuinticTrajectory move(0.0, 3.0, at_rest(m.p_WHome), at_rest(Vec3(2.0, 1.0, 0.5)));
  const TrajectoryVerdict v = verify_stop_paths(m, paper_stop_settings(), move, 3.0, 0.01);
  EXPECT_TRUE(v.ok) << v.message;
  EXPECT_EQ(v.samples, 301 * 2 * 2 * 16);  // instants x (normal, fault) x (stop, landing) x samples
}

// A finding, kept as a test: sideways, four cables from z = 1 m to pulleys
// 4 m higher decelerate the 1 kg grab by about 13 m/s^2 at most, and less
// at the paper sinusoid's bends. Stopping along its path at the default
// fault deceleration (15 m/s^2) misses the force it needs by several
// newtons; at 5 m/s^2 (config/paper.yaml's fault_stop_decel_mps2) the
// hardest stop misses it by 0.28 N with the cycle's own distribution, within
// 5 % of the weight. The trajectory
// itself is feasible (verify_trajectory passes it).
TEST(VerifyStopPaths, StopsAlongThePaperSinusoidAreFlyableAtFiveMetresPerSecondSquaredButNotAtFifteen) {
  const RigModel m = paper_rig();
  const SinusoidTrajectory paper = SinusoidTrajectory::paper();
  ASSERT_TRUE(verify_trajectory(m, paper, 20.0, 1e-3).ok);
  StopPathSettings st = paper_stop_settings();
  st.force_shortfall_max_N = 0.05 * m.mass_kg * m.gravity_mps2;
  const TrajectoryVerdict v15 = verify_stop_paths(m, st, paper, 20.0, 0.01);
  ASSERT_FALSE(v15.ok);
  EXPECT_EQ(v15.reason, V::kTensionInfeasible);
  EXPECT_NE(v15.message.find("fault stop along the path"), std::string::npos) << v15.message;
  EXPECT_NE(v15.message.find("misses it by"), std::string::npos) << v15.message;

  st.fault_stop_decel_mps2 = 5.0;
  const TrajectoryVerdict v5 = verify_stop_paths(m, st, paper, 20.0, 0.01);
  EXPECT_TRUE(v5.ok) << v5.message;
  EXPECT_GT(v5.max_force_shortfall_N, 0.2);   // not every stop is exactly reachable...
  EXPECT_LT(v5.max_force_shortfall_N, 0.35);  // ...but close: 0.28 N of 9.8 N
  // The hardest stops start just past the sinusoid's bends, which come every 2 s.
  EXPECT_NEAR(std::fmod(v5.max_force_shortfall_time_s, 2.0), 1.03, 0.05) << v5.max_force_shortfall_time_s;
  // Without the tolerance the same stops are refused, at a bend.
  st.force_shortfall_max_N = 0.0;
  const TrajectoryVerdict strict = verify_stop_paths(m, st, paper, 20.0, 0.01);
  ASSERT_FALSE(strict.ok);
  EXPECT_EQ(strict.reason, V::kTensionInfeasible);
  EXPECT_EQ(strict.max_force_shortfall_N, 0.0);  // none tolerated
}

TEST(VerifyStopPaths, AStopFromTheLastCheckedInstantFollowsThePathOnAndIsRefusedWhereThatLeavesTheBox) {
  const RigModel m = paper_rig();
  // Home towards x = 6 m (beyond the box's x <= 4 m) in 3 s, flown for 1.5 s
  // only: up to x = 3 m at 3.75 m/s, inside the box. A stop along the path
  // from there (5 m/s^2, T = 1.125 s) carries on along it by T / 2 in path
  // time, to x = 4.9 m.
  const QuinticTrajectory run(0.0, 3.0, at_rest(m.p_WHome), at_rest(Vec3(6.0, 0.0, 1.0)));
  ASSERT_TRUE(verify_trajectory(m, run, 1.5, 1e-3).ok);
  StopPathSettings st = paper_stop_settings();
  st.fault_stop_decel_mps2 = 5.0;
  const TrajectoryVerdict v = verify_stop_paths(m, st, run, 1.5, 0.01);
  ASSERT_FALSE(v.ok);
  EXPECT_EQ(v.reason, V::kOutsideWorkspace) << v.message;
  EXPECT_EQ(v.axis, 0);
  EXPECT_DOUBLE_EQ(v.limit, 4.1);  // the box grown by the 0.1 m margin
  EXPECT_GT(v.first_bad_time_s, 1.0);
  EXPECT_NE(v.message.find("stop along the path"), std::string::npos) << v.message;
  // Flown to its end instead, every stop from it stays on the path inside the box.
  const QuinticTrajectory inside(0.0, 3.0, at_rest(m.p_WHome), at_rest(Vec3(3.5, 0.0, 1.0)));
  EXPECT_TRUE(verify_stop_paths(m, st, inside, 3.0, 0.01).ok);
}

TEST(VerifyStopPaths, AFaultStopTooHardForTheTensionBoxIsRefusedNamingTheCable) {
  RigModel m = paper_rig();
  m.tension_max_N = 10.0;  // holding the 1 kg grab at home takes ~2.8 N per cable
  // Down from 2.5 m to 1 m in 1.5 s: 1.9 m/s at the middle. Flying it needs
  // at most ~3.5 N; a 15 m/s^2 stop on the way down pulls m (g + 15) up.
  const QuinticTrajectory down(0.0, 1.5, at_rest(Vec3(0.0, 0.0, 2.5)), at_rest(Vec3(0.0, 0.0, 1.0)));
  ASSERT_TRUE(verify_trajectory(m, down, 1.5, 1e-3).ok);
  const TrajectoryVerdict v = verify_stop_paths(m, paper_stop_settings(), down, 1.5, 0.01);
  ASSERT_FALSE(v.ok);
  EXPECT_EQ(v.reason, V::kTensionInfeasible);
  EXPECT_GE(v.cable, 0);
  EXPECT_GT(v.value, 10.0);
  EXPECT_NE(v.message.find("fault stop"), std::string::npos) << v.message;
}

TEST(VerifyStopPaths, ALandingPoseOutsideThePulleysIsRefusedOnTheLandingPath) {
  const RigModel m = paper_rig();
  StopPathSettings st = paper_stop_settings();
  st.landing_m = Vec3(6.0, 0.0, 0.0);  // beyond the pulleys at x = 5
  const TrajectoryVerdict v = verify_stop_paths(m, st, SinusoidTrajectory::paper(), 1.0, 0.01);
  ASSERT_FALSE(v.ok);
  EXPECT_EQ(v.first_bad_time_s, 0.0);
  EXPECT_NE(v.message.find("the landing after a normal stop"), std::string::npos) << v.message;
}

TEST(VerifyStopPaths, RefusesUnusableArgumentsWithoutSampling) {
  const RigModel m = paper_rig();
  const SinusoidTrajectory paper = SinusoidTrajectory::paper();
  StopPathSettings bad = paper_stop_settings();
  bad.fault_stop_decel_mps2 = 0.0;
  StopPathSettings negative_tolerance = paper_stop_settings(), nan_tolerance = paper_stop_settings();
  negative_tolerance.force_shortfall_max_N = -0.1;
  nan_tolerance.force_shortfall_max_N = std::nan("");
  for (const auto& [st, dur, step] :
       {std::tuple{paper_stop_settings(), 1.0, 0.0}, std::tuple{bad, 1.0, 0.01},
        std::tuple{paper_stop_settings(), std::nan(""), 0.01}, std::tuple{negative_tolerance, 1.0, 0.01},
        std::tuple{nan_tolerance, 1.0, 0.01}}) {
    const TrajectoryVerdict v = verify_stop_paths(m, st, paper, dur, step);
    EXPECT_FALSE(v.ok);
    EXPECT_EQ(v.reason, V::kInvalidArguments);
    EXPECT_EQ(v.samples, 0);
  }
}

}  // namespace
}  // namespace cdpr
