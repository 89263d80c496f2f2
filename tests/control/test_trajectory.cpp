// Reference trajectories: values, derivatives, boundary conditions, switching,
// spline continuity, limit checking, and no heap allocation in sample().
#include "control/trajectory.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <new>
#include <numbers>
#include <random>
#include <stdexcept>
#include <string_view>
#include <vector>

#include "control/rig_model.hpp"
#include "tests/alloc_counter.hpp"
#include "tests/eigen_testing.hpp"

namespace cdpr {
namespace {

using cdpr::testing::CompareMatrices;

constexpr double kPi = std::numbers::pi;

TrajectoryLimits paper_limits() {
  const RigModel m = paper_rig();
  return {m.workspace_min_m, m.workspace_max_m, m.max_speed_mps, m.max_accel_mps2};
}

// Central differences of p -> v and v -> a at t.
struct FiniteDiff {
  Vec3 v, a;
};
FiniteDiff finite_diff(const Trajectory& tr, double t, double h) {
  const TrajectorySample m = tr.sample(t - h), p = tr.sample(t + h);
  return {(p.p_WD_m - m.p_WD_m) / (2 * h), (p.v_WD_mps - m.v_WD_mps) / (2 * h)};
}

TrajectorySample at_rest(const Vec3& p) {
  TrajectorySample s;
  s.p_WD_m = p;
  return s;
}

// ------------------------------------------------------------------ sinusoid

TEST(SinusoidTrajectory, PaperMatchesHandValuesAtQuarterPeriods) {
  const SinusoidTrajectory tr = SinusoidTrajectory::paper();
  const double w = kPi / 2;
  // t = 0: sin 0 = 0, cos 0 = 1.
  TrajectorySample s = tr.sample(0.0);
  EXPECT_TRUE(CompareMatrices(s.p_WD_m, Vec3(1, 1, 1), 1e-12));
  EXPECT_TRUE(CompareMatrices(s.v_WD_mps, Vec3(2 * w, 1 * w, 0.5 * w), 1e-12));
  EXPECT_TRUE(CompareMatrices(s.a_WD_mps2, Vec3::Zero(), 1e-12));
  // t = 1: sin(pi/2) = 1.
  s = tr.sample(1.0);
  EXPECT_TRUE(CompareMatrices(s.p_WD_m, Vec3(3, 2, 1.5), 1e-12));
  EXPECT_TRUE(CompareMatrices(s.v_WD_mps, Vec3::Zero(), 1e-12));
  EXPECT_TRUE(CompareMatrices(s.a_WD_mps2, Vec3(-2 * w * w, -w * w, -0.5 * w * w), 1e-12));
  // t = 3: sin(3 pi/2) = -1.
  s = tr.sample(3.0);
  EXPECT_TRUE(CompareMatrices(s.p_WD_m, Vec3(-1, 0, 0.5), 1e-12));
  // t = 1/3: sin(pi/6) = 0.5.
  s = tr.sample(1.0 / 3.0);
  EXPECT_TRUE(CompareMatrices(s.p_WD_m, Vec3(2, 1.5, 1.25), 1e-12));
  EXPECT_TRUE(std::isinf(tr.end_time_s()));
}

TEST(SinusoidTrajectory, PhaseAndTimeShiftMoveTheWave) {
  const Vec3 w(1.0, 2.0, 3.0);
  const SinusoidTrajectory tr(Vec3(0.5, -0.5, 2.0), Vec3(1.0, 0.25, 0.1), w, Vec3(0.3, -0.2, 1.0), 0.7);
  for (double t : {-1.0, 0.0, 0.4, 2.5}) {
    const TrajectorySample s = tr.sample(t);
    for (int i = 0; i < 3; ++i) {
      const double arg = w[i] * (t + 0.7) + Vec3(0.3, -0.2, 1.0)[i];
      EXPECT_NEAR(s.p_WD_m[i], Vec3(0.5, -0.5, 2.0)[i] + Vec3(1.0, 0.25, 0.1)[i] * std::sin(arg), 1e-12);
    }
  }
}

TEST(SinusoidTrajectory, DerivativesMatchFiniteDifferences) {
  const SinusoidTrajectory tr = SinusoidTrajectory::paper();
  std::mt19937 rng(12345);
  std::uniform_real_distribution<double> dist(-5.0, 20.0);
  for (int k = 0; k < 50; ++k) {
    const double t = dist(rng);
    const FiniteDiff fd = finite_diff(tr, t, 1e-5);
    const TrajectorySample s = tr.sample(t);
    EXPECT_TRUE(CompareMatrices(s.v_WD_mps, fd.v, 1e-7)) << "t = " << t;
    EXPECT_TRUE(CompareMatrices(s.a_WD_mps2, fd.a, 1e-7)) << "t = " << t;
  }
}

TEST(SinusoidTrajectory, RejectsNonFiniteParameters) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(SinusoidTrajectory(Vec3(nan, 0, 0), Vec3::Ones(), Vec3::Ones()), std::invalid_argument);
  EXPECT_THROW(SinusoidTrajectory(Vec3::Zero(), Vec3::Ones(), Vec3::Ones(), Vec3::Zero(), nan), std::invalid_argument);
}

// ------------------------------------------------------------------ quintic

TEST(QuinticTrajectory, MeetsGeneralBoundaryConditionsAtBothEnds) {
  TrajectorySample a, b;
  a.p_WD_m = Vec3(0.5, -1.0, 1.0);
  a.v_WD_mps = Vec3(0.3, 0.0, -0.2);
  a.a_WD_mps2 = Vec3(1.0, -0.5, 0.25);
  b.p_WD_m = Vec3(-1.0, 1.5, 2.0);
  b.v_WD_mps = Vec3(-0.4, 0.7, 0.1);
  b.a_WD_mps2 = Vec3(-2.0, 0.3, 1.5);
  const double t0 = 2.0, T = 3.0;
  const QuinticTrajectory tr(t0, T, a, b);
  // Evaluate the polynomial just inside the ends (the ends themselves return
  // the stored boundary samples).
  const double eps = 1e-9;
  const TrajectorySample s0 = tr.sample(t0 + eps), s1 = tr.sample(t0 + T - eps);
  EXPECT_TRUE(CompareMatrices(s0.p_WD_m, a.p_WD_m, 1e-8));
  EXPECT_TRUE(CompareMatrices(s0.v_WD_mps, a.v_WD_mps, 1e-7));
  EXPECT_TRUE(CompareMatrices(s0.a_WD_mps2, a.a_WD_mps2, 1e-6));
  EXPECT_TRUE(CompareMatrices(s1.p_WD_m, b.p_WD_m, 1e-8));
  EXPECT_TRUE(CompareMatrices(s1.v_WD_mps, b.v_WD_mps, 1e-7));
  EXPECT_TRUE(CompareMatrices(s1.a_WD_mps2, b.a_WD_mps2, 1e-6));
  EXPECT_DOUBLE_EQ(tr.end_time_s(), 5.0);
}

TEST(QuinticTrajectory, ClampsTimeOutsideTheIntervalToTheBoundarySample) {
  TrajectorySample a = at_rest(Vec3(0, 0, 1)), b = at_rest(Vec3(1, 1, 2));
  b.v_WD_mps = Vec3(0.5, 0, 0);
  b.a_WD_mps2 = Vec3(0, 0.2, 0);
  const QuinticTrajectory tr(1.0, 2.0, a, b);
  for (double t : {-10.0, 0.0, 1.0}) {
    const TrajectorySample s = tr.sample(t);
    EXPECT_EQ(s.p_WD_m, a.p_WD_m);
    EXPECT_EQ(s.v_WD_mps, a.v_WD_mps);
    EXPECT_EQ(s.a_WD_mps2, a.a_WD_mps2);
  }
  for (double t : {3.0, 3.5, 100.0}) {
    const TrajectorySample s = tr.sample(t);
    EXPECT_EQ(s.p_WD_m, b.p_WD_m);
    EXPECT_EQ(s.v_WD_mps, b.v_WD_mps);
    EXPECT_EQ(s.a_WD_mps2, b.a_WD_mps2);
  }
}

TEST(QuinticTrajectory, VelocityAndAccelerationMatchFiniteDifferences) {
  TrajectorySample a, b;
  a.p_WD_m = Vec3(0, 0, 1);
  a.v_WD_mps = Vec3(1, -1, 0.5);
  a.a_WD_mps2 = Vec3(0.5, 2, -1);
  b.p_WD_m = Vec3(2, -1, 3);
  b.v_WD_mps = Vec3(-0.5, 0.2, 0);
  b.a_WD_mps2 = Vec3(1, 0, -3);
  const QuinticTrajectory tr(-1.0, 2.5, a, b);
  for (int k = 1; k < 25; ++k) {
    const double t = -1.0 + 2.5 * k / 25.0;
    const FiniteDiff fd = finite_diff(tr, t, 1e-5);
    const TrajectorySample s = tr.sample(t);
    EXPECT_TRUE(CompareMatrices(s.v_WD_mps, fd.v, 1e-7)) << "t = " << t;
    EXPECT_TRUE(CompareMatrices(s.a_WD_mps2, fd.a, 1e-6)) << "t = " << t;
  }
}

TEST(QuinticTrajectory, RestToRestPeakSpeedIs1875TimesDistanceOverDuration) {
  const Vec3 p0(-1, 0.5, 1), p1(2, -0.5, 3);
  const double T = 4.0, D = (p1 - p0).norm();
  const QuinticTrajectory tr(0.0, T, at_rest(p0), at_rest(p1));
  const TrajectorySample mid = tr.sample(T / 2);
  EXPECT_NEAR(mid.v_WD_mps.norm(), 1.875 * D / T, 1e-12);
  EXPECT_TRUE(CompareMatrices(mid.p_WD_m, 0.5 * (p0 + p1), 1e-12));
  double peak = 0;
  for (int k = 0; k <= 4000; ++k) peak = std::max(peak, tr.sample(T * k / 4000.0).v_WD_mps.norm());
  EXPECT_NEAR(peak, 1.875 * D / T, 1e-9);
  // Straight line: velocity always along p1 - p0.
  const Vec3 dir = (p1 - p0).normalized();
  const Vec3 v = tr.sample(1.1).v_WD_mps;
  EXPECT_NEAR(v.dot(dir), v.norm(), 1e-12);
}

TEST(QuinticTrajectory, RejectsNonPositiveOrNonFiniteDuration) {
  const TrajectorySample s = at_rest(Vec3::Zero());
  EXPECT_THROW(QuinticTrajectory(0.0, 0.0, s, s), std::invalid_argument);
  EXPECT_THROW(QuinticTrajectory(0.0, -1.0, s, s), std::invalid_argument);
  EXPECT_THROW(QuinticTrajectory(0.0, std::numeric_limits<double>::infinity(), s, s), std::invalid_argument);
  EXPECT_THROW(QuinticTrajectory(std::numeric_limits<double>::quiet_NaN(), 1.0, s, s), std::invalid_argument);
}

// ------------------------------------------------------------------ piecewise

TEST(PiecewiseTrajectory, UsesTheLastSegmentThatHasStarted) {
  const QuinticTrajectory move(0.0, 2.0, at_rest(Vec3(0, 0, 1)), at_rest(Vec3(1, 0, 1)));
  const SinusoidTrajectory wave(Vec3(1, 0, 1), Vec3(0, 0.5, 0), Vec3(1, 1, 1));
  const QuinticTrajectory back(5.0, 1.0, at_rest(Vec3(1, 0, 1)), at_rest(Vec3(0, 0, 1)));
  const PiecewiseTrajectory tr({{0.0, &move}, {2.0, &wave}, {5.0, &back}});

  auto same = [](const TrajectorySample& x, const TrajectorySample& y) {
    return x.p_WD_m == y.p_WD_m && x.v_WD_mps == y.v_WD_mps && x.a_WD_mps2 == y.a_WD_mps2;
  };
  EXPECT_TRUE(same(tr.sample(-3.0), move.sample(-3.0)));  // before any start: the first
  EXPECT_TRUE(same(tr.sample(0.0), move.sample(0.0)));
  EXPECT_TRUE(same(tr.sample(1.999), move.sample(1.999)));
  EXPECT_TRUE(same(tr.sample(2.0), wave.sample(2.0)));  // start time belongs to the new segment
  EXPECT_TRUE(same(tr.sample(4.5), wave.sample(4.5)));
  EXPECT_TRUE(same(tr.sample(5.0), back.sample(5.0)));
  EXPECT_TRUE(same(tr.sample(50.0), back.sample(50.0)));
  EXPECT_DOUBLE_EQ(tr.end_time_s(), 6.0);
}

TEST(PiecewiseTrajectory, EndTimeIsInfiniteWhenTheLastSegmentIsPeriodic) {
  const SinusoidTrajectory wave = SinusoidTrajectory::paper();
  const QuinticTrajectory move(0.0, 1.0, at_rest(Vec3(0, 0, 1)), at_rest(Vec3(1, 1, 1)));
  const PiecewiseTrajectory tr({{0.0, &move}, {1.0, &wave}});
  EXPECT_TRUE(std::isinf(tr.end_time_s()));
}

TEST(PiecewiseTrajectory, RejectsEmptyUnsortedOrNullSegments) {
  const SinusoidTrajectory wave = SinusoidTrajectory::paper();
  using Seg = PiecewiseTrajectory::Segment;
  EXPECT_THROW(PiecewiseTrajectory(std::vector<Seg>{}), std::invalid_argument);
  EXPECT_THROW(PiecewiseTrajectory({{1.0, &wave}, {0.5, &wave}}), std::invalid_argument);
  EXPECT_THROW(PiecewiseTrajectory({{1.0, &wave}, {1.0, &wave}}), std::invalid_argument);
  EXPECT_THROW(PiecewiseTrajectory({{0.0, &wave}, {1.0, nullptr}}), std::invalid_argument);
  EXPECT_THROW(PiecewiseTrajectory({{std::numeric_limits<double>::quiet_NaN(), &wave}}), std::invalid_argument);
}

// ------------------------------------------------------------------ waypoints

std::vector<WaypointTrajectory::Waypoint> some_waypoints() {
  return {{0.0, Vec3(0, 0, 1)},  {1.5, Vec3(1, -0.5, 1.2)},   {2.0, Vec3(1.5, 0.5, 1.5)},
          {4.0, Vec3(-1, 1, 2)}, {4.5, Vec3(-1.2, 0.8, 2.1)}, {7.0, Vec3(0, 0, 1)}};
}

TEST(WaypointTrajectory, PassesThroughEveryWaypoint) {
  const auto wps = some_waypoints();
  const WaypointTrajectory tr(wps);
  ASSERT_EQ(tr.waypoints().size(), wps.size());
  for (const auto& w : wps) {
    EXPECT_TRUE(CompareMatrices(tr.sample(w.t_s).p_WD_m, w.p_WD_m, 1e-12)) << "t = " << w.t_s;
  }
  EXPECT_DOUBLE_EQ(tr.end_time_s(), 7.0);
}

TEST(WaypointTrajectory, IsC1AndC2AtInteriorKnots) {
  const auto wps = some_waypoints();
  const WaypointTrajectory tr(wps);
  const double eps = 1e-7;
  for (std::size_t i = 1; i + 1 < wps.size(); ++i) {
    const double t = wps[i].t_s;
    const TrajectorySample l = tr.sample(t - eps), r = tr.sample(t + eps);
    EXPECT_TRUE(CompareMatrices(l.p_WD_m, r.p_WD_m, 1e-5)) << "knot " << i;
    EXPECT_TRUE(CompareMatrices(l.v_WD_mps, r.v_WD_mps, 1e-5)) << "knot " << i;
    EXPECT_TRUE(CompareMatrices(l.a_WD_mps2, r.a_WD_mps2, 1e-5)) << "knot " << i;
    // Finite differences across the knot agree with the analytic derivatives.
    const FiniteDiff fd = finite_diff(tr, t, 1e-5);
    const TrajectorySample s = tr.sample(t);
    EXPECT_TRUE(CompareMatrices(s.v_WD_mps, fd.v, 1e-7)) << "knot " << i;
    // The jerk jumps at a knot, so the central difference of v is off by O(h * jump).
    EXPECT_TRUE(CompareMatrices(s.a_WD_mps2, fd.a, 1e-4)) << "knot " << i;
  }
}

TEST(WaypointTrajectory, DerivativesMatchFiniteDifferencesInsideIntervals) {
  const WaypointTrajectory tr(some_waypoints());
  std::mt19937 rng(2024);
  std::uniform_real_distribution<double> dist(0.01, 6.99);
  for (int k = 0; k < 100; ++k) {
    const double t = dist(rng);
    const FiniteDiff fd = finite_diff(tr, t, 1e-5);
    const TrajectorySample s = tr.sample(t);
    EXPECT_TRUE(CompareMatrices(s.v_WD_mps, fd.v, 1e-7)) << "t = " << t;
    EXPECT_TRUE(CompareMatrices(s.a_WD_mps2, fd.a, 1e-5)) << "t = " << t;
  }
}

TEST(WaypointTrajectory, HasZeroVelocityAtBothEndsAndHoldsOutside) {
  const auto wps = some_waypoints();
  const WaypointTrajectory tr(wps);
  EXPECT_TRUE(CompareMatrices(tr.sample(0.0).v_WD_mps, Vec3::Zero(), 1e-12));
  EXPECT_TRUE(CompareMatrices(tr.sample(7.0).v_WD_mps, Vec3::Zero(), 1e-12));
  for (double t : {-5.0, -1e-9}) {
    const TrajectorySample s = tr.sample(t);
    EXPECT_EQ(s.p_WD_m, wps.front().p_WD_m);
    EXPECT_EQ(s.v_WD_mps, Vec3::Zero());
    EXPECT_EQ(s.a_WD_mps2, Vec3::Zero());
  }
  for (double t : {7.0 + 1e-9, 100.0}) {
    const TrajectorySample s = tr.sample(t);
    EXPECT_EQ(s.p_WD_m, wps.back().p_WD_m);
    EXPECT_EQ(s.v_WD_mps, Vec3::Zero());
    EXPECT_EQ(s.a_WD_mps2, Vec3::Zero());
  }
}

TEST(WaypointTrajectory, TwoWaypointsGiveTheCubicSmoothstep) {
  // p = p0 + D (3 s^2 - 2 s^3): peak speed 1.5 D / T at the middle, a(0) = 6 D / T^2.
  const Vec3 p0(0, 0, 1), p1(2, 1, 3);
  const double T = 4.0, D = (p1 - p0).norm();
  const WaypointTrajectory tr({{1.0, p0}, {1.0 + T, p1}});
  EXPECT_NEAR(tr.sample(1.0 + T / 2).v_WD_mps.norm(), 1.5 * D / T, 1e-12);
  EXPECT_NEAR(tr.sample(1.0).a_WD_mps2.norm(), 6 * D / (T * T), 1e-12);
  const double s = 0.3;
  EXPECT_TRUE(CompareMatrices(tr.sample(1.0 + s * T).p_WD_m, p0 + (p1 - p0) * (3 * s * s - 2 * s * s * s), 1e-12));
}

TEST(WaypointTrajectory, RejectsTooFewNonIncreasingOrNonFiniteWaypoints) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  using W = std::vector<WaypointTrajectory::Waypoint>;
  EXPECT_THROW(WaypointTrajectory(W{}), std::invalid_argument);
  EXPECT_THROW(WaypointTrajectory(W{{0.0, Vec3::Zero()}}), std::invalid_argument);
  EXPECT_THROW(WaypointTrajectory(W{{0.0, Vec3::Zero()}, {0.0, Vec3::Ones()}}), std::invalid_argument);
  EXPECT_THROW(WaypointTrajectory(W{{1.0, Vec3::Zero()}, {0.5, Vec3::Ones()}}), std::invalid_argument);
  EXPECT_THROW(WaypointTrajectory(W{{0.0, Vec3::Zero()}, {nan, Vec3::Ones()}}), std::invalid_argument);
  EXPECT_THROW(WaypointTrajectory(W{{-inf, Vec3::Zero()}, {1.0, Vec3::Ones()}}), std::invalid_argument);
  EXPECT_THROW(WaypointTrajectory(W{{0.0, Vec3::Zero()}, {1.0, Vec3(0, nan, 0)}}), std::invalid_argument);
  EXPECT_THROW(WaypointTrajectory(W{{0.0, Vec3(inf, 0, 0)}, {1.0, Vec3::Ones()}}), std::invalid_argument);
}

