#include "sim/metrics.hpp"

#include "control/kinematics.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <stdexcept>

namespace cdpr {

const char* log_csv_header() noexcept {
  return "t_s,x_m,y_m,z_m,xd_m,yd_m,zd_m,vx_mps,vy_mps,vz_mps,vxd_mps,vyd_mps,vzd_mps,"
         "T1_N,T2_N,T3_N,T4_N,Tt1_N,Tt2_N,Tt3_N,Tt4_N,dhx_N,dhy_N,dhz_N,dx_N,dy_N,dz_N,L1_m,L2_m,L3_m,L4_m,xe_m,ye_m,"
         "ze_m";
}

Vec3 lumped_disturbance_N(const RigModel& model, const Vec3& p_before_m, const Vec3& v_before_mps,
                          const Vec3& v_after_mps, const Vec4& tension_cmd_N, double dt_s) noexcept {
  const Mat34 W = structure_matrix(cable_jacobian(model, p_before_m));
  const Vec3 G0_N(0.0, 0.0, model.mass_kg * model.gravity_mps2);
  return model.mass_kg * (v_after_mps - v_before_mps) / dt_s + G0_N - W * tension_cmd_N;
}

MetricsAccumulator::MetricsAccumulator(double settle_s, double dt_s, int tension_samples_per_period,
                                       std::size_t tension_capacity)
    : settle_s_(settle_s),
      dt_s_(dt_s),
      tensions_(static_cast<double>(std::max(1, tension_samples_per_period)) / dt_s, tension_capacity) {}

std::size_t tension_store_capacity(double steady_s, double dt_s, int samples_per_period) noexcept {
  if (!(steady_s > 0.0) || !(dt_s > 0.0) || samples_per_period < 1) return 0;
  const double periods = std::min(steady_s / dt_s + 4.0, kSmoothnessMaxWindow_s / dt_s);
  return static_cast<std::size_t>(std::ceil(periods)) * static_cast<std::size_t>(samples_per_period);
}

void MetricsAccumulator::add_tension_samples(double t_s, const Vec4& commanded_N, std::span<const Vec4> true_N,
                                             const Vec4& null_direction) noexcept {
  if (!(t_s >= settle_s_)) return;
  const double cmd_N = null_direction.dot(commanded_N);
  for (const Vec4& tt : true_N) {
    tensions_.add(commanded_N, tt);
    const double true_N_n = null_direction.dot(tt);
    const double fight_N = true_N_n - cmd_N;
    null_cmd_sum_ += cmd_N;
    null_true_sum_ += true_N_n;
    null_fight_sq_ += fight_N * fight_N;
    null_fight_max_ = std::max(null_fight_max_, std::abs(fight_N));
    ++n_null_;
  }
}

void MetricsAccumulator::add_estimated_error(double t_s, const Vec3& estimated_error_m) noexcept {
  if (!(t_s >= settle_s_)) return;
  est_sum_sq_ += estimated_error_m.cwiseAbs2();
  ++n_est_;
}

void MetricsAccumulator::add(double t, const Vec3& e, const Vec3& ve, const Vec3& vd, const Vec4& T, bool feasible,
                             bool other_fault, double fk_residual_m, std::optional<double> step_ns) noexcept {
  const double en = e.norm();
  if (!(en <= 1e-3)) last_above_1mm_s_ = t;
  if (t >= settle_s_) {
    sum_sq_ += e.cwiseAbs2();
    max_err_ = max_err_.cwiseMax(e.cwiseAbs());
    max_verr_ = max_verr_.cwiseMax(ve.cwiseAbs());
    max_vd_ = max_vd_.cwiseMax(vd.cwiseAbs());
    ++n_steady_;
  } else {
    transient_max_ = std::max(transient_max_, en);
    ++n_transient_;
  }
  tmin_ = std::min(tmin_, T.minCoeff());
  tmax_ = std::max(tmax_, T.maxCoeff());
  ++n_;
  last_t_ = t;
  if (!feasible) {
    ++infeasible_;
    if (t >= settle_s_) ++infeasible_after_settle_;
  }
  if (other_fault) ++fault_cycles_;
  fk_residual_max_ = std::max(fk_residual_max_, fk_residual_m);
  if (step_ns) step_ns_.record(*step_ns);
}

void write_text_file(const std::filesystem::path& path, const std::string& text) {
  if (path.has_parent_path()) std::filesystem::create_directories(path.parent_path());
  std::ofstream out(path);
  out << text;
  out.close();
  if (!out) throw std::runtime_error(path.string() + ": cannot write");
}

void MetricsAccumulator::finish(Metrics& m) const {
  m.samples = n_;
  m.steady_state_samples = n_steady_;
  m.last_sample_t_s = last_t_;
  const bool steady = n_steady_ > 0;
  m.rms_position_error_m =
      steady ? Vec3((sum_sq_ / static_cast<double>(n_steady_)).cwiseSqrt()) : Vec3::Constant(kNotMeasured);
  m.max_position_error_m = steady ? max_err_ : Vec3::Constant(kNotMeasured);
  for (int i = 0; i < 3; ++i)
    m.max_velocity_error_pct(i) = steady && max_vd_(i) > 0 ? 100.0 * max_verr_(i) / max_vd_(i) : kNotMeasured;
  m.tension_infeasible_cycles_after_settle = infeasible_after_settle_;
  // Within 1 mm from time_to_1mm_s to the last period measured: not claimed
  // for a run that ended (a fault, a divergence) while above it.
  m.time_to_1mm_s.reset();
  if (n_ > 0 && !m.diverged && last_above_1mm_s_ < last_t_)
    m.time_to_1mm_s = last_above_1mm_s_ < 0 ? 0.0 : last_above_1mm_s_ + dt_s_;
  m.transient_max_error_m = n_transient_ > 0 ? transient_max_ : kNotMeasured;
  m.tension_min_N = n_ > 0 ? tmin_ : kNotMeasured;
  m.tension_max_N = n_ > 0 ? tmax_ : kNotMeasured;
  m.tension_infeasible_cycles = infeasible_;
  m.fault_cycles = fault_cycles_;
  m.fk_residual_max_m = n_ > 0 ? fk_residual_max_ : kNotMeasured;
  m.tension_samples = static_cast<long>(tensions_.size());
  m.tension_samples_over_capacity = tensions_.over_capacity();
  m.tension_sample_rate_hz = tensions_.capacity() > 0 ? tensions_.sample_rate_hz() : kNotMeasured;
  m.tension_cmd_smoothness = tensions_.commanded();
  m.tension_true_smoothness = tensions_.true_tensions();
  const double nn = static_cast<double>(n_null_);
  m.null_space_cmd_mean_N = n_null_ > 0 ? null_cmd_sum_ / nn : kNotMeasured;
  m.null_space_true_mean_N = n_null_ > 0 ? null_true_sum_ / nn : kNotMeasured;
  m.null_space_fight_rms_N = n_null_ > 0 ? std::sqrt(null_fight_sq_ / nn) : kNotMeasured;
  m.null_space_fight_max_N = n_null_ > 0 ? null_fight_max_ : kNotMeasured;
  m.rms_estimated_position_error_m =
      n_est_ > 0 ? Vec3((est_sum_sq_ / static_cast<double>(n_est_)).cwiseSqrt()) : Vec3::Constant(kNotMeasured);
  m.control_step_ns_median.reset();
  m.control_step_ns_p99.reset();
  if (step_ns_.count() > 0) {
    m.control_step_ns_median = step_ns_.quantile(0.5);
    m.control_step_ns_p99 = step_ns_.quantile(0.99);
  }
  if (m.diverged) {
    m.rms_position_error_m = Vec3::Constant(1e9);
    m.max_position_error_m = Vec3::Constant(1e9);
  }
}

std::string steady_state_warning(const Metrics& m) {
  if (m.steady_state_samples > 0) return {};
  char msg[320];
  if (m.samples == 0)
    std::snprintf(msg, sizeof msg,
                  "no period was measured (nothing tracked): no figure of the steady state (t >= %g s) or of the "
                  "tracking was measured (null in the metrics JSON)",
                  m.settle_s);
  else
    std::snprintf(msg, sizeof msg,
                  "the steady-state window t >= %g s (settle_s) is empty: the last period measured is at t = %.3f s "
                  "of duration_s %g s, so its RMS and max errors are not measured (null in the metrics JSON)%s",
                  m.settle_s, m.last_sample_t_s, m.duration_s,
                  m.duration_s <= m.settle_s ? "; give a duration longer than the settle time" : "");
  return msg;
}

std::string smoothness_summary(const Metrics& m) {
  auto f = [](double v, double scale) {
    if (std::isnan(v)) return std::string("n/a");
    char b[32];
    std::snprintf(b, sizeof b, "%.3g", scale * v);
    return std::string(b);
  };
  const TensionSmoothness &c = m.tension_cmd_smoothness, &t = m.tension_true_smoothness;
  char msg[256];
  std::snprintf(msg, sizeof msg, "ripple %s / %s N, HF %s / %s %% (worst cable, commanded / true; %ld samples)",
                f(c.worst_ripple_N, 1.0).c_str(), f(t.worst_ripple_N, 1.0).c_str(), f(c.worst_hf_share, 100.0).c_str(),
                f(t.worst_hf_share, 100.0).c_str(), m.tension_samples);
  return msg;
}

nlohmann::json metrics_to_json(const Metrics& m) {
  // Not measured (NaN or none): null.
  auto num = [](double v) { return std::isnan(v) ? nlohmann::json(nullptr) : nlohmann::json(v); };
  auto opt = [](const std::optional<double>& v) { return v ? nlohmann::json(*v) : nlohmann::json(nullptr); };
  auto v3 = [&num](const Vec3& v) { return nlohmann::json::array({num(v.x()), num(v.y()), num(v.z())}); };
  const bool steady = m.steady_state_samples > 0;
  nlohmann::json j;
  j["scenario"] = m.scenario;
  j["controller"] = m.controller;
  j["plant"] = m.plant;
  j["rate_hz"] = m.rate_hz;
  j["duration_s"] = m.duration_s;
  j["settle_s"] = m.settle_s;
  j["samples"] = m.samples;
  j["steady_state_samples"] = m.steady_state_samples;
  j["rms_position_error_m"] = v3(m.rms_position_error_m);
  j["max_position_error_m"] = v3(m.max_position_error_m);
  j["max_velocity_error_pct"] = v3(m.max_velocity_error_pct);
  j["time_to_1mm_s"] = opt(m.time_to_1mm_s);
  j["transient_max_error_m"] = num(m.transient_max_error_m);
  j["tension_min_N"] = num(m.tension_min_N);
  j["tension_max_N"] = num(m.tension_max_N);
  j["tension_min_limit_N"] = m.tension_min_limit_N;
  j["tension_max_limit_N"] = m.tension_max_limit_N;
  j["tension_infeasible_cycles"] = m.tension_infeasible_cycles;
  j["tension_infeasible_cycles_after_settle"] =
      steady ? nlohmann::json(m.tension_infeasible_cycles_after_settle) : nlohmann::json(nullptr);
  j["fault_cycles"] = m.fault_cycles;
  j["fk_residual_max_m"] = num(m.fk_residual_max_m);
  auto v4 = [&num](const Vec4& v) { return nlohmann::json::array({num(v(0)), num(v(1)), num(v(2)), num(v(3))}); };
  auto smooth = [&](const TensionSmoothness& s) {
    nlohmann::json g;
    g["tension_ripple_N"] = {{"cables", v4(s.ripple_N)}, {"worst", num(s.worst_ripple_N)}};
    g["tension_hf_share"] = {{"cables", v4(s.hf_share)}, {"worst", num(s.worst_hf_share)}};
    return g;
  };
  j["tension_smoothness"] = {{"sample_rate_hz", num(m.tension_sample_rate_hz)},
                             {"samples", m.tension_samples},
                             {"samples_over_capacity", m.tension_samples_over_capacity},
                             {"commanded", smooth(m.tension_cmd_smoothness)},
                             {"true", smooth(m.tension_true_smoothness)}};
  j["null_space_tension"] = {{"commanded_mean_N", num(m.null_space_cmd_mean_N)},
                             {"true_mean_N", num(m.null_space_true_mean_N)},
                             {"fight_rms_N", num(m.null_space_fight_rms_N)},
                             {"fight_max_N", num(m.null_space_fight_max_N)}};
  j["rms_estimated_position_error_m"] = v3(m.rms_estimated_position_error_m);
  j["control_step_ns_median"] = opt(m.control_step_ns_median);
  j["control_step_ns_p99"] = opt(m.control_step_ns_p99);
  j["realtime_factor"] = opt(m.realtime_factor);
  j["diverged"] = m.diverged;
  return j;
}

void write_log_csv(const std::filesystem::path& path, const std::vector<LogRow>& rows) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) throw std::runtime_error(path.string() + ": cannot open for writing");
  std::fprintf(f, "%s\n", log_csv_header());
  for (const LogRow& r : rows) {
    std::fprintf(f, "%.6f", r.t_s);
    auto put = [f](const auto& v) {
      for (int i = 0; i < v.size(); ++i) std::fprintf(f, ",%.9g", v(i));
    };
    put(r.p_WG_m);
    put(r.p_WD_m);
    put(r.v_WG_mps);
    put(r.v_WD_mps);
    put(r.tension_cmd_N);
    put(r.tension_true_N);
    put(r.d_hat_N);
    put(r.d_true_N);
    put(r.length_m);
    put(r.p_WG_est_m);
    std::fprintf(f, "\n");
  }
  if (std::fclose(f) != 0) throw std::runtime_error(path.string() + ": write failed");
}

}  // namespace cdpr
