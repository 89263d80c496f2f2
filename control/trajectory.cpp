// Reference trajectories (control/trajectory.hpp).
//
// Construction validates and may throw std::invalid_argument; sample() is
// noexcept and allocation-free (fixed-size Eigen, binary search over stored
// vectors only).
#include "control/trajectory.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>

namespace cdpr {

namespace {

[[nodiscard]] bool all_finite(const Vec3& v) noexcept { return v.allFinite(); }

[[nodiscard]] bool sample_finite(const TrajectorySample& s) noexcept {
  return all_finite(s.p_WD_m) && all_finite(s.v_WD_mps) && all_finite(s.a_WD_mps2);
}

}  // namespace

// ---------------------------------------------------------------- Sinusoid

SinusoidTrajectory::SinusoidTrajectory(const Vec3& offset_m, const Vec3& amplitude_m, const Vec3& omega_rad_s,
                                       const Vec3& phase_rad, double time_shift_s)
    : offset_m_(offset_m),
      amplitude_m_(amplitude_m),
      omega_rad_s_(omega_rad_s),
      phase_rad_(phase_rad),
      time_shift_s_(time_shift_s) {
  if (!all_finite(offset_m) || !all_finite(amplitude_m) || !all_finite(omega_rad_s) || !all_finite(phase_rad) ||
      !std::isfinite(time_shift_s)) {
    throw std::invalid_argument("SinusoidTrajectory: parameters must be finite");
  }
}

TrajectorySample SinusoidTrajectory::sample(double t_s) const noexcept {
  TrajectorySample s;
  const double t = t_s + time_shift_s_;
  for (int i = 0; i < 3; ++i) {
    const double w = omega_rad_s_[i];
    const double arg = w * t + phase_rad_[i];
    const double sn = std::sin(arg);
    const double cs = std::cos(arg);
    s.p_WD_m[i] = offset_m_[i] + amplitude_m_[i] * sn;
    s.v_WD_mps[i] = amplitude_m_[i] * w * cs;
    s.a_WD_mps2[i] = -amplitude_m_[i] * w * w * sn;
  }
  return s;
}

double SinusoidTrajectory::end_time_s() const noexcept { return std::numeric_limits<double>::infinity(); }

SinusoidTrajectory SinusoidTrajectory::paper(double time_shift_s) {
  constexpr double w = std::numbers::pi / 2.0;
  return SinusoidTrajectory(Vec3(1.0, 1.0, 1.0), Vec3(2.0, 1.0, 0.5), Vec3(w, w, w), Vec3::Zero(), time_shift_s);
}

// ---------------------------------------------------------------- Quintic
//
// In normalised time tau = (t - t0) / T, p(tau) = sum_k c_k tau^k with the
// boundary derivatives scaled to tau: V = v T, A = a T^2. Then
//   dp/dt = p'(tau) / T,  d2p/dt2 = p''(tau) / T^2.
// Outside [t0, t0 + T] time is clamped: the boundary sample (p, v, a exactly
// as given) is returned. With non-zero end v/a that is not a physical hold;
// such segments are meant to be followed by another (PiecewiseTrajectory).

QuinticTrajectory::QuinticTrajectory(double t0_s, double duration_s, const TrajectorySample& start,
                                     const TrajectorySample& end)
    : t0_s_(t0_s), duration_s_(duration_s), start_(start), end_(end) {
  if (!std::isfinite(t0_s)) throw std::invalid_argument("QuinticTrajectory: start time must be finite");
  if (!std::isfinite(duration_s) || !(duration_s > 0.0)) {
    throw std::invalid_argument("QuinticTrajectory: duration must be finite and > 0 (got " +
                                std::to_string(duration_s) + " s)");
  }
  if (!sample_finite(start) || !sample_finite(end)) {
    throw std::invalid_argument("QuinticTrajectory: boundary samples must be finite");
  }
  const double T = duration_s;
  const Vec3 P0 = start.p_WD_m, V0 = start.v_WD_mps * T, A0 = start.a_WD_mps2 * (T * T);
  const Vec3 P1 = end.p_WD_m, V1 = end.v_WD_mps * T, A1 = end.a_WD_mps2 * (T * T);
  const Vec3 h = P1 - P0;
  coeff_[0] = P0;
  coeff_[1] = V0;
  coeff_[2] = 0.5 * A0;
  coeff_[3] = 10.0 * h - 6.0 * V0 - 4.0 * V1 - 1.5 * A0 + 0.5 * A1;
  coeff_[4] = -15.0 * h + 8.0 * V0 + 7.0 * V1 + 1.5 * A0 - A1;
  coeff_[5] = 6.0 * h - 3.0 * V0 - 3.0 * V1 - 0.5 * A0 + 0.5 * A1;
}

TrajectorySample QuinticTrajectory::sample(double t_s) const noexcept {
  if (t_s <= t0_s_) return start_;
  if (t_s >= t0_s_ + duration_s_) return end_;
  const double tau = (t_s - t0_s_) / duration_s_;  // NaN t_s propagates to a NaN sample
  const auto& c = coeff_;
  TrajectorySample s;
  // Horner on p, p', p''.
  s.p_WD_m = c[0] + tau * (c[1] + tau * (c[2] + tau * (c[3] + tau * (c[4] + tau * c[5]))));
  const Vec3 dp = c[1] + tau * (2.0 * c[2] + tau * (3.0 * c[3] + tau * (4.0 * c[4] + tau * 5.0 * c[5])));
  const Vec3 ddp = 2.0 * c[2] + tau * (6.0 * c[3] + tau * (12.0 * c[4] + tau * 20.0 * c[5]));
  s.v_WD_mps = dp / duration_s_;
  s.a_WD_mps2 = ddp / (duration_s_ * duration_s_);
  return s;
}

double QuinticTrajectory::end_time_s() const noexcept { return t0_s_ + duration_s_; }

// ---------------------------------------------------------------- StopProfile

void StopProfile::plan(const TrajectorySample& from, double decel_mps2, double min_duration_s) noexcept {
  start_ = from;
  const double speed = from.v_WD_mps.norm();
  double T = std::isfinite(min_duration_s) && min_duration_s > 0.0 ? min_duration_s : 1e-3;
  if (std::isfinite(decel_mps2) && decel_mps2 > 0.0 && std::isfinite(speed)) T = std::max(T, 1.5 * speed / decel_mps2);
  duration_s_ = T;
  // P(tau) = P0 + V0 tau + A0/2 tau^2 + c3 tau^3 + c4 tau^4 with P'(1) = P''(1) = 0.
  const Vec3 V0 = from.v_WD_mps * T, A0 = from.a_WD_mps2 * (T * T);
  coeff_[0] = from.p_WD_m;
  coeff_[1] = V0;
  coeff_[2] = 0.5 * A0;
  coeff_[3] = -V0 - (2.0 / 3.0) * A0;
  coeff_[4] = 0.5 * V0 + 0.25 * A0;
  rest_ = TrajectorySample{};
  rest_.p_WD_m = coeff_[0] + coeff_[1] + coeff_[2] + coeff_[3] + coeff_[4];
}

TrajectorySample StopProfile::sample(double t_since_s) const noexcept {
  if (t_since_s <= 0.0) return start_;
  if (t_since_s >= duration_s_) return rest_;
  const double tau = t_since_s / duration_s_;
  const auto& c = coeff_;
  TrajectorySample s;
  s.p_WD_m = c[0] + tau * (c[1] + tau * (c[2] + tau * (c[3] + tau * c[4])));
  s.v_WD_mps = (c[1] + tau * (2.0 * c[2] + tau * (3.0 * c[3] + tau * 4.0 * c[4]))) / duration_s_;
  s.a_WD_mps2 = (2.0 * c[2] + tau * (6.0 * c[3] + tau * 12.0 * c[4])) / (duration_s_ * duration_s_);
  return s;
}

// ------------------------------------------------------------------ PathStop

void PathStop::plan(const Trajectory& path, double t0_s, double decel_mps2, double min_duration_s) noexcept {
  path_ = &path;
  t0_s_ = std::isfinite(t0_s) ? t0_s : 0.0;
  double T = std::isfinite(min_duration_s) && min_duration_s > 0.0 ? min_duration_s : 1e-3;
  if (std::isfinite(decel_mps2) && decel_mps2 > 0.0) {
    // The path speed over the stretch the stop covers (tau in [t0, t0 + T/2])
    // sets T; a longer T covers more path, so iterate a few times.
    constexpr int kSamples = 16, kRounds = 4;
    for (int round = 0; round < kRounds; ++round) {
      double speed_max = 0.0;
      for (int k = 0; k < kSamples; ++k) {
        const double speed = path.sample(t0_s_ + 0.5 * T * k / (kSamples - 1)).v_WD_mps.norm();
        if (std::isfinite(speed)) speed_max = std::max(speed_max, speed);
      }
      const double need = 1.5 * speed_max / decel_mps2;
      if (!(need > T)) break;
      T = need;
    }
  }
  duration_s_ = T;
  rest_ = TrajectorySample{};
  rest_.p_WD_m = path.sample(rest_time_s()).p_WD_m;
}

TrajectorySample PathStop::sample(double t_since_s) const noexcept {
  if (path_ == nullptr) return rest_;
  if (t_since_s >= duration_s_) return rest_;
  const double u = std::max(0.0, t_since_s);
  const double x = u / duration_s_;
  const double rate = 1.0 - x * x * (3.0 - 2.0 * x);           // tau' = 1 - S(x)
  const double rate_dot = -6.0 * x * (1.0 - x) / duration_s_;  // tau''
  const double tau = t0_s_ + u - duration_s_ * x * x * x * (1.0 - 0.5 * x);
  const TrajectorySample p = path_->sample(tau);
  TrajectorySample s;
  s.p_WD_m = p.p_WD_m;
  s.v_WD_mps = p.v_WD_mps * rate;
  s.a_WD_mps2 = p.a_WD_mps2 * (rate * rate) + p.v_WD_mps * rate_dot;
  return s;
}

// ---------------------------------------------------------------- MoveProfile

void MoveProfile::plan(const Vec3& from_m, const Vec3& to_m, double peak_speed_mps, double min_duration_s) noexcept {
  from_m_ = from_m;
  to_m_ = to_m;
  double T = std::isfinite(min_duration_s) && min_duration_s > 0.0 ? min_duration_s : 1e-3;
  const double dist = (to_m - from_m).norm();
  if (std::isfinite(peak_speed_mps) && peak_speed_mps > 0.0 && std::isfinite(dist))
    T = std::max(T, 1.875 * dist / peak_speed_mps);
  duration_s_ = T;
}

TrajectorySample MoveProfile::sample(double t_since_s) const noexcept {
  TrajectorySample s;
  if (!(t_since_s > 0.0)) {
    s.p_WD_m = from_m_;
    return s;
  }
  if (t_since_s >= duration_s_) {
    s.p_WD_m = to_m_;
    return s;
  }
  const double u = t_since_s / duration_s_, T = duration_s_;
  const Vec3 h = to_m_ - from_m_;
  s.p_WD_m = from_m_ + h * (u * u * u * (10.0 + u * (-15.0 + 6.0 * u)));
  s.v_WD_mps = h * (u * u * (30.0 + u * (-60.0 + 30.0 * u)) / T);
  s.a_WD_mps2 = h * (u * (60.0 + u * (-180.0 + 120.0 * u)) / (T * T));
  return s;
}

// ---------------------------------------------------------------- Piecewise
//
// Segment trajectories are sampled at the absolute time t (not segment-local).
// Start times must be finite and strictly increasing (an equal start would
// make the earlier segment unreachable).

PiecewiseTrajectory::PiecewiseTrajectory(std::vector<Segment> segments) : segments_(std::move(segments)) {
  if (segments_.empty()) throw std::invalid_argument("PiecewiseTrajectory: needs at least one segment");
  for (std::size_t k = 0; k < segments_.size(); ++k) {
    if (segments_[k].trajectory == nullptr) {
      throw std::invalid_argument("PiecewiseTrajectory: segment " + std::to_string(k) + " has no trajectory");
    }
    if (!std::isfinite(segments_[k].start_s)) {
      throw std::invalid_argument("PiecewiseTrajectory: segment " + std::to_string(k) + " start time is not finite");
    }
    if (k > 0 && !(segments_[k].start_s > segments_[k - 1].start_s)) {
      throw std::invalid_argument("PiecewiseTrajectory: segment " + std::to_string(k) +
                                  " does not start after segment " + std::to_string(k - 1));
    }
  }
}

TrajectorySample PiecewiseTrajectory::sample(double t_s) const noexcept {
  // Last segment with start <= t; the first one before any start. (NaN t
  // compares false everywhere and lands on the last segment, which gets NaN.)
  const auto it = std::upper_bound(segments_.begin(), segments_.end(), t_s,
                                   [](double t, const Segment& seg) { return t < seg.start_s; });
  const Segment& seg = (it == segments_.begin()) ? segments_.front() : *(it - 1);
  return seg.trajectory->sample(t_s);
}

double PiecewiseTrajectory::end_time_s() const noexcept {
  const Segment& last = segments_.back();
  return std::max(last.start_s, last.trajectory->end_time_s());
}

// ---------------------------------------------------------------- Waypoints
//
// Cubic spline in moment form: M_i = p''(t_i), h_i = t_{i+1} - t_i.
//   interior:  h_{i-1} M_{i-1} + 2 (h_{i-1} + h_i) M_i + h_i M_{i+1}
//                = 6 [ (p_{i+1} - p_i) / h_i - (p_i - p_{i-1}) / h_{i-1} ]
//   clamped (zero end slope):
//              2 h_0 M_0 + h_0 M_1 = 6 (p_1 - p_0) / h_0
//              h_{n-2} M_{n-2} + 2 h_{n-2} M_{n-1} = -6 (p_{n-1} - p_{n-2}) / h_{n-2}
// The matrix is the same for all three axes (strictly diagonally dominant),
// so one Thomas sweep with Vec3 right-hand sides solves them all.
// Inside [t_0, t_{n-1}] the spline is evaluated (so a(t_0) = M_0, generally
// non-zero); strictly outside, the end waypoint is held with v = a = 0.

WaypointTrajectory::WaypointTrajectory(std::vector<Waypoint> waypoints) : waypoints_(std::move(waypoints)) {
  const std::size_t n = waypoints_.size();
  if (n < 2) {
    throw std::invalid_argument("WaypointTrajectory: needs at least 2 waypoints (got " + std::to_string(n) + ")");
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(waypoints_[i].t_s)) {
      throw std::invalid_argument("WaypointTrajectory: waypoint " + std::to_string(i) + " time is not finite");
    }
    if (!all_finite(waypoints_[i].p_WD_m)) {
      throw std::invalid_argument("WaypointTrajectory: waypoint " + std::to_string(i) + " position is not finite");
    }
    if (i > 0 && !(waypoints_[i].t_s > waypoints_[i - 1].t_s)) {
      throw std::invalid_argument("WaypointTrajectory: waypoint " + std::to_string(i) +
                                  " time is not after the previous waypoint's");
    }
  }

