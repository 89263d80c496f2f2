// Whole-trajectory verification before motion (control/trajectory_verify.hpp).
#include "control/trajectory_verify.hpp"

#include <Eigen/Cholesky>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <limits>
#include <span>

#include "control/kinematics.hpp"
#include "control/tension_distribution.hpp"

namespace cdpr {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kMaxSamples = 1e8;
constexpr std::array<char, 3> kAxisNames{'x', 'y', 'z'};

// printf into a std::string (start-up only: the message of a failed verdict).
[[gnu::format(printf, 1, 2)]] std::string format(const char* fmt, ...) {
  std::array<char, 512> buf{};
  va_list args;
  va_start(args, fmt);
  const int n = std::vsnprintf(buf.data(), buf.size(), fmt, args);
  va_end(args);
  return std::string(buf.data(), static_cast<std::size_t>(std::clamp(n, 0, static_cast<int>(buf.size()) - 1)));
}

[[nodiscard]] bool sample_finite(const TrajectorySample& s) noexcept {
  return s.p_WD_m.allFinite() && s.v_WD_mps.allFinite() && s.a_WD_mps2.allFinite();
}

[[nodiscard]] double cross2(double ax, double ay, double bx, double by) noexcept { return ax * by - ay * bx; }

// +1 if A1..A4 turn counter-clockwise in x-y, -1 if clockwise (shoelace).
[[nodiscard]] double hull_orientation(const RigModel& m) noexcept {
  double area2 = 0.0;
  for (std::size_t i = 0; i < kNumCables; ++i) {
    const Vec3& a = m.p_WA[i];
    const Vec3& b = m.p_WA[(i + 1) % kNumCables];
    area2 += cross2(a.x(), a.y(), b.x(), b.y());
  }
  return area2 >= 0.0 ? 1.0 : -1.0;
}

// The first edge A_i -> A_{i+1} that p is not strictly inside of, or -1. For
// the convex quadrilateral the loader requires this is "strictly inside".
[[nodiscard]] int hull_edge_outside(const RigModel& m, double orientation, const Vec3& p) noexcept {
  for (std::size_t i = 0; i < kNumCables; ++i) {
    const Vec3& a = m.p_WA[i];
    const Vec3& b = m.p_WA[(i + 1) % kNumCables];
    if (!(orientation * cross2(b.x() - a.x(), b.y() - a.y(), p.x() - a.x(), p.y() - a.y()) > 0.0)) {
      return static_cast<int>(i);
    }
  }
  return -1;
}

[[nodiscard]] double lowest_pulley_m(const RigModel& m) noexcept {
  double h = kInf;
  for (const Vec3& a : m.p_WA) h = std::min(h, a.z());
  return h;
}

// For an infeasible force: every exact solution is T = T_p + lambda n. Pick
// the lambda that minimises the largest bound violation
//   g(lambda) = max_i max(T_i(lambda) - T_max, T_min - T_i(lambda))
// (convex, piecewise linear: its minimum is where a rising and a falling
// line cross, so the 28 pairwise crossings of the 8 lines contain it) and
// report the cable that violates most there: the tension it would need even
// with the best use of the redundancy.
struct TensionNeed {
  int cable = 0;
  double need_N = 0.0;
  bool above_max = true;
};

[[nodiscard]] TensionNeed worst_cable(const Mat34& W, const Vec3& force_N, double lo, double hi) noexcept {
  const Mat3 WWt = W * W.transpose();
  const Vec4 T_p = W.transpose() * WWt.ldlt().solve(force_N);
  const Vec4 n = null_space_direction(W);
  // Line j: value = offset[j] + slope[j] * lambda; j = 2 i (above max), 2 i + 1 (below min).
  std::array<double, 2 * kNumCables> offset{}, slope{};
  for (int i = 0; i < kNumCables; ++i) {
    offset[2 * i] = T_p(i) - hi;
    slope[2 * i] = n(i);
    offset[2 * i + 1] = lo - T_p(i);
    slope[2 * i + 1] = -n(i);
  }
  auto g = [&](double lambda, int& arg) {
    double worst = -kInf;
    for (std::size_t j = 0; j < offset.size(); ++j) {
      const double v = offset[j] + slope[j] * lambda;
      if (v > worst) {
        worst = v;
        arg = static_cast<int>(j);
      }
    }
    return worst;
  };
  int best_line = 0;
  double best_lambda = 0.0;
  double best = g(0.0, best_line);
  for (std::size_t a = 0; a < offset.size(); ++a) {
    for (std::size_t b = a + 1; b < offset.size(); ++b) {
      if (slope[a] == slope[b]) continue;
      const double lambda = (offset[b] - offset[a]) / (slope[a] - slope[b]);
      if (!std::isfinite(lambda)) continue;
      int line = 0;
      const double v = g(lambda, line);
      if (v < best) {
        best = v;
        best_line = line;
        best_lambda = lambda;
      }
    }
  }
  TensionNeed need;
  need.cable = best_line / 2;
  need.above_max = (best_line % 2) == 0;
  need.need_N = T_p(need.cable) + best_lambda * n(need.cable);
  return need;
}

[[nodiscard]] std::string vec_text(const Vec3& v) { return format("(%.6g, %.6g, %.6g)", v.x(), v.y(), v.z()); }

// What one instant is checked against, by both verifications.
struct PointBounds {
  const RigModel* model = nullptr;
  double orientation = 1.0;  // of the pulleys' quadrilateral
  double h_m = 0.0;          // lowest pulley
  Vec3 lo_m = Vec3::Zero(), hi_m = Vec3::Zero();
  const char* box_name = "";  // how the message names the box
  TensionSettings tension{};
  const char* floor_name = "";  // how the message names the lower tension bound
};

[[nodiscard]] PointBounds make_bounds(const RigModel& m, double margin_m, double floor_N, const char* box_name,
                                      const char* floor_name) noexcept {
  PointBounds b;
  b.model = &m;
  b.orientation = hull_orientation(m);
  b.h_m = lowest_pulley_m(m);
  b.lo_m = m.workspace_min_m - Vec3::Constant(margin_m);
  b.hi_m = m.workspace_max_m + Vec3::Constant(margin_m);
  b.box_name = box_name;
  // The cycle's tension settings (ControlCycle's constructor); the vertical
  // weight only shapes the infeasible fallback, not the feasibility test.
  b.tension = tension_settings_for(m);
  b.tension.tension_min_N = floor_N;
  b.floor_name = floor_name;
  return b;
}

// A violation found at one instant: reason, value, limit, axis / cable and text.
struct PointFault {
  TrajectoryViolation reason = TrajectoryViolation::kNone;
  double value = 0.0, limit = 0.0;
  int axis = -1, cable = -1;
  double shortfall_N = 0.0;  // kTensionInfeasible: |m (a + g) - the closest force the distribution reaches|
  std::string what;
};

void record_failure(TrajectoryVerdict& v, double t, const PointFault& f, const std::string& prefix) {
  v.ok = false;
  v.first_bad_time_s = t;
  v.reason = f.reason;
  v.value = f.value;
  v.limit = f.limit;
  v.axis = f.axis;
  v.cable = f.cable;
  v.message = prefix + f.what;
}

// Finite, strictly below the pulleys, strictly inside their quadrilateral,
// inside the box: false with `f` filled in on the first that fails.
[[nodiscard]] bool geometry_ok(const PointBounds& b, const TrajectorySample& s, PointFault& f) {
  const Vec3& p = s.p_WD_m;
  if (!sample_finite(s)) {
    f.reason = TrajectoryViolation::kNonFinite;
    f.what = "the reference is not finite (p " + vec_text(p) + " m, v " + vec_text(s.v_WD_mps) + " m/s, a " +
             vec_text(s.a_WD_mps2) + " m/s^2)";
    return false;
  }
  if (!(p.z() < b.h_m)) {
    f.reason = TrajectoryViolation::kAbovePulleys;
    f.value = p.z();
    f.limit = b.h_m;
    f.what = format("grab at z = %.6g m is not below the pulleys (height %.6g m)", p.z(), b.h_m);
    return false;
  }
  if (const int edge = hull_edge_outside(*b.model, b.orientation, p); edge >= 0) {
    f.reason = TrajectoryViolation::kOutsidePulleyHull;
    f.cable = edge;
    f.what = format(
        "grab at (x, y) = (%.6g, %.6g) m is not inside the pulleys' x-y quadrilateral (edge A%d-A%d): "
        "four pulling cables cannot hold it",
        p.x(), p.y(), edge + 1, (edge + 1) % kNumCables + 1);
    return false;
  }
  // Same limits, order and inclusivity as check_trajectory.
  for (int i = 0; i < 3; ++i) {
    if (p[i] < b.lo_m[i] || p[i] > b.hi_m[i]) {
      f.reason = TrajectoryViolation::kOutsideWorkspace;
      f.axis = i;
      f.value = p[i];
      f.limit = p[i] < b.lo_m[i] ? b.lo_m[i] : b.hi_m[i];
      f.what = "position " + vec_text(p) +
               format(" m is outside %s (%c in [%g, %g] m)", b.box_name, kAxisNames[static_cast<std::size_t>(i)],
                      b.lo_m[i], b.hi_m[i]);
      return false;
    }
  }
  return true;
}

// The force the reference needs from the nominal model the laws use
// (tau = M0 a + G0, C0 = 0) within the tension bounds; `tr` gets the
// distribution. False with `f` filled in when it is infeasible.
[[nodiscard]] bool tensions_ok(const PointBounds& b, const TrajectorySample& s, TensionResult& tr, PointFault& f) {
  const RigModel& m = *b.model;
  const Vec3& p = s.p_WD_m;
  const Vec3 force_N = m.mass_kg * (s.a_WD_mps2 + Vec3(0.0, 0.0, m.gravity_mps2));
  const Mat34 W = structure_matrix(cable_jacobian(m, p));
  tr = distribute_tensions(W, force_N, b.tension);
  if (tr.feasible) return true;
  f.shortfall_N = (tr.force_N - force_N).norm();
  const double lo = b.tension.tension_min_N;
  const TensionNeed need = worst_cable(W, force_N, lo, m.tension_max_N);
  f.reason = TrajectoryViolation::kTensionInfeasible;
  f.cable = need.cable;
  f.value = need.need_N;
  f.limit = need.above_max ? m.tension_max_N : lo;
  f.what = format("cable %d would need %.6g N %s %s %g N", need.cable + 1, need.need_N, need.above_max ? ">" : "<",
                  need.above_max ? "tension max" : b.floor_name, f.limit) +
           (need.above_max ? "" : " (cables only pull)") + " for the force m (a + g) = " + vec_text(force_N) +
           " N at " + vec_text(p) + " m";
  return false;
}

}  // namespace

