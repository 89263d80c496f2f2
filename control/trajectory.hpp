// Reference trajectories: position, velocity and acceleration of the desired
// grab point D in W, as pure functions of time. Sampling never allocates and
// never throws; construction (and CSV loading, in loader/) may.
#pragma once

#include <array>
#include <span>
#include <vector>

#include "control/types.hpp"

namespace cdpr {

struct TrajectorySample {
  Vec3 p_WD_m = Vec3::Zero();
  Vec3 v_WD_mps = Vec3::Zero();
  Vec3 a_WD_mps2 = Vec3::Zero();
};

class Trajectory {
 public:
  virtual ~Trajectory() = default;
  [[nodiscard]] virtual TrajectorySample sample(double t_s) const noexcept = 0;
  // Time after which the trajectory holds still (infinity for periodic ones).
  [[nodiscard]] virtual double end_time_s() const noexcept = 0;
};

// p_d(t) = offset + amplitude .* sin(omega .* (t + time_shift) + phase), per axis.
// The paper: offset (1,1,1), amplitude (2,1,0.5), omega = pi/2 on all axes.
class SinusoidTrajectory final : public Trajectory {
 public:
  SinusoidTrajectory(const Vec3& offset_m, const Vec3& amplitude_m, const Vec3& omega_rad_s,
                     const Vec3& phase_rad = Vec3::Zero(), double time_shift_s = 0.0);
  [[nodiscard]] TrajectorySample sample(double t_s) const noexcept override;
  [[nodiscard]] double end_time_s() const noexcept override;
  // The paper's reference; time_shift_s moves its time origin (paper-smooth).
  [[nodiscard]] static SinusoidTrajectory paper(double time_shift_s = 0.0);

 private:
  Vec3 offset_m_, amplitude_m_, omega_rad_s_, phase_rad_;
  double time_shift_s_;
};

// Quintic polynomial from (p0, v0, a0) at t0 to (p1, v1, a1) at t0 + T: C2,
// with boundary velocity and acceleration given (zero for a rest-to-rest move).
class QuinticTrajectory final : public Trajectory {
 public:
  QuinticTrajectory(double t0_s, double duration_s, const TrajectorySample& start, const TrajectorySample& end);
  [[nodiscard]] TrajectorySample sample(double t_s) const noexcept override;
  [[nodiscard]] double end_time_s() const noexcept override;

 private:
  double t0_s_, duration_s_;
  TrajectorySample start_, end_;
  std::array<Vec3, 6> coeff_{};  // in normalised time tau in [0, 1]
};

// A smooth stop planned inside the loop (noexcept, no allocation): from a
// moving reference sample to rest. The velocity falls as a cubic smoothstep
// (peak deceleration 1.5 |v0| / T, for a0 = 0); T is the shortest time that
// keeps that within decel_mps2, and at least min_duration_s. The rest point
// lies v0 T / 2 + a0 T^2 / 12 from the start (a quartic: the quintic with
// zero end velocity and acceleration whose t^5 term vanishes).
class StopProfile {
 public:
  void plan(const TrajectorySample& from, double decel_mps2, double min_duration_s) noexcept;
  // t_since_s: time since plan(); rest at the stop point after duration_s().
  [[nodiscard]] TrajectorySample sample(double t_since_s) const noexcept;
  [[nodiscard]] double duration_s() const noexcept { return duration_s_; }
  [[nodiscard]] const Vec3& rest_point_m() const noexcept { return rest_.p_WD_m; }