// ------------------------------------------------------------------ sample() allocates nothing

TEST(TrajectorySampling, NeverAllocates) {
  const SinusoidTrajectory wave = SinusoidTrajectory::paper();
  const QuinticTrajectory move(0.0, 2.0, at_rest(Vec3(0, 0, 1)), at_rest(Vec3(1, 1, 2)));
  const WaypointTrajectory spline(some_waypoints());
  const PiecewiseTrajectory pw({{0.0, &move}, {2.0, &spline}, {9.0, &wave}});
  const Trajectory* all[] = {&wave, &move, &spline, &pw};
  double sink = 0;
  cdpr::testing::AllocationWindow window;
  for (const Trajectory* tr : all) {
    for (int k = -100; k < 1200; ++k) sink += tr->sample(0.01 * k).p_WD_m.sum();
    sink += tr->sample(std::numeric_limits<double>::quiet_NaN()).p_WD_m.sum();
  }
  const TrajectoryCheck c = check_trajectory(pw, paper_limits(), 0.0, 12.0, 1e-3);
  EXPECT_EQ(window.stop(), 0);
  EXPECT_TRUE(c.ok) << c.reason << " at " << c.first_bad_time_s;
  EXPECT_TRUE(std::isnan(sink));  // keeps the loop alive; NaN time gives a NaN sample
}

