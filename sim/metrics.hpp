// Run metrics and the per-period log, shared by `winchsim run` (plant
// coupled to the cycle) and `winchctl --sim` (the firmware over the bus), so
// both report the same figures the same way.
#pragma once

#include <filesystem>
#include <limits>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "control/histogram.hpp"
#include "control/rig_model.hpp"
#include "control/types.hpp"
#include "sim/smoothness.hpp"

namespace cdpr {

inline constexpr double kNotMeasured = std::numeric_limits<double>::quiet_NaN();

// One control period, as logged (CSV header in log_csv_header()).
struct LogRow {
  double t_s;
  Vec3 p_WG_m, p_WD_m, v_WG_mps, v_WD_mps;  // true state and reference
  Vec4 tension_cmd_N;
  Vec4 tension_true_N;  // the plant's, at the period's first sample instant (Tt1_N..)
  Vec3 d_hat_N, d_true_N;
  Vec4 length_m;    // measured
  Vec3 p_WG_est_m;  // forward kinematics
};

// A figure is measured in this run or it is not there: a figure over a
// window that holds no period is NaN (each component), one that this kind of
// run does not measure is empty (std::optional), never a 0 that was not
// measured; metrics_to_json writes both as null.
struct Metrics {
  std::string scenario, controller, plant;
  double rate_hz = 0, duration_s = 0, settle_s = 0;
  long samples = 0;                       // periods measured (winchctl --sim: in TRACKING)
  long steady_state_samples = 0;          // of them at t >= settle_s; 0: the steady-state figures are NaN
  double last_sample_t_s = kNotMeasured;  // t of the last period measured
  // Over t >= settle_s (the steady state):
  Vec3 rms_position_error_m = Vec3::Constant(kNotMeasured);
  Vec3 max_position_error_m = Vec3::Constant(kNotMeasured);
  Vec3 max_velocity_error_pct = Vec3::Constant(kNotMeasured);  // NaN on an axis whose desired speed stayed 0
  long tension_infeasible_cycles_after_settle = 0;             // null in JSON with the window empty
  // none: the error was above 1 mm at the last period measured (or none was measured)
  std::optional<double> time_to_1mm_s;
  double transient_max_error_m = kNotMeasured;  // over t < settle_s
  double tension_min_N = kNotMeasured, tension_max_N = kNotMeasured;
  double tension_min_limit_N = 0, tension_max_limit_N = 0;
  long tension_infeasible_cycles = 0;
  long fault_cycles = 0;  // cycles whose fault was other than tension_infeasible
  double fk_residual_max_m = kNotMeasured;
  // Smoothness of the commanded and of the true (plant) tensions over the
  // steady state (sim/smoothness.hpp), from tension_samples samples at
  // tension_sample_rate_hz (>= 1 kHz); NaN: not measured.
  double tension_sample_rate_hz = kNotMeasured;
  long tension_samples = 0;                // stored and measured (at most kSmoothnessMaxWindow_s of them)
  long tension_samples_over_capacity = 0;  // of the steady state, past that: not in the figures
  TensionSmoothness tension_cmd_smoothness, tension_true_smoothness;
  // The tensions' component along the null space of the structure matrix
  // (n, unit, W n = 0, n(0) >= 0: all four cables pulling against each
  // other, no force on the grab) over every steady-state sample instant
  // (not capped like the store): n . T of the
  // distribution's command and of the plant's true tensions, their means,
  // and the RMS and largest |n . (T_true - T_cmd)|: the force fight the
  // drives add on their own (issue 11). NaN: not measured.
  double null_space_cmd_mean_N = kNotMeasured, null_space_true_mean_N = kNotMeasured;
  double null_space_fight_rms_N = kNotMeasured, null_space_fight_max_N = kNotMeasured;
  // Over the steady state: RMS per axis of the position error as the law
  // saw it, e = (the estimate it was given) - reference. Beside the true
  // error: with the plant's geometry off the model's (pulleys, drum radii)
  // the law drives this one to its nominal size while the true error keeps
  // the geometry's, which no encoder-fed law can see (calibration's, issue
  // 13). NaN: not measured.
  Vec3 rms_estimated_position_error_m = Vec3::Constant(kNotMeasured);
  // Measured by winchsim run only (the law's step on the host's clock, and
  // simulated per wall seconds); winchctl --sim does not time them.
  std::optional<double> control_step_ns_median, control_step_ns_p99;
  std::optional<double> realtime_factor;
  bool diverged = false;  // true state left a 100 m ball or went non-finite
};

// The steady-state window (t >= settle_s) held no period: why, in one line
// naming the settle time and the last period measured, for stderr. Empty
// when the window has periods.
[[nodiscard]] std::string steady_state_warning(const Metrics& m);

// The true lumped disturbance the observer should see, averaged over one
// period of length dt_s: d = M0 (v_after - v_before) / dt + G0 - W(q_before) T_cmd
// (docs/derivation.md section 3). Logged as dx_N..dz_N.
[[nodiscard]] Vec3 lumped_disturbance_N(const RigModel& model, const Vec3& p_before_m, const Vec3& v_before_mps,
                                        const Vec3& v_after_mps, const Vec4& tension_cmd_N, double dt_s) noexcept;

// Running accumulators: metrics need no stored log. add() once per period.
// The smoothness figures need the steady state's tension samples: a store
// for at most tension_capacity sample instants (allocated and touched here,
// none in add_tension_samples), tension_samples_per_period of them per
// period; capacity 0: not measured.
class MetricsAccumulator {
 public:
  MetricsAccumulator(double settle_s, double dt_s, int tension_samples_per_period = 1,
                     std::size_t tension_capacity = 0);
  // e = true position - reference, ve = true velocity - reference velocity.
  // step_ns: the control step's time, none where the run does not time it.
  void add(double t_s, const Vec3& e, const Vec3& ve, const Vec3& v_ref, const Vec4& tension_cmd_N,
           bool tension_feasible, bool other_fault, double fk_residual_m, std::optional<double> step_ns) noexcept;
  // The tensions of the period starting at t_s, at its sub-period sample
  // instants: the command (held over the period) and the plant's true
  // tension at each instant (true_N.size() samples, normally
  // tension_samples_per_period). Stored when t_s >= settle_s.
  // null_direction: n at the period's true position (null_space_direction
  // of the model's structure matrix there), for the null-space figures.
  void add_tension_samples(double t_s, const Vec4& commanded_N, std::span<const Vec4> true_N,
                           const Vec4& null_direction) noexcept;
  // The period's position error as the law saw it (its input minus the reference).
  void add_estimated_error(double t_s, const Vec3& estimated_error_m) noexcept;
  // Fills every field computed from the periods (not the names, limits,
  // rate or realtime factor).
  void finish(Metrics& m) const;