 private:
  double duration_s_ = 0.0;
  TrajectorySample start_{}, rest_{};
  std::array<Vec3, 5> coeff_{};  // in normalised time tau in [0, 1]
};

// A stop along the trajectory's own path, planned inside the loop (noexcept,
// no allocation): the reference keeps following path(tau) while its clock
// slows, tau' = 1 - S(u / T) for u = time since plan() and S the cubic
// smoothstep, so tau advances T / 2 in all and the grab comes to rest at
// path(t0 + T / 2). Position, velocity and acceleration are continuous at
// both ends: v = path'(tau) tau', a = path''(tau) tau'^2 + path'(tau) tau''.
// The path's own acceleration only shrinks (tau'^2 <= 1); the slowing adds
// at most 1.5 |path'| / T along the path, and T is the shortest time that
// keeps that within decel_mps2 for the path speed ahead (sampled), and at
// least min_duration_s. Unlike StopProfile's straight line, the grab stays
// on a path that was verified before motion and asks for scaled-down
// versions of forces verified with it. The path must outlive the stop.
class PathStop {
 public:
  void plan(const Trajectory& path, double t0_s, double decel_mps2, double min_duration_s) noexcept;
  [[nodiscard]] TrajectorySample sample(double t_since_s) const noexcept;
  [[nodiscard]] double duration_s() const noexcept { return duration_s_; }
  [[nodiscard]] const Vec3& rest_point_m() const noexcept { return rest_.p_WD_m; }
  // The path time the grab rests at: t0 + T / 2.
  [[nodiscard]] double rest_time_s() const noexcept { return t0_s_ + 0.5 * duration_s_; }

 private:
  const Trajectory* path_ = nullptr;
  double t0_s_ = 0.0, duration_s_ = 0.0;
  TrajectorySample rest_{};
};

// A rest-to-rest move planned inside the loop (noexcept, no allocation):
// the minimum-jerk quintic p0 + (p1 - p0)(10 s^3 - 15 s^4 + 6 s^5), whose
// peak speed is 1.875 |p1 - p0| / T; T is the shortest time that keeps the
// peak speed within peak_speed_mps, and at least min_duration_s.
class MoveProfile {
 public:
  void plan(const Vec3& from_m, const Vec3& to_m, double peak_speed_mps, double min_duration_s) noexcept;
  [[nodiscard]] TrajectorySample sample(double t_since_s) const noexcept;
  [[nodiscard]] double duration_s() const noexcept { return duration_s_; }
  [[nodiscard]] const Vec3& to_m() const noexcept { return to_m_; }

 private:
  double duration_s_ = 1.0;
  Vec3 from_m_ = Vec3::Zero(), to_m_ = Vec3::Zero();
};

// Piecewise: segments[k] is active from its start time until the next
// segment starts. Holds non-owning pointers; the owner keeps them alive.
class PiecewiseTrajectory final : public Trajectory {
 public:
  struct Segment {
    double start_s;
    const Trajectory* trajectory;
  };
  explicit PiecewiseTrajectory(std::vector<Segment> segments);
  [[nodiscard]] TrajectorySample sample(double t_s) const noexcept override;
  [[nodiscard]] double end_time_s() const noexcept override;

 private:
  std::vector<Segment> segments_;
};

// Clamped cubic spline through timed waypoints (zero velocity at both ends),
// C2 inside; holds the last waypoint after the end, the first before start.
class WaypointTrajectory final : public Trajectory {
 public:
  struct Waypoint {
    double t_s;
    Vec3 p_WD_m;
  };
  // Requires >= 2 waypoints with strictly increasing finite times (throws
  // std::invalid_argument otherwise; loader/ validates with file/line context).
  explicit WaypointTrajectory(std::vector<Waypoint> waypoints);
  [[nodiscard]] TrajectorySample sample(double t_s) const noexcept override;
  [[nodiscard]] double end_time_s() const noexcept override;
  [[nodiscard]] std::span<const Waypoint> waypoints() const noexcept { return waypoints_; }

 private:
  std::vector<Waypoint> waypoints_;
  std::vector<Vec3> second_derivative_;  // spline moments at the knots
};

// Result of checking a trajectory against limits before any motion.
struct TrajectoryCheck {
  bool ok = true;
  double first_bad_time_s = 0.0;
  const char* reason = "";  // static string: "outside workspace", ...
  int axis = -1;            // 0..2 when the reason is per axis
};

struct TrajectoryLimits {
  Vec3 workspace_min_m, workspace_max_m;
  double max_speed_mps, max_accel_mps2;
};

// Samples [t_begin, t_end] at step dt (and both ends): finite, inside the box,
// |v| <= max_speed, |a| <= max_accel.
[[nodiscard]] TrajectoryCheck check_trajectory(const Trajectory& trajectory, const TrajectoryLimits& limits,
                                               double t_begin_s, double t_end_s, double dt_s) noexcept;

}  // namespace cdpr