// ------------------------------------------------------------------ check_trajectory

// A trajectory that is fine except for one kind of fault from t_bad on.
class FaultAfter final : public Trajectory {
 public:
  enum class Kind { kNan, kOutsideY, kOutsideZ, kFast, kAccel, kOnlyAtEnd };
  FaultAfter(Kind kind, double t_bad_s) : kind_(kind), t_bad_s_(t_bad_s) {}
  TrajectorySample sample(double t_s) const noexcept override {
    TrajectorySample s;
    s.p_WD_m = Vec3(0, 0, 1);
    const bool bad = (kind_ == Kind::kOnlyAtEnd) ? (t_s == t_bad_s_) : (t_s >= t_bad_s_);
    if (!bad) return s;
    switch (kind_) {
      case Kind::kNan: s.a_WD_mps2.x() = std::numeric_limits<double>::quiet_NaN(); break;
      case Kind::kOutsideY:
        s.p_WD_m.y() = 2.5;
        s.v_WD_mps.x() = 100;  // also too fast: the workspace is reported first
        break;
      case Kind::kOutsideZ: s.p_WD_m.z() = -0.1; break;
      case Kind::kFast:
        s.v_WD_mps = Vec3(6, 6, 6);  // |v| = 10.39 > 10, each axis < 10
        s.a_WD_mps2.z() = 1000;      // also too much acceleration: speed is reported first
        break;
      case Kind::kAccel:
      case Kind::kOnlyAtEnd:
        s.a_WD_mps2 = Vec3(30, 30, 30);  // |a| = 51.96 > 50
        break;
    }
    return s;
  }
  double end_time_s() const noexcept override { return 10.0; }