  // Tridiagonal system: sub[i] M_{i-1} + diag[i] M_i + sup[i] M_{i+1} = rhs[i].
  std::vector<double> diag(n), sup(n, 0.0);
  std::vector<Vec3> rhs(n);
  std::vector<double> sub(n, 0.0);
  auto h = [&](std::size_t i) { return waypoints_[i + 1].t_s - waypoints_[i].t_s; };
  auto slope = [&](std::size_t i) -> Vec3 { return (waypoints_[i + 1].p_WD_m - waypoints_[i].p_WD_m) / h(i); };
  diag[0] = 2.0 * h(0);
  sup[0] = h(0);
  rhs[0] = 6.0 * slope(0);  // zero start velocity
  for (std::size_t i = 1; i + 1 < n; ++i) {
    sub[i] = h(i - 1);
    diag[i] = 2.0 * (h(i - 1) + h(i));
    sup[i] = h(i);
    rhs[i] = 6.0 * (slope(i) - slope(i - 1));
  }
  sub[n - 1] = h(n - 2);
  diag[n - 1] = 2.0 * h(n - 2);
  rhs[n - 1] = -6.0 * slope(n - 2);  // zero end velocity

  // Thomas algorithm (forward elimination, back substitution).
  for (std::size_t i = 1; i < n; ++i) {
    const double m = sub[i] / diag[i - 1];
    diag[i] -= m * sup[i - 1];
    rhs[i] -= m * rhs[i - 1];
  }
  second_derivative_.assign(n, Vec3::Zero());
  second_derivative_[n - 1] = rhs[n - 1] / diag[n - 1];
  for (std::size_t i = n - 1; i-- > 0;) {
    second_derivative_[i] = (rhs[i] - sup[i] * second_derivative_[i + 1]) / diag[i];
  }
  for (const Vec3& m : second_derivative_) {
    if (!all_finite(m)) {
      throw std::invalid_argument("WaypointTrajectory: spline is not finite (times too close or positions too large)");
    }
  }
}

