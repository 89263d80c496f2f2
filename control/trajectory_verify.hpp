// Before any motion: verify a whole reference trajectory against a rig, with
// the first offending time and the reason (docs/config.md, "Validation").
//
// Start-up only, called once before the grab moves: it samples the trajectory
// a few thousand times and formats a message on failure (the only allocation).
// The checks are the ones the loop relies on, with the same functions:
//   * the sample is finite;
//   * cable geometry: the grab strictly below every pulley, and its x-y
//     position strictly inside the pulleys' quadrilateral (where four cables
//     that only pull can hold it against gravity);
//   * the workspace box, max speed, max acceleration (RigModel limits,
//     inclusive, as check_trajectory);
//   * tension feasibility: the force the reference needs from the nominal
//     model the laws use (docs/derivation.md section 3, M0 = m I, C0 = 0,
//     G0 = m g e_z), tau = M0 a_d + G0, must be produced by
//     distribute_tensions with the cycle's settings (T in [tension_min_N,
//     tension_max_N], reference tension_reference_N).
// Margin: none beyond the rig's own bounds. The feed-forward of the
// reference alone (zero tracking error, zero disturbance) must be feasible
// within [tension_min_N, tension_max_N] exactly as the cycle would distribute
// it (the cycle flags kTensionInfeasible on the same test); the feedback the
// law adds on top is not budgeted. max_tension_N / min_tension_N in the
// verdict tell how close to the bounds the path comes.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "control/rig_model.hpp"
#include "control/trajectory.hpp"

namespace cdpr {

enum class TrajectoryViolation : std::uint8_t {
  kNone = 0,
  kInvalidArguments = 1,        // duration_s / step_s unusable: nothing was sampled
  kNonFinite = 2,               // position, velocity or acceleration NaN/inf
  kAbovePulleys = 3,            // grab not strictly below the lowest pulley
  kOutsidePulleyHull = 4,       // x-y not strictly inside the pulleys' quadrilateral
  kOutsideWorkspace = 5,        // outside [workspace_min_m, workspace_max_m]
  kSpeedAboveLimit = 6,         // |v| > max_speed_mps
  kAccelerationAboveLimit = 7,  // |a| > max_accel_mps2
  kTensionInfeasible = 8,       // M0 a + G0 not producible within the tension bounds
};

[[nodiscard]] std::string_view trajectory_violation_name(TrajectoryViolation v) noexcept;

struct TrajectoryVerdict {
  bool ok = true;
  double first_bad_time_s = 0.0;  // time of the first offending sample (when !ok)
  TrajectoryViolation reason = TrajectoryViolation::kNone;
  int axis = -1;   // kOutsideWorkspace: 0..2 (x, y, z), the first axis out
  int cable = -1;  // kTensionInfeasible: the worst cable 0..3 (A1..A4);
                   // kOutsidePulleyHull: the edge A(cable+1) -> A(cable+2) crossed
  // The offending value and the limit it breaks, in the SI unit of the
  // reason: z in m (kAbovePulleys, limit = lowest pulley height), coordinate
  // in m (kOutsideWorkspace, the bound crossed), m/s, m/s^2, N (the tension
  // the worst cable would need at best, and tension_min_N or tension_max_N);
  // 0 for the other reasons.
  double value = 0.0;
  double limit = 0.0;
  long long samples = 0;  // instants checked (up to and including the offending one)
  // Over the checked samples whose tensions were feasible: the extreme
  // cable tensions the cycle's distribution gives for the feed-forward force.
  double max_tension_N = 0.0;
  double min_tension_N = 0.0;
  // verify_stop_paths: the largest |force wanted - force reachable| over the
  // checked samples (within force_shortfall_max_N), N, and the trajectory
  // instant of the stop it occurs on (on the stop or on the landing after it).
  double max_force_shortfall_N = 0.0;
  double max_force_shortfall_time_s = 0.0;
  std::string message;  // "" when ok, else e.g. "t = 3.210 s: cable 2 would need 1204 N > tension max 1000 N ..."
};

// Samples t = 0, step_s, 2 step_s, ... below duration_s, plus, in time order:
// the trajectory's end_time_s() when it lies in [0, duration_s), every knot
// of a WaypointTrajectory in [0, duration_s) (a cubic spline's acceleration
// peaks there), and duration_s itself exactly. Per sample the checks run in
// the order listed at the top of this file; the first failing sample wins.
// A violation that lasts longer than step_s is always found; shorter ones
// between two samples can be missed, so pass the control period (1 / rate,
// e.g. 1e-3 s at 1 kHz) or less. duration_s must be finite and >= 0, step_s
// finite and > 0, and duration_s / step_s at most 1e8 (else
// kInvalidArguments at t = 0, nothing sampled).
[[nodiscard]] TrajectoryVerdict verify_trajectory(const RigModel& model, const Trajectory& trajectory,
                                                  double duration_s, double step_s);

// The paths the firmware would fly if it had to stop at any instant of the
// trajectory (firmware/firmware.cpp): a PathStop along the trajectory from
// that instant with the normal end's deceleration (HOLDING) and with the
// fault deceleration (FAULT_HOLD), then, from each stop's rest point, the
// MoveProfile of LANDING to the landing pose. Given by the caller (control/
// does not read configs; winchctl takes them from FirmwareSettings and the
// rig file's `safety:` section).
struct StopPathSettings {
  double stop_decel_mps2 = 5.0;
  double fault_stop_decel_mps2 = 15.0;
  double stop_min_s = 0.2;
  Vec3 landing_m = Vec3::Zero();
  double landing_speed_mps = 1.0;
  double landing_min_s = 0.5;
  // The workspace box may be left by at most this much on a stop (the
  // workspace fault's margin): a stop cannot be shortened after the fact.
  double workspace_margin_m = 0.1;
  // Where no tensions in [tension_min_N, tension_max_N] reach m (a + g), the
  // cycle flies the closest force its distribution finds (vertical_weight:
  // CycleSettings' priority of the vertical component): a stop may miss the
  // wanted force by at most this much, N (its deceleration is then off by
  // at most force_shortfall_max_N / m). 0: every instant must be feasible.
  double force_shortfall_max_N = 0.0;
  double vertical_weight = 100.0;
  int samples_per_path = 16;  // instants checked along each stop and each landing (>= 2)
};

// For the trajectory's instants t = 0, step_s, ... (and duration_s), each of
// those paths, sampled at samples_per_path instants, must stay strictly below
// the pulleys and inside their quadrilateral, inside the workspace box grown
// by workspace_margin_m, and have a feasible tension distribution for
// m (a + g) as verify_trajectory() (the cycle's tension bounds), or the
// cycle's closest force must come within force_shortfall_max_N of it. Speed and acceleration limits
// are not applied (a stop only slows down; its deceleration is the setting's).
// The verdict's time is the trajectory instant the stop starts from; the
// message says which path failed and where along it. Start-up only (formats
// a message on failure). Stop paths move continuously with their start, so
// a step of 10 ms is plenty; duration_s / step_s at most 1e7.
[[nodiscard]] TrajectoryVerdict verify_stop_paths(const RigModel& model, const StopPathSettings& settings,
                                                  const Trajectory& trajectory, double duration_s, double step_s);

}  // namespace cdpr