 private:
  double settle_s_, dt_s_;
  Vec3 sum_sq_ = Vec3::Zero(), max_err_ = Vec3::Zero(), max_verr_ = Vec3::Zero(), max_vd_ = Vec3::Zero();
  long n_ = 0, n_steady_ = 0, n_transient_ = 0;
  double last_t_ = kNotMeasured;
  double last_above_1mm_s_ = -1.0;
  double transient_max_ = 0.0;
  double tmin_ = 1e300, tmax_ = -1e300;
  long infeasible_ = 0, infeasible_after_settle_ = 0, fault_cycles_ = 0;
  double fk_residual_max_ = 0.0;
  LogHistogram step_ns_{1.0};  // fixed memory: runs of any length
  TensionSampleStore tensions_;
  long n_null_ = 0;
  double null_cmd_sum_ = 0.0, null_true_sum_ = 0.0, null_fight_sq_ = 0.0, null_fight_max_ = 0.0;
  long n_est_ = 0;
  Vec3 est_sum_sq_ = Vec3::Zero();
};

// The sample instants to reserve for a steady state of steady_s at
// samples_per_period per period of dt_s (a few periods of margin), capped
// at kSmoothnessMaxWindow_s.
[[nodiscard]] std::size_t tension_store_capacity(double steady_s, double dt_s, int samples_per_period) noexcept;

// Writes text to a file, creating its folder; throws with the path on failure.
void write_text_file(const std::filesystem::path& path, const std::string& text);

// The worst cable's ripple and HF share, commanded / true, in one line for
// the console ("n/a" where not measured).
[[nodiscard]] std::string smoothness_summary(const Metrics& m);

[[nodiscard]] nlohmann::json metrics_to_json(const Metrics& m);
[[nodiscard]] const char* log_csv_header() noexcept;
void write_log_csv(const std::filesystem::path& path, const std::vector<LogRow>& rows);

}  // namespace cdpr
