// Tension distribution: find cable tensions T in [T_min, T_max]^4 with
// W T = f (f = wanted generalised force on the grab, N).
//
// 3 DOF, 4 cables: W (3x4) has a one-dimensional null space n (W n = 0).
// Feasible case: T = T_p + lambda n with T_p = W^+ f; the box gives an
// interval for lambda; choose the lambda whose T is closest (Euclidean) to
// the reference tension vector, clamped into the interval (exact, closed form).
// Infeasible case (empty interval): solve the box-constrained least squares
//   min_T (W T - f)^T Q (W T - f) + eps |T - T_ref|^2,  T_min <= T_i <= T_max
// with Q = diag(1, 1, vertical_weight): the vertical (gravity-holding) force
// has priority over sideways tracking. A small primal active-set solver gives
// the exact minimiser in a bounded number of iterations. Bounds are never
// violated, in either case.
#pragma once

#include "control/rig_model.hpp"
#include "control/types.hpp"

namespace cdpr {

struct TensionSettings {
  // The box and the reference default to RigModel's (tension_settings_for()
  // takes them from a model).
  double tension_min_N = RigModel::kDefaultTensionMin_N;
  double tension_max_N = RigModel::kDefaultTensionMax_N;
  double tension_reference_N = RigModel::kDefaultTensionReference_N;  // every cable's preferred tension
  double vertical_weight = 100.0;                                     // Q_zz / Q_xx in the infeasible case
  double regularisation = 1e-9;  // eps: tie-break towards T_ref, keeps the QP strictly convex
  int max_active_set_iterations = 24;
};

// The rig's tension box [T_min, T_max] and reference tension (the model's),
// with the infeasible case's vertical weight; the solver settings default.
[[nodiscard]] inline TensionSettings tension_settings_for(
    const RigModel& model, double vertical_weight = TensionSettings{}.vertical_weight) noexcept {
  TensionSettings s;
  s.tension_min_N = model.tension_min_N;
  s.tension_max_N = model.tension_max_N;
  s.tension_reference_N = model.tension_reference_N;
  s.vertical_weight = vertical_weight;
  return s;
}

struct TensionResult {
  Vec4 tension_N = Vec4::Zero();
  Vec3 force_N = Vec3::Zero();  // W * tension_N actually produced
  bool feasible = true;         // false: wanted force not reachable, force_N is the closest
  int iterations = 0;           // active-set iterations (0 in the feasible case)
};

[[nodiscard]] TensionResult distribute_tensions(const Mat34& W, const Vec3& wanted_force_N,
                                                const TensionSettings& settings) noexcept;

// Unit null-space vector of W (W n = 0, |n| = 1), sign fixed so n(0) >= 0.
[[nodiscard]] Vec4 null_space_direction(const Mat34& W) noexcept;

}  // namespace cdpr