TrajectorySample WaypointTrajectory::sample(double t_s) const noexcept {
  TrajectorySample s;
  const Waypoint& first = waypoints_.front();
  const Waypoint& last = waypoints_.back();
  if (t_s < first.t_s) {
    s.p_WD_m = first.p_WD_m;
    return s;
  }
  if (t_s > last.t_s) {
    s.p_WD_m = last.p_WD_m;
    return s;
  }
  if (std::isnan(t_s)) {
    s.p_WD_m.setConstant(std::numeric_limits<double>::quiet_NaN());
    s.v_WD_mps = s.p_WD_m;
    s.a_WD_mps2 = s.p_WD_m;
    return s;
  }
  // Interval k with t_k <= t <= t_{k+1} (t = t_{n-1} uses the last interval).
  auto it = std::upper_bound(waypoints_.begin(), waypoints_.end(), t_s,
                             [](double t, const Waypoint& w) { return t < w.t_s; });
  std::size_t k = static_cast<std::size_t>(it - waypoints_.begin());
  k = (k == 0) ? 0 : k - 1;
  if (k + 1 >= waypoints_.size()) k = waypoints_.size() - 2;

  const double t0 = waypoints_[k].t_s, t1 = waypoints_[k + 1].t_s;
  const double h = t1 - t0;
  const double a = t1 - t_s, b = t_s - t0;
  const Vec3& M0 = second_derivative_[k];
  const Vec3& M1 = second_derivative_[k + 1];
  const Vec3 c0 = waypoints_[k].p_WD_m / h - M0 * (h / 6.0);
  const Vec3 c1 = waypoints_[k + 1].p_WD_m / h - M1 * (h / 6.0);
  s.p_WD_m = M0 * (a * a * a / (6.0 * h)) + M1 * (b * b * b / (6.0 * h)) + c0 * a + c1 * b;
  s.v_WD_mps = -M0 * (a * a / (2.0 * h)) + M1 * (b * b / (2.0 * h)) - c0 + c1;
  s.a_WD_mps2 = M0 * (a / h) + M1 * (b / h);
  return s;
}