 private:
  Kind kind_;
  double t_bad_s_;
};

TEST(CheckTrajectory, ReportsEachReasonAtTheFirstBadSample) {
  struct Case {
    FaultAfter::Kind kind;
    const char* reason;
    int axis;
  };
  const Case cases[] = {
      {FaultAfter::Kind::kNan, "non-finite sample", -1},          {FaultAfter::Kind::kOutsideY, "outside workspace", 1},
      {FaultAfter::Kind::kOutsideZ, "outside workspace", 2},      {FaultAfter::Kind::kFast, "speed above limit", -1},
      {FaultAfter::Kind::kAccel, "acceleration above limit", -1},
  };
  for (const Case& c : cases) {
    const FaultAfter tr(c.kind, 2.5);
    const TrajectoryCheck r = check_trajectory(tr, paper_limits(), 1.0, 5.0, 0.1);
    EXPECT_FALSE(r.ok) << c.reason;
    EXPECT_EQ(std::string_view(r.reason), c.reason);
    EXPECT_EQ(r.axis, c.axis) << c.reason;
    // First sample at or after 2.5 on the grid 1.0 + k 0.1.
    EXPECT_NEAR(r.first_bad_time_s, 2.5, 1e-9) << c.reason;
  }
}

TEST(CheckTrajectory, SamplesTheEndTimeExactly) {
  // Grid 0, 0.3, ..., 2.7 misses t_end = 2.9; the fault exists only at 2.9.
  const FaultAfter tr(FaultAfter::Kind::kOnlyAtEnd, 2.9);
  const TrajectoryCheck r = check_trajectory(tr, paper_limits(), 0.0, 2.9, 0.3);
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(std::string_view(r.reason), "acceleration above limit");
  EXPECT_EQ(r.first_bad_time_s, 2.9);
}

