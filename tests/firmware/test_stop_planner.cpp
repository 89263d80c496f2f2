// HOLDING's and FAULT_HOLD's stops and the landing (firmware/stop_planner.hpp)
// on the paper's sinusoid: a stop from TRACKING stays on the path, one from a
// stop under way runs straight, and the landing goes from the rest point to
// the landing pose.
#include "firmware/stop_planner.hpp"

#include <gtest/gtest.h>

namespace cdpr {
namespace {

const SinusoidTrajectory kPath = SinusoidTrajectory::paper();
const Vec3 kLanding_m(0.5, 0.5, 0.0);
constexpr double kLandingSpeed_mps = 1.0;

StopPlanner planner() { return StopPlanner(kPath, 0.2, kLanding_m, kLandingSpeed_mps); }

TEST(StopPlanner, AStopAlongThePathStartsOnTheReferenceAndRestsOnThePath) {
  StopPlanner p = planner();
  const double t0_s = 2.3;
  p.plan_stop(true, t0_s, TrajectorySample{}, 5.0);
  EXPECT_TRUE(p.stop_along_path());
  const TrajectorySample start = p.stop_sample(0.0), at_path = kPath.sample(t0_s);
  EXPECT_TRUE(start.p_WD_m.isApprox(at_path.p_WD_m, 1e-12));
  EXPECT_TRUE(start.v_WD_mps.isApprox(at_path.v_WD_mps, 1e-12));
  PathStop same;
  same.plan(kPath, t0_s, 5.0, 0.2);
  EXPECT_EQ(p.stop_duration_s(), same.duration_s());
  EXPECT_TRUE(p.stop_rest_point_m().isApprox(kPath.sample(same.rest_time_s()).p_WD_m, 1e-12));
  EXPECT_LT(p.stop_sample(p.stop_duration_s()).v_WD_mps.norm(), 1e-9);
}

TEST(StopPlanner, AStopBeforeTheFirstReferenceWasFlownStartsAtThePathsStart) {
  StopPlanner p = planner();
  p.plan_stop(true, -1.0, TrajectorySample{}, 5.0);
  EXPECT_TRUE(p.stop_sample(0.0).p_WD_m.isApprox(kPath.sample(0.0).p_WD_m, 1e-12));
}

TEST(StopPlanner, AStopFromAStopUnderWayRunsStraightFromTheReference) {
  StopPlanner p = planner();
  TrajectorySample from;
  from.p_WD_m = Vec3(1.0, 1.0, 1.0);
  from.v_WD_mps = Vec3(0.6, 0.0, 0.0);
  p.plan_stop(false, 7.0, from, 5.0);
  EXPECT_FALSE(p.stop_along_path());
  EXPECT_TRUE(p.stop_sample(0.0).p_WD_m.isApprox(from.p_WD_m, 1e-12));
  EXPECT_TRUE(p.stop_sample(0.0).v_WD_mps.isApprox(from.v_WD_mps, 1e-12));
  const Vec3 rest_m = p.stop_rest_point_m();
  EXPECT_GT(rest_m.x(), from.p_WD_m.x());  // on along the velocity
  EXPECT_NEAR(rest_m.y(), 1.0, 1e-12);
  EXPECT_NEAR(rest_m.z(), 1.0, 1e-12);
  EXPECT_GE(p.stop_duration_s(), 0.2);
  EXPECT_LT(p.stop_sample(p.stop_duration_s()).v_WD_mps.norm(), 1e-9);
}

TEST(StopPlanner, TheLandingGoesFromTheRestPointToTheLandingPoseWithinItsSpeed) {
  StopPlanner p = planner();
  p.plan_stop(true, 2.3, TrajectorySample{}, 5.0);
  p.plan_landing();
  EXPECT_TRUE(p.landing_sample(0.0).p_WD_m.isApprox(p.stop_rest_point_m(), 1e-12));
  EXPECT_TRUE(p.landing_sample(p.landing_duration_s()).p_WD_m.isApprox(kLanding_m, 1e-12));
  double peak_mps = 0.0;
  for (int i = 0; i <= 1000; ++i)
    peak_mps = std::max(peak_mps, p.landing_sample(p.landing_duration_s() * i / 1000.0).v_WD_mps.norm());
  EXPECT_LE(peak_mps, kLandingSpeed_mps * (1.0 + 1e-9));
  EXPECT_GT(peak_mps, 0.9 * kLandingSpeed_mps);
}

}  // namespace
}  // namespace cdpr
