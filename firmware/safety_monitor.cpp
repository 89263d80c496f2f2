#include "firmware/safety_monitor.hpp"

#include <cmath>

namespace cdpr {

namespace {

std::int64_t seconds_to_ns(double s) { return static_cast<std::int64_t>(std::llround(s * 1e9)); }

// A rule's "since" stamp: when the condition started (now, the first period
// it holds), 0 while it does not hold.
void track_since(std::int64_t& since_ns, bool holds, std::int64_t now_ns) noexcept {
  since_ns = holds ? (since_ns == 0 ? now_ns : since_ns) : 0;
}

}  // namespace

SafetyMonitor::SafetyMonitor(const FirmwareConfig& config, double period_s, double home_residual_tolerance_m,
                             std::size_t bus_count)
    : safety_(config.safety),
      tension_min_N_(config.model.tension_min_N),
      max_speed_mps_(config.model.max_speed_mps),
      period_s_(period_s),
      home_residual_tolerance_m_(home_residual_tolerance_m),
      heartbeat_timeout_ns_(seconds_to_ns(config.can.heartbeat_timeout_s)),
      bridge_ns_(seconds_to_ns((config.safety.encoder_bridge_cycles + 1) * period_s)),
      error_passive_max_ns_(seconds_to_ns(config.safety.error_passive_max_s)),
      bus_reading_max_age_ns_(seconds_to_ns(2.0 * config.can.diagnostics_period_s)),
      workspace_lo_m_(config.model.workspace_min_m - Vec3::Constant(config.safety.workspace_margin_m)),
      workspace_hi_m_(config.model.workspace_max_m + Vec3::Constant(config.safety.workspace_margin_m)),
      bus_off_since_ns_(bus_count, 0),
      error_passive_since_ns_(bus_count, 0) {}

FaultVerdict SafetyMonitor::check_overruns(bool overran) noexcept {
  consecutive_overruns_ = overran ? consecutive_overruns_ + 1 : 0;
  if (consecutive_overruns_ >= safety_.overrun_periods) return {FirmwareFault::kOverruns, -1, 0};
  return {};
}

FaultVerdict SafetyMonitor::check_buses(std::span<const BusReading> buses, std::int64_t now_ns) noexcept {
  // A bus-off that lasts longer than the encoders may be bridged (a
  // controller restarting after restart-ms can come back in time).
  std::uint64_t rx_overflow = 0;
  for (std::size_t b = 0; b < buses.size(); ++b) {
    const BusReading& r = buses[b];
    if (!r.read) continue;
    rx_overflow += r.rx_overflow;
    std::int64_t& off_since = bus_off_since_ns_[b];
    std::int64_t& passive_since = error_passive_since_ns_[b];
    track_since(off_since, r.state == BusState::kBusOff, now_ns);
    track_since(passive_since, r.state == BusState::kErrorPassive, now_ns);
    const auto bus = static_cast<std::uint32_t>(b);
    if (off_since != 0 && now_ns - off_since >= bridge_ns_) return {FirmwareFault::kBusOff, -1, bus};
    if (passive_since != 0 && now_ns - passive_since >= error_passive_max_ns_) {
      return {FirmwareFault::kBusErrors, -1, bus};
    }
  }
  if (!rx_overflow_started_) {
    rx_overflow_started_ = true;
    rx_overflow_start_ = rx_overflow;
  }
  if (rx_overflow - rx_overflow_start_ > safety_.rx_overflow_max) return {FirmwareFault::kBusErrors, -1, 0};
  return {};
}

bool SafetyMonitor::motor_power_lost(const std::array<WinchDrive, kNumCables>& drives,
                                     std::int64_t now_ns) const noexcept {
  for (const WinchDrive& d : drives) {
    const DriveStatus& st = d.status();
    const bool bits = odrive::has_error(st.axis_error, odrive::ODriveError::kDcBusUnderVoltage);
    const bool low = safety_.bus_voltage_min_V > 0.0 && st.bus_seen &&
                     now_ns - st.last_bus_ns <= bus_reading_max_age_ns_ && st.bus_V < safety_.bus_voltage_min_V;
    if (!bits && !low) return false;
  }
  return true;
}

FaultVerdict SafetyMonitor::check_diagnostics(const std::array<WinchDrive, kNumCables>& drives) noexcept {
  if (temperature_reported_) return {};
  for (int i = 0; i < kNumCables; ++i) {
    const DriveStatus& st = drives[static_cast<std::size_t>(i)].status();
    if (st.temperature_seen && st.motor_C > safety_.motor_temperature_max_C) {
      temperature_reported_ = true;  // once: the reaction (a landing) runs with the motor still hot
      return {FirmwareFault::kMotorTemperature, i, static_cast<std::uint32_t>(std::lround(st.motor_C))};
    }
  }
  return {};
}

FaultVerdict SafetyMonitor::check_drives(const std::array<WinchDrive, kNumCables>& drives, bool armed,
                                         std::int64_t now_ns) const noexcept {
  for (int i = 0; i < kNumCables; ++i) {
    const WinchDrive& d = drives[static_cast<std::size_t>(i)];
    if (!d.alive(now_ns, heartbeat_timeout_ns_)) return {FirmwareFault::kDriveLost, i, 0};
    if (!armed) continue;  // errors are cleared while arming
    if (d.status().axis_error != 0) return {FirmwareFault::kDriveError, i, d.status().axis_error};
    if (!d.closed_loop()) {
      return {FirmwareFault::kDriveLeftClosedLoop, i, static_cast<std::uint32_t>(d.status().axis_state)};
    }
    if (!d.encoder_fresh(now_ns, bridge_ns_)) return {FirmwareFault::kEncoderStale, i, 0};
  }
  return {};
}

FaultVerdict SafetyMonitor::check_control(const CycleTelemetry& tm, Fault cycle_fault, bool estimate_bridged,
                                          MotionRules rules) noexcept {
  const SafetyConfig& sc = safety_;
  if (cycle_fault == Fault::kNonFiniteOutput || cycle_fault == Fault::kNonFiniteInput ||
      cycle_fault == Fault::kFkNoRealSolution) {
    return {FirmwareFault::kControl, -1, static_cast<std::uint32_t>(cycle_fault)};
  }
  // While a drive's estimate is bridged its length is a prediction, and the
  // lengths stop meeting because of it: the geometric rules (FK residual,
  // slack) hold their timers until the bridge ends, at most
  // encoder_bridge_cycles periods, when encoder_stale names that drive. Run
  // on, they named another (slack of a cable let out at its floor) or none.
  if (!estimate_bridged) {
    fk_bad_s_ = tm.fk_residual_m > sc.fk_residual_max_m ? fk_bad_s_ + period_s_ : 0.0;
    if (fk_bad_s_ >= sc.fk_residual_s) return {FirmwareFault::kFkResidual, -1, 0};
  }
  // A cable at its floor tension that keeps paying out while the lengths no
  // longer meet in one point is slack: its drum pays out more than the grab
  // moves away (caught, resting, or run off). At the floor tension and paying
  // out alone is normal: the law lets a cable out at T_min as the grab
  // moves away from its pulley (the paper's saturated start).
  for (int i = 0; i < kNumCables; ++i) {
    if (estimate_bridged) continue;
    const bool slack = tm.tension_cmd_N(i) <= tension_min_N_ * 1.001 && tm.length_rate_mps(i) > sc.slack_rate_mps &&
                       tm.fk_residual_m > home_residual_tolerance_m_;
    double& t = slack_s_[static_cast<std::size_t>(i)];
    t = slack ? t + period_s_ : 0.0;
    if (t >= sc.slack_s) return {FirmwareFault::kSlackCable, i, 0};
  }
  if (rules == MotionRules::kReacting) return {};
  const Vec3& p = tm.p_WG_est_m;
  if ((p.array() < workspace_lo_m_.array()).any() || (p.array() > workspace_hi_m_.array()).any()) {
    return {FirmwareFault::kWorkspace, -1, 0};
  }
  if (tm.v_WG_est_mps.norm() > max_speed_mps_ * sc.speed_margin) return {FirmwareFault::kSpeedLimit, -1, 0};
  infeasible_s_ = tm.tension_feasible ? 0.0 : infeasible_s_ + period_s_;
  if (rules == MotionRules::kTracking && infeasible_s_ > sc.infeasible_max_s) {
    return {FirmwareFault::kTensionInfeasible, -1, 0};
  }
  return {};
}

FaultVerdict SafetyMonitor::check_send_failures(bool refused_this_period) noexcept {
  send_failure_run_ = refused_this_period && !any_bus_off() ? send_failure_run_ + 1 : 0;
  if (send_failure_run_ >= safety_.send_failure_periods) return {FirmwareFault::kBusErrors, -1, 0};
  return {};
}

bool SafetyMonitor::any_bus_off() const noexcept {
  for (const std::int64_t since : bus_off_since_ns_)
    if (since != 0) return true;
  return false;
}

}  // namespace cdpr