TEST(CheckTrajectory, AcceptsThePaperSinusoidInThePaperWorkspace) {
  const TrajectoryCheck r = check_trajectory(SinusoidTrajectory::paper(), paper_limits(), 0.0, 8.0, 1e-3);
  EXPECT_TRUE(r.ok) << r.reason << " at " << r.first_bad_time_s;
  EXPECT_STREQ(r.reason, "");
  EXPECT_EQ(r.axis, -1);
}

TEST(CheckTrajectory, FindsTheFirstWorkspaceExitOfARealTrajectory) {
  // x = 2 sin(pi t / 2) + 1 exceeds 2.5 once sin > 0.75: t > (2/pi) asin(0.75).
  TrajectoryLimits lim = paper_limits();
  lim.workspace_max_m.x() = 2.5;
  const double dt = 0.01;
  const TrajectoryCheck r = check_trajectory(SinusoidTrajectory::paper(), lim, 0.0, 8.0, dt);
  const double t_cross = 2.0 / kPi * std::asin(0.75);
  EXPECT_FALSE(r.ok);
  EXPECT_STREQ(r.reason, "outside workspace");
  EXPECT_EQ(r.axis, 0);
  EXPECT_GT(r.first_bad_time_s, t_cross);
  EXPECT_LE(r.first_bad_time_s, t_cross + dt);
}