std::string_view trajectory_violation_name(TrajectoryViolation v) noexcept {
  switch (v) {
    case TrajectoryViolation::kNone: return "none";
    case TrajectoryViolation::kInvalidArguments: return "invalid arguments";
    case TrajectoryViolation::kNonFinite: return "non-finite sample";
    case TrajectoryViolation::kAbovePulleys: return "not below the pulleys";
    case TrajectoryViolation::kOutsidePulleyHull: return "outside the pulleys' quadrilateral";
    case TrajectoryViolation::kOutsideWorkspace: return "outside workspace";
    case TrajectoryViolation::kSpeedAboveLimit: return "speed above limit";
    case TrajectoryViolation::kAccelerationAboveLimit: return "acceleration above limit";
    case TrajectoryViolation::kTensionInfeasible: return "tension infeasible";
  }
  return "unknown";
}

TrajectoryVerdict verify_trajectory(const RigModel& model, const Trajectory& trajectory, double duration_s,
                                    double step_s) {
  TrajectoryVerdict verdict;
  if (!std::isfinite(duration_s) || !(duration_s >= 0.0) || !std::isfinite(step_s) || !(step_s > 0.0) ||
      !(duration_s / step_s <= kMaxSamples)) {
    verdict.ok = false;
    verdict.reason = TrajectoryViolation::kInvalidArguments;
    verdict.message =
        format("cannot verify: duration %g s, step %g s (need a finite duration >= 0 and a step > 0, at most %g steps)",
               duration_s, step_s, kMaxSamples);
    return verdict;
  }

  const PointBounds bounds = make_bounds(model, 0.0, model.tension_min_N, "the workspace", "tension min");
  bool any_tension = false;

  auto fail = [&](double t, const PointFault& f) {
    record_failure(verdict, t, f, format("t = %.3f s: ", t));
    return false;
  };

  // One instant; false (and the verdict filled in) on the first violation.
  auto check = [&](double t) -> bool {
    ++verdict.samples;
    const TrajectorySample s = trajectory.sample(t);
    PointFault f;
    if (!geometry_ok(bounds, s, f)) return fail(t, f);
    const double speed = s.v_WD_mps.norm();
    if (speed > model.max_speed_mps) {
      f.reason = TrajectoryViolation::kSpeedAboveLimit;
      f.value = speed;
      f.limit = model.max_speed_mps;
      f.what = format("speed %.6g m/s > max speed %g m/s", speed, model.max_speed_mps);
      return fail(t, f);
    }
    const double accel = s.a_WD_mps2.norm();
    if (accel > model.max_accel_mps2) {
      f.reason = TrajectoryViolation::kAccelerationAboveLimit;
      f.value = accel;
      f.limit = model.max_accel_mps2;
      f.what = format("acceleration %.6g m/s^2 > max acceleration %g m/s^2", accel, model.max_accel_mps2);
      return fail(t, f);
    }
    TensionResult tr;
    if (!tensions_ok(bounds, s, tr, f)) return fail(t, f);
    const double hi = tr.tension_N.maxCoeff(), lo = tr.tension_N.minCoeff();
    verdict.max_tension_N = any_tension ? std::max(verdict.max_tension_N, hi) : hi;
    verdict.min_tension_N = any_tension ? std::min(verdict.min_tension_N, lo) : lo;
    any_tension = true;
    return true;
  };

  // Extra instants, merged into the grid in time order: a spline's knots,
  // the trajectory's end time, then duration_s.
  std::span<const WaypointTrajectory::Waypoint> knots;
  if (const auto* wp = dynamic_cast<const WaypointTrajectory*>(&trajectory)) knots = wp->waypoints();
  std::size_t j = 0;
  while (j < knots.size() && knots[j].t_s < 0.0) ++j;
  const double end_s = trajectory.end_time_s();
  bool end_pending = std::isfinite(end_s) && end_s >= 0.0 && end_s < duration_s;
  double last = -kInf;
  for (long long k = 0;;) {
    double tg = static_cast<double>(k) * step_s;
    if (!(tg < duration_s)) tg = kInf;
    const double tk = (j < knots.size() && knots[j].t_s < duration_s) ? knots[j].t_s : kInf;
    const double te = end_pending ? end_s : kInf;
    const double t = std::min({tg, tk, te});
    if (t == kInf) break;
    if (t == tg) ++k;
    if (t == tk) ++j;
    if (t == te) end_pending = false;
    if (t <= last) continue;
    last = t;
    if (!check(t)) return verdict;
  }
  if (duration_s > last) check(duration_s);
  return verdict;
}

