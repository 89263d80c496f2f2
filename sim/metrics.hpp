// Run metrics and the per-period log, shared by `winchsim run` (plant
// coupled to the cycle) and `winchctl --sim` (the firmware over the bus), so
// both report the same figures the same way.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "control/histogram.hpp"
#include "control/rig_model.hpp"
#include "control/types.hpp"

namespace cdpr {

// One control period, as logged (CSV header in log_csv_header()).
struct LogRow {
  double t_s;
  Vec3 p_WG_m, p_WD_m, v_WG_mps, v_WD_mps;  // true state and reference
  Vec4 tension_cmd_N;
  Vec3 d_hat_N, d_true_N;
  Vec4 length_m;    // measured
  Vec3 p_WG_est_m;  // forward kinematics
};

struct Metrics {
  std::string scenario, controller, plant;
  double rate_hz = 0, duration_s = 0, settle_s = 0;
  Vec3 rms_position_error_m = Vec3::Zero();
  Vec3 max_position_error_m = Vec3::Zero();
  Vec3 max_velocity_error_pct = Vec3::Zero();
  std::optional<double> time_to_1mm_s;  // none: the error never stayed within 1 mm
  double transient_max_error_m = 0;
  double tension_min_N = 0, tension_max_N = 0;
  double tension_min_limit_N = 0, tension_max_limit_N = 0;
  long tension_infeasible_cycles = 0;
  long tension_infeasible_cycles_after_settle = 0;
  long fault_cycles = 0;  // cycles whose fault was other than tension_infeasible
  double fk_residual_max_m = 0;
  double control_step_ns_median = 0, control_step_ns_p99 = 0;
  double realtime_factor = 0;
  bool diverged = false;  // true state left a 100 m ball or went non-finite
};

// The true lumped disturbance the observer should see, averaged over one
// period of length dt_s: d = M0 (v_after - v_before) / dt + G0 - W(q_before) T_cmd
// (docs/derivation.md section 3). Logged as dx_N..dz_N.
[[nodiscard]] Vec3 lumped_disturbance_N(const RigModel& model, const Vec3& p_before_m, const Vec3& v_before_mps,
                                        const Vec3& v_after_mps, const Vec4& tension_cmd_N, double dt_s) noexcept;

// Running accumulators: metrics need no stored log. add() once per period.
class MetricsAccumulator {
 public:
  MetricsAccumulator(double settle_s, double dt_s);
  // e = true position - reference, ve = true velocity - reference velocity.
  void add(double t_s, const Vec3& e, const Vec3& ve, const Vec3& v_ref, const Vec4& tension_cmd_N,
           bool tension_feasible, bool other_fault, double fk_residual_m, double step_ns) noexcept;
  // Fills every field computed from the periods (not the names, limits,
  // rate or realtime factor).
  void finish(Metrics& m, double duration_s) const;

 private:
  double settle_s_, dt_s_;
  Vec3 sum_sq_ = Vec3::Zero(), max_err_ = Vec3::Zero(), max_verr_ = Vec3::Zero(), max_vd_ = Vec3::Zero();
  long n_steady_ = 0;
  double last_above_1mm_s_ = -1.0;
  bool any_row_ = false;
  double transient_max_ = 0.0;
  double tmin_ = 1e300, tmax_ = -1e300;
  long infeasible_ = 0, infeasible_after_settle_ = 0, fault_cycles_ = 0;
  double fk_residual_max_ = 0.0;
  LogHistogram step_ns_{1.0};  // fixed memory: runs of any length
};

// Writes text to a file, creating its folder; throws with the path on failure.
void write_text_file(const std::filesystem::path& path, const std::string& text);

[[nodiscard]] nlohmann::json metrics_to_json(const Metrics& m);
[[nodiscard]] const char* log_csv_header() noexcept;
void write_log_csv(const std::filesystem::path& path, const std::vector<LogRow>& rows);

}  // namespace cdpr