TEST(CheckTrajectory, FindsTheSpeedPeakOfAFastQuintic) {
  // Rest-to-rest over D = 6 m in T = 1 s: peak 1.875 * 6 = 11.25 m/s at t = 0.5,
  // above 10 m/s only in a window around the middle.
  const QuinticTrajectory tr(0.0, 1.0, at_rest(Vec3(-3, 0, 1)), at_rest(Vec3(3, 0, 1)));
  TrajectoryLimits lim = paper_limits();
  lim.max_accel_mps2 = 1e3;
  const TrajectoryCheck r = check_trajectory(tr, lim, 0.0, 1.0, 1e-3);
  EXPECT_FALSE(r.ok);
  EXPECT_STREQ(r.reason, "speed above limit");
  EXPECT_GT(tr.sample(r.first_bad_time_s).v_WD_mps.norm(), 10.0);
  EXPECT_LE(tr.sample(r.first_bad_time_s - 1e-3).v_WD_mps.norm(), 10.0);
  EXPECT_LT(r.first_bad_time_s, 0.5);
}

TEST(CheckTrajectory, RejectsInvalidArgumentsWithoutLooping) {
  const SinusoidTrajectory tr = SinusoidTrajectory::paper();
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(check_trajectory(tr, paper_limits(), 0.0, 1.0, 0.0).ok);
  EXPECT_FALSE(check_trajectory(tr, paper_limits(), 0.0, 1.0, -0.1).ok);
  EXPECT_FALSE(check_trajectory(tr, paper_limits(), 0.0, inf, 0.1).ok);
  EXPECT_FALSE(check_trajectory(tr, paper_limits(), 2.0, 1.0, 0.1).ok);
  EXPECT_TRUE(check_trajectory(tr, paper_limits(), 1.0, 1.0, 0.1).ok);  // a single sample
}

// ------------------------------------------------------------ StopProfile

TrajectorySample moving_sample() {
  TrajectorySample s;
  s.p_WD_m = Vec3(1.0, -0.5, 1.2);
  s.v_WD_mps = Vec3(3.0, -1.0, 0.5);
  s.a_WD_mps2 = Vec3(-2.0, 0.5, 1.0);
  return s;
}

TEST(StopProfile, StartsAtTheMovingSampleAndEndsAtRestAtItsRestPoint) {
  StopProfile stop;
  const TrajectorySample from = moving_sample();
  stop.plan(from, 5.0, 0.2);
  const TrajectorySample s0 = stop.sample(0.0);
  EXPECT_TRUE(CompareMatrices(s0.p_WD_m, from.p_WD_m, 1e-12));
  EXPECT_TRUE(CompareMatrices(s0.v_WD_mps, from.v_WD_mps, 1e-12));
  EXPECT_TRUE(CompareMatrices(s0.a_WD_mps2, from.a_WD_mps2, 1e-12));
  // Just after the start the profile is continuous with the sample.
  const TrajectorySample s1 = stop.sample(1e-6);
  EXPECT_TRUE(CompareMatrices(s1.v_WD_mps, from.v_WD_mps, 1e-4));
  const double T = stop.duration_s();
  for (double t : {T - 1e-9, T, T + 1.0}) {
    const TrajectorySample e = stop.sample(t);
    EXPECT_TRUE(CompareMatrices(e.p_WD_m, stop.rest_point_m(), 1e-9)) << t;
    EXPECT_LT(e.v_WD_mps.norm(), 1e-6) << t;
    EXPECT_LT(e.a_WD_mps2.norm(), 1e-4) << t;
  }
  const Vec3 expected_rest = from.p_WD_m + from.v_WD_mps * (T / 2) + from.a_WD_mps2 * (T * T / 12);
  EXPECT_TRUE(CompareMatrices(stop.rest_point_m(), expected_rest, 1e-12));
}

TEST(StopProfile, DurationKeepsThePeakDecelerationWithinTheLimit) {
  TrajectorySample from;
  from.p_WD_m = Vec3(0.0, 0.0, 1.0);
  from.v_WD_mps = Vec3(kPi, kPi / 2, kPi / 4);  // the paper sinusoid's peak speeds
  StopProfile stop;
  stop.plan(from, 5.0, 0.2);
  EXPECT_NEAR(stop.duration_s(), 1.5 * from.v_WD_mps.norm() / 5.0, 1e-12);
  double peak = 0.0, last_speed = from.v_WD_mps.norm();
  for (int i = 0; i <= 1000; ++i) {
    const TrajectorySample s = stop.sample(stop.duration_s() * i / 1000.0);
    peak = std::max(peak, s.a_WD_mps2.norm());
    EXPECT_LE(s.v_WD_mps.norm(), last_speed + 1e-12);  // the speed only falls
    last_speed = s.v_WD_mps.norm();
  }
  EXPECT_LE(peak, 5.0 + 1e-9);
  EXPECT_GT(peak, 4.9);
}