double WaypointTrajectory::end_time_s() const noexcept { return waypoints_.back().t_s; }

// ---------------------------------------------------------------- Checking
//
// Samples t_begin + k dt while < t_end, then t_end exactly. Per sample the
// order is: finite, workspace (per axis, first axis out), speed, acceleration;
// the first failing sample wins. Limits are inclusive (|v| == max is fine).
// Invalid arguments (non-finite times, t_end < t_begin, dt <= 0 or non-finite)
// give ok = false with reason "invalid check arguments" at t_begin.

TrajectoryCheck check_trajectory(const Trajectory& trajectory, const TrajectoryLimits& limits, double t_begin_s,
                                 double t_end_s, double dt_s) noexcept {
  TrajectoryCheck result;
  if (!std::isfinite(t_begin_s) || !std::isfinite(t_end_s) || !(t_end_s >= t_begin_s) || !std::isfinite(dt_s) ||
      !(dt_s > 0.0)) {
    result.ok = false;
    result.first_bad_time_s = t_begin_s;
    result.reason = "invalid check arguments";
    return result;
  }

  auto check_one = [&](double t) noexcept -> bool {
    const TrajectorySample s = trajectory.sample(t);
    if (!sample_finite(s)) {
      result.reason = "non-finite sample";
    } else {
      for (int i = 0; i < 3; ++i) {
        if (s.p_WD_m[i] < limits.workspace_min_m[i] || s.p_WD_m[i] > limits.workspace_max_m[i]) {
          result.reason = "outside workspace";
          result.axis = i;
          break;
        }
      }
      if (result.axis < 0) {
        if (s.v_WD_mps.norm() > limits.max_speed_mps) {
          result.reason = "speed above limit";
        } else if (s.a_WD_mps2.norm() > limits.max_accel_mps2) {
          result.reason = "acceleration above limit";
        } else {
          return true;
        }
      }
    }
    result.ok = false;
    result.first_bad_time_s = t;
    return false;
  };

  for (long long k = 0;; ++k) {
    const double t = t_begin_s + static_cast<double>(k) * dt_s;
    if (!(t < t_end_s)) break;
    if (!check_one(t)) return result;
  }
  check_one(t_end_s);
  return result;
}

}  // namespace cdpr