TrajectoryVerdict verify_stop_paths(const RigModel& model, const StopPathSettings& st, const Trajectory& trajectory,
                                    double duration_s, double step_s) {
  TrajectoryVerdict verdict;
  const bool settings_ok =
      st.stop_decel_mps2 > 0.0 && std::isfinite(st.stop_decel_mps2) && st.fault_stop_decel_mps2 > 0.0 &&
      std::isfinite(st.fault_stop_decel_mps2) && std::isfinite(st.stop_min_s) && st.stop_min_s >= 0.0 &&
      st.landing_m.allFinite() && st.landing_speed_mps > 0.0 && std::isfinite(st.landing_speed_mps) &&
      std::isfinite(st.landing_min_s) && st.landing_min_s >= 0.0 && std::isfinite(st.workspace_margin_m) &&
      st.workspace_margin_m >= 0.0 && st.samples_per_path >= 2 && st.samples_per_path <= 1000 &&
      std::isfinite(st.force_shortfall_max_N) && st.force_shortfall_max_N >= 0.0 && std::isfinite(st.vertical_weight) &&
      st.vertical_weight > 0.0;
  if (!std::isfinite(duration_s) || !(duration_s >= 0.0) || !std::isfinite(step_s) || !(step_s > 0.0) ||
      !(duration_s / step_s <= 1e7) || !settings_ok) {
    verdict.ok = false;
    verdict.reason = TrajectoryViolation::kInvalidArguments;
    verdict.message =
        format("cannot verify the stop paths: duration %g s, step %g s, or the stop settings", duration_s, step_s);
    return verdict;
  }
  // The cycle's own tension settings: the shortfall is that of the force it
  // would fly.
  PointBounds bounds = make_bounds(model, st.workspace_margin_m, model.tension_min_N,
                                   "the workspace grown by its margin", "tension min");
  bounds.tension.vertical_weight = st.vertical_weight;
  // One instant of a path; false (verdict filled in) on a violation.
  auto check = [&](double t, const TrajectorySample& s, const std::string& path, double along_s) -> bool {
    PointFault f;
    TensionResult tr;
    bool ok = geometry_ok(bounds, s, f);
    if (ok && !tensions_ok(bounds, s, tr, f)) {
      // Infeasible: the closest reachable force may still be near enough.
      const double shortfall_N = f.shortfall_N;
      ok = shortfall_N <= st.force_shortfall_max_N;
      if (ok && shortfall_N > verdict.max_force_shortfall_N) {
        verdict.max_force_shortfall_N = shortfall_N;
        verdict.max_force_shortfall_time_s = t;
      }
      if (!ok)
        f.what +=
            format("; the closest reachable force misses it by %.3g N > %g N", shortfall_N, st.force_shortfall_max_N);
    }
    if (ok) {
      ++verdict.samples;
      return true;
    }
    record_failure(verdict, t, f, format("t = %.3f s: %s, %.3f s into it: ", t, path.c_str(), along_s));
    return false;
  };
  const int n = st.samples_per_path;
  auto check_stop_and_landing = [&](double t, double decel, const char* kind) -> bool {
    PathStop stop;
    stop.plan(trajectory, t, decel, st.stop_min_s);
    const std::string stop_name = format("a %s stop along the path from here (%g m/s^2)", kind, decel);
    for (int k = 0; k < n; ++k) {
      const double u = stop.duration_s() * k / (n - 1);
      if (!check(t, stop.sample(u), stop_name, u)) return false;
    }
    MoveProfile landing;
    landing.plan(stop.rest_point_m(), st.landing_m, st.landing_speed_mps, st.landing_min_s);
    const std::string land_name = format("the landing after a %s stop from here, from ", kind) +
                                  vec_text(stop.rest_point_m()) + " m to " + vec_text(st.landing_m) + " m";
    for (int k = 0; k < n; ++k) {
      const double u = landing.duration_s() * k / (n - 1);
      if (!check(t, landing.sample(u), land_name, u)) return false;
    }
    return true;
  };
  for (long long k = 0;; ++k) {
    double t = static_cast<double>(k) * step_s;
    const bool last = !(t < duration_s);
    if (last) t = duration_s;
    if (!check_stop_and_landing(t, st.stop_decel_mps2, "normal")) return verdict;
    if (!check_stop_and_landing(t, st.fault_stop_decel_mps2, "fault")) return verdict;
    if (last) break;
  }
  return verdict;
}

}  // namespace cdpr