TEST(StopProfile, TakesAtLeastTheMinimumDurationAndSurvivesBadLimits) {
  TrajectorySample at_rest;
  at_rest.p_WD_m = Vec3(0.5, 0.5, 0.5);
  StopProfile stop;
  stop.plan(at_rest, 5.0, 0.2);
  EXPECT_DOUBLE_EQ(stop.duration_s(), 0.2);
  EXPECT_TRUE(CompareMatrices(stop.rest_point_m(), at_rest.p_WD_m, 0.0));
  for (double bad : {0.0, -1.0, std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity()}) {
    stop.plan(moving_sample(), bad, 0.3);
    EXPECT_DOUBLE_EQ(stop.duration_s(), 0.3) << bad;
    EXPECT_TRUE(stop.sample(1.0).p_WD_m.allFinite()) << bad;
  }
}

TEST(StopProfile, PlanAndSampleAllocateNothing) {
  StopProfile stop;
  cdpr::testing::AllocationWindow window;
  stop.plan(moving_sample(), 5.0, 0.2);
  const TrajectorySample s = stop.sample(0.3);
  EXPECT_EQ(window.stop(), 0);
  EXPECT_TRUE(s.p_WD_m.allFinite());
}

// -------------------------------------------------------------- PathStop

TEST(PathStop, StartsOnTheTrajectoryStaysOnItsPathAndEndsAtRestHalfItsDurationOn) {
  const SinusoidTrajectory paper = SinusoidTrajectory::paper();
  const double t0 = 6.03;  // at speed, in a bend
  PathStop stop;
  stop.plan(paper, t0, 5.0, 0.2);
  const double T = stop.duration_s();
  const TrajectorySample from = paper.sample(t0), s0 = stop.sample(0.0);
  EXPECT_TRUE(CompareMatrices(s0.p_WD_m, from.p_WD_m, 1e-12));
  EXPECT_TRUE(CompareMatrices(s0.v_WD_mps, from.v_WD_mps, 1e-12));
  EXPECT_TRUE(CompareMatrices(s0.a_WD_mps2, from.a_WD_mps2, 1e-12));
  EXPECT_DOUBLE_EQ(stop.rest_time_s(), t0 + T / 2);
  EXPECT_TRUE(CompareMatrices(stop.rest_point_m(), paper.sample(t0 + T / 2).p_WD_m, 1e-12));
  // Every sample lies on the path between t0 and the rest time (the path
  // sampled every 0.1 ms, at most 0.18 mm apart at 3.6 m/s), moving forward
  // along it, and no faster than the path itself there.
  std::vector<double> taus;
  std::vector<TrajectorySample> path;
  for (double tau = t0; tau <= t0 + T / 2 + 1e-4; tau += 1e-4) {
    taus.push_back(tau);
    path.push_back(paper.sample(tau));
  }
  std::size_t last = 0;
  for (int i = 1; i <= 500; ++i) {
    const TrajectorySample s = stop.sample(T * i / 500);
    std::size_t nearest = 0;
    double d_min = 1e30;
    for (std::size_t k = 0; k < path.size(); ++k) {
      const double d = (path[k].p_WD_m - s.p_WD_m).norm();
      if (d < d_min) d_min = d, nearest = k;
    }
    EXPECT_LT(d_min, 0.2e-3) << i;
    EXPECT_GE(nearest + 1, last) << i;  // forward (within a sample)
    last = nearest;
    EXPECT_LE(s.v_WD_mps.norm(), path[nearest].v_WD_mps.norm() + 0.05) << i;
  }
  EXPECT_GT(taus[last], t0 + T / 2 - 1e-3);  // it got to the rest point
  for (double u : {T, T + 1.0}) {
    const TrajectorySample e = stop.sample(u);
    EXPECT_TRUE(CompareMatrices(e.p_WD_m, stop.rest_point_m(), 1e-12)) << u;
    EXPECT_EQ(e.v_WD_mps.norm(), 0.0) << u;
    EXPECT_EQ(e.a_WD_mps2.norm(), 0.0) << u;
  }
  // Continuous at the end: just before T, almost at rest.
  const TrajectorySample almost = stop.sample(T - 1e-6);
  EXPECT_LT(almost.v_WD_mps.norm(), 1e-6);
  EXPECT_LT(almost.a_WD_mps2.norm(), 1e-3);
}

TEST(PathStop, TheSlowingAddsAtMostTheDecelerationToThePathsOwnAcceleration) {
  const SinusoidTrajectory paper = SinusoidTrajectory::paper();
  for (double t0 : {0.0, 1.05, 2.0, 6.03}) {
    PathStop stop;
    stop.plan(paper, t0, 5.0, 0.2);
    const double T = stop.duration_s();
    EXPECT_GE(T, 1.5 * paper.sample(t0).v_WD_mps.norm() / 5.0 - 1e-12) << t0;
    double added_max = 0.0;
    const int n = 1000;
    for (int i = 0; i <= n; ++i) {
      const double u = T * i / n, x = u / T;
      const double rate = 1.0 - x * x * (3.0 - 2.0 * x);
      const double tau = t0 + u - T * x * x * x * (1.0 - 0.5 * x);
      const TrajectorySample p = paper.sample(tau), s = stop.sample(u);
      // What the slowing adds to the path's own (scaled) acceleration.
      added_max = std::max(added_max, (s.a_WD_mps2 - p.a_WD_mps2 * rate * rate).norm());
      EXPECT_TRUE(CompareMatrices(s.v_WD_mps, p.v_WD_mps * rate, 1e-9)) << t0 << " " << u;
    }
    EXPECT_LE(added_max, 5.0 + 1e-9) << t0;
  }
}

TEST(PathStop, VelocityAndAccelerationAreTheDerivativesOfItsPositionUpToTheEnd) {
  // Central differences of the samples themselves (not of the formula).
  const SinusoidTrajectory paper = SinusoidTrajectory::paper();
  PathStop stop;
  stop.plan(paper, 6.03, 5.0, 0.2);
  const double T = stop.duration_s(), h = 1e-5;
  for (double u = h; u < T - h; u += T / 97) {
    const TrajectorySample a = stop.sample(u - h), b = stop.sample(u), c = stop.sample(u + h);
    EXPECT_TRUE(CompareMatrices((c.p_WD_m - a.p_WD_m) / (2 * h), b.v_WD_mps, 1e-6)) << u;
    EXPECT_TRUE(CompareMatrices((c.v_WD_mps - a.v_WD_mps) / (2 * h), b.a_WD_mps2, 1e-4)) << u;
  }
  // Position and velocity run continuously into the rest point.
  const TrajectorySample end = stop.sample(T - 1e-7);
  EXPECT_TRUE(CompareMatrices(end.p_WD_m, stop.rest_point_m(), 1e-9));
  EXPECT_LT(end.v_WD_mps.norm(), 1e-9);
}

TEST(PathStop, AtRestOnTheTrajectoryItTakesTheMinimumDurationAndSurvivesBadLimits) {
  const QuinticTrajectory move(0.0, 2.0, TrajectorySample{}, [] {
    TrajectorySample s;
    s.p_WD_m = Vec3(1.0, 0.5, 1.0);
    return s;
  }());
  PathStop stop;
  stop.plan(move, 5.0, 5.0, 0.2);  // after the move ended: at rest
  EXPECT_DOUBLE_EQ(stop.duration_s(), 0.2);
  EXPECT_TRUE(CompareMatrices(stop.rest_point_m(), Vec3(1.0, 0.5, 1.0), 1e-12));
  const SinusoidTrajectory paper = SinusoidTrajectory::paper();
  for (double bad : {0.0, -1.0, std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity()}) {
    stop.plan(paper, 1.0, bad, 0.3);
    EXPECT_DOUBLE_EQ(stop.duration_s(), 0.3) << bad;
    EXPECT_TRUE(stop.sample(0.1).p_WD_m.allFinite()) << bad;
  }
  PathStop unplanned;
  EXPECT_TRUE(unplanned.sample(0.5).p_WD_m.allFinite());
}

TEST(PathStop, PlanAndSampleAllocateNothing) {
  const SinusoidTrajectory paper = SinusoidTrajectory::paper();
  PathStop stop;
  cdpr::testing::AllocationWindow window;
  stop.plan(paper, 3.0, 5.0, 0.2);
  const TrajectorySample s = stop.sample(0.3);
  EXPECT_EQ(window.stop(), 0);
  EXPECT_TRUE(s.p_WD_m.allFinite());
}

TEST(MoveProfile, GoesFromRestToRestWithinThePeakSpeed) {
  MoveProfile move;
  const Vec3 a(1.0, 2.0, 1.5), b(0.0, 0.0, 0.0);
  move.plan(a, b, 0.5, 1.0);
  EXPECT_NEAR(move.duration_s(), 1.875 * (b - a).norm() / 0.5, 1e-12);
  EXPECT_TRUE(CompareMatrices(move.sample(0.0).p_WD_m, a, 0.0));
  EXPECT_TRUE(CompareMatrices(move.sample(move.duration_s()).p_WD_m, b, 1e-12));
  EXPECT_TRUE(CompareMatrices(move.sample(move.duration_s() + 5).v_WD_mps, Vec3::Zero(), 0.0));
  double peak = 0.0;
  const int n = 2000;
  for (int i = 0; i <= n; ++i) {
    const double t = move.duration_s() * i / n;
    const TrajectorySample s = move.sample(t);
    peak = std::max(peak, s.v_WD_mps.norm());
    if (i > 0 && i < n) {  // velocity is the derivative of position
      const Vec3 fd = (move.sample(t + 1e-6).p_WD_m - move.sample(t - 1e-6).p_WD_m) / 2e-6;
      EXPECT_TRUE(CompareMatrices(s.v_WD_mps, fd, 1e-6)) << t;
    }
  }
  EXPECT_NEAR(peak, 0.5, 1e-3);
  move.plan(a, a + Vec3(0, 0, 0.01), 0.5, 1.0);
  EXPECT_DOUBLE_EQ(move.duration_s(), 1.0);  // a short move takes the minimum time
}

}  // namespace
}  // namespace cdpr
