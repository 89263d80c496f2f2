#include "firmware/firmware.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "control/kinematics.hpp"
#include "hal/clock.hpp"

namespace cdpr {

std::string_view firmware_state_name(FirmwareState s) noexcept {
  switch (s) {
    case FirmwareState::kBoot: return "BOOT";
    case FirmwareState::kArming: return "ARMING";
    case FirmwareState::kPretension: return "PRETENSION";
    case FirmwareState::kTracking: return "TRACKING";
    case FirmwareState::kHolding: return "HOLDING";
    case FirmwareState::kStopped: return "STOPPED";
    case FirmwareState::kFault: return "FAULT";
    case FirmwareState::kLanding: return "LANDING";
    case FirmwareState::kFaultHold: return "FAULT_HOLD";
    case FirmwareState::kFaultOpenLoop: return "FAULT_OPEN_LOOP";
    case FirmwareState::kSetDown: return "SET_DOWN";
  }
  return "UNKNOWN";
}

std::string_view firmware_fault_name(FirmwareFault f) noexcept {
  switch (f) {
    case FirmwareFault::kNone: return "none";
    case FirmwareFault::kBootTimeout: return "boot_timeout";
    case FirmwareFault::kArmingTimeout: return "arming_timeout";
    case FirmwareFault::kDriveLost: return "drive_lost";
    case FirmwareFault::kDriveError: return "drive_error";
    case FirmwareFault::kDriveLeftClosedLoop: return "drive_left_closed_loop";
    case FirmwareFault::kEncoderStale: return "encoder_stale";
    case FirmwareFault::kHomeInconsistent: return "home_inconsistent";
    case FirmwareFault::kDirectionCheck: return "direction_check";
    case FirmwareFault::kOverruns: return "overruns";
    case FirmwareFault::kBusOff: return "bus_off";
    case FirmwareFault::kControl: return "control";
    case FirmwareFault::kTensionInfeasible: return "tension_infeasible";
    case FirmwareFault::kWorkspace: return "workspace";
    case FirmwareFault::kSpeedLimit: return "speed_limit";
    case FirmwareFault::kSlackCable: return "slack_cable";
    case FirmwareFault::kBusErrors: return "bus_errors";
    case FirmwareFault::kFkResidual: return "fk_residual";
  }
  return "unknown";
}

std::string_view fault_reaction_name(FaultReaction r) noexcept {
  switch (r) {
    case FaultReaction::kNone: return "none";
    case FaultReaction::kDisarm: return "disarm";
    case FaultReaction::kSetDown: return "set_down";
    case FaultReaction::kLand: return "land";
    case FaultReaction::kDisarmOnBrakes: return "disarm_on_brakes";
    case FaultReaction::kHoldOpenLoopThenDisarm: return "hold_open_loop_then_disarm";
  }
  return "unknown";
}

bool feedback_trustworthy_after(FirmwareFault f) noexcept {
  switch (f) {
    // The estimate is still good: the loop, the law or the path went wrong.
    case FirmwareFault::kOverruns:
    case FirmwareFault::kTensionInfeasible:
    case FirmwareFault::kWorkspace:
    case FirmwareFault::kSpeedLimit:
    case FirmwareFault::kNone: return true;
    default: return false;  // a drive, a bus, the encoders or the geometry cannot be believed
  }
}

namespace {

std::int64_t seconds_to_ns(double s) { return static_cast<std::int64_t>(std::llround(s * 1e9)); }

static_assert(kDriveCount == kNumCables, "one drive per cable");

std::array<WinchDrive, kNumCables> make_drives(const CanConfig& c) {
  auto d = [&c](int i) {
    const DriveConfig& dc = c.drives[static_cast<std::size_t>(i)];
    return WinchDrive(dc.node_id, dc.bus);
  };
  return {d(0), d(1), d(2), d(3)};
}

}  // namespace

Firmware::Firmware(const FirmwareConfig& config, std::span<CanBus* const> buses, const Trajectory& trajectory,
                   const FirmwareSettings& settings)
    : config_(config),
      settings_(settings),
      buses_(buses.begin(), buses.end()),
      drives_(make_drives(config.can)),
      trajectory_(trajectory),
      controller_(make_controller(settings.controller, config_.model, config_.gains)),
      cycle_(config_.model, *controller_, settings.cycle),
      rx_buffer_(64),
      dt_s_(1.0 / settings.rate_hz) {
  for (const DriveConfig& d : config.can.drives) {
    if (d.bus >= buses_.size() || buses_[d.bus] == nullptr) {
      throw std::invalid_argument("Firmware: can.drives: a drive is on bus " + std::to_string(d.bus) + ", but only " +
                                  std::to_string(buses_.size()) + " bus(es) are connected");
    }
  }
  distinct_bus_.assign(buses_.size(), true);
  for (std::size_t b = 0; b < buses_.size(); ++b)
    for (std::size_t a = 0; a < b; ++a)
      if (buses_[a] == buses_[b]) distinct_bus_[b] = false;
  error_passive_since_ns_.assign(buses_.size(), 0);
  bus_off_since_ns_.assign(buses_.size(), 0);
  holding_tension_N_ = cycle_.holding_tensions(config.model.p_WHome).tension_N;
  last_good_p_WG_m_ = config.model.p_WHome;
}

void Firmware::send(std::size_t bus, const CanFrame& f) noexcept {
  if (buses_[bus]->send(f) != SendResult::kQueued) ++counters_.send_failures;
}

bool Firmware::all_braked() const noexcept {
  for (const WinchParams& w : config_.model.winch)
    if (!w.brake) return false;
  return true;
}

void Firmware::send_torques(const Vec4& torque_Nm) noexcept {
  telemetry_.torque_cmd_Nm = torque_Nm;
  for (int i = 0; i < kNumCables; ++i) {
    const WinchDrive& d = drives_[static_cast<std::size_t>(i)];
    send(d.bus(), d.torque_frame(torque_Nm(i)));
  }
  telemetry_.rx_to_tx_us = 1e-3 * static_cast<double>(monotonic_now_ns() - rx_done_ns_);
}

EncoderSample Firmware::encoders(std::int64_t now_ns) noexcept {
  // The freshest sample's age travels with the sample to the cycle's
  // prediction (EncoderSample::age_s); a drive whose estimate is older
  // (missing, being bridged) is first brought to the freshest one's time
  // with its velocity.
  std::int64_t newest_ns = drives_[0].status().last_encoder_ns;
  for (const WinchDrive& d : drives_) newest_ns = std::max(newest_ns, d.status().last_encoder_ns);
  EncoderSample s;
  double age_sum_s = 0.0;
  estimate_missing_ = false;
  for (int i = 0; i < kNumCables; ++i) {
    const DriveStatus& st = drives_[static_cast<std::size_t>(i)].status();
    // Behind by more than half an encoder period: its estimate is missing.
    const double behind_s = 1e-9 * static_cast<double>(newest_ns - st.last_encoder_ns);
    // Behind by a whole period and an encoder period: it missed a period's
    // estimates, its length is a prediction (check_control).
    if (behind_s > dt_s_ + config_.can.encoder_period_s) estimate_missing_ = true;
    const bool bridged = settings_.compensate_sample_age && behind_s > 0.5 * config_.can.encoder_period_s;
    s.motor_turns(i) = st.motor_turns + (bridged ? behind_s * st.motor_turns_per_s : 0.0);
    s.motor_turns_per_s(i) = st.motor_turns_per_s;
    age_sum_s += 1e-9 * static_cast<double>(now_ns - (bridged ? newest_ns : st.last_encoder_ns));
  }
  if (settings_.compensate_sample_age) {
    const double bridge_s = (config_.safety.encoder_bridge_cycles + 1) * dt_s_;
    s.age_s = std::clamp(age_sum_s / kNumCables, 0.0, bridge_s);
  }
  return s;
}

void Firmware::receive_all(std::int64_t) noexcept {
  for (std::size_t b = 0; b < buses_.size(); ++b) {
    if (!distinct_bus_[b]) continue;  // drained through its first config bus
    for (;;) {
      const std::size_t n = buses_[b]->drain(rx_buffer_);
      for (std::size_t k = 0; k < n; ++k) {
        ++counters_.frames_rx;
        const odrive::Decoded d = odrive::decode_any(rx_buffer_[k].frame);
        bool claimed = false;
        for (std::size_t bb = 0; bb < buses_.size() && !claimed; ++bb) {
          if (buses_[bb] != buses_[b]) continue;
          for (WinchDrive& drive : drives_) {
            const std::uint64_t rejected_before = drive.status().frames_rejected;
            if (drive.handle(bb, d, rx_buffer_[k].rx_time_ns)) {
              claimed = true;
              if (drive.status().frames_rejected != rejected_before) ++counters_.frames_rejected;
              break;
            }
          }
        }
        if (!claimed) ++counters_.frames_unclaimed;
      }
      if (n < rx_buffer_.size()) break;
    }
  }
}

void Firmware::enter(FirmwareState s, std::int64_t now_ns) noexcept {
  state_ = s;
  state_since_ns_ = now_ns;
  switch (s) {
    case FirmwareState::kArming:
      // The closed-loop request follows in later periods: on the bus, lower
      // ids win arbitration, so Set_Axis_State (0x07) sent now would overtake
      // Set_Controller_Mode (0x0B) and the drive would refuse closed loop.
      for (const WinchDrive& d : drives_) {
        send(d.bus(), d.clear_errors_frame());
        send(d.bus(), d.torque_mode_frame());
        send(d.bus(), d.torque_frame(0.0));
      }
      closed_loop_requests_ = 0;
      arming_errors_cleared_ = false;
      break;
    case FirmwareState::kPretension:
      direction_cable_ = 0;
      direction_stepping_ = false;
      break;
    case FirmwareState::kTracking:
      // This period's log row already says TRACKING: trajectory time 0 and
      // its reference (the pretension has none), not t_s = NaN.
      tracking_start_ns_ = now_ns;
      telemetry_.tracking_t_s = 0.0;
      telemetry_.cycle.reference = trajectory_.sample(0.0);
      break;
    case FirmwareState::kLanding: unloading_ = false; break;
    default: break;
  }
}

// The end of a run: idle (after a landing or a set-down) or Estop (a fault
// without trustworthy feedback, or before anything was lifted).
void Firmware::finish(FirmwareState final_state, bool estop, std::int64_t now_ns) noexcept {
  for (const WinchDrive& d : drives_) send(d.bus(), estop ? d.estop_frame() : d.idle_frame());
  telemetry_.cycle.tension_cmd_N.setZero();  // disarmed: the drives apply nothing
  telemetry_.torque_cmd_Nm.setZero();
  if (fault_ != FirmwareFault::kNone) fault_time_s_ = 1e-9 * static_cast<double>(now_ns - fault_ns_);
  enter(final_state, now_ns);
}

void Firmware::fail(FirmwareFault f, int drive, std::uint32_t detail, std::int64_t now_ns) noexcept {
  if (state_ == FirmwareState::kFault || state_ == FirmwareState::kStopped) return;
  const bool trusted = feedback_trustworthy_after(f);
  if (fault_ != FirmwareFault::kNone) {
    // Already reacting: only a loss of trust changes the reaction (a fault
    // during FAULT_HOLD or a fault landing that makes the estimate useless).
    const bool reacting_closed_loop = state_ == FirmwareState::kFaultHold || state_ == FirmwareState::kLanding;
    if (trusted || !reacting_closed_loop) return;
  } else {
    fault_ = f;
    fault_drive_ = drive;
    fault_detail_ = detail;
    fault_ns_ = now_ns;
  }
  const bool landed = state_ == FirmwareState::kLanding && unloading_;
  switch (state_) {
    case FirmwareState::kBoot:
    case FirmwareState::kArming:
    case FirmwareState::kLanding:
      if (state_ == FirmwareState::kLanding && !landed) break;
      // The grab rests on its support (or already on the floor); nothing is lifted.
      reaction_ = FaultReaction::kDisarm;
      finish(FirmwareState::kFault, true, now_ns);
      return;
    case FirmwareState::kPretension:
    case FirmwareState::kSetDown:
      reaction_ = FaultReaction::kSetDown;
      ramp_from_N_ = last_good_tension_N_;
      enter(FirmwareState::kSetDown, now_ns);
      return;
    default: break;
  }
  if (trusted) {
    reaction_ = FaultReaction::kLand;
    if (state_ != FirmwareState::kLanding) {
      plan_stop(config_.safety.fault_stop_decel_mps2);
      enter(FirmwareState::kFaultHold, now_ns);
    }
  } else if (all_braked()) {
    reaction_ = FaultReaction::kDisarmOnBrakes;
    finish(FirmwareState::kFault, true, now_ns);
  } else {
    // The weight at the last trusted position, without the dynamic part of
    // the last command (which, held, keeps accelerating a moving grab).
    reaction_ = FaultReaction::kHoldOpenLoopThenDisarm;
    last_good_tension_N_ = cycle_.holding_tensions(last_good_p_WG_m_).tension_N;
    enter(FirmwareState::kFaultOpenLoop, now_ns);
  }
}

bool Firmware::check_drives(std::int64_t now_ns) noexcept {
  const std::int64_t hb_timeout = seconds_to_ns(config_.can.heartbeat_timeout_s);
  const std::int64_t enc_timeout = seconds_to_ns((config_.safety.encoder_bridge_cycles + 1) * dt_s_);
  const bool armed = state_ != FirmwareState::kBoot && state_ != FirmwareState::kArming;
  for (int i = 0; i < kNumCables; ++i) {
    const WinchDrive& d = drives_[static_cast<std::size_t>(i)];
    if (!d.alive(now_ns, hb_timeout)) {
      fail(FirmwareFault::kDriveLost, i, 0, now_ns);
      return false;
    }
    if (!armed) continue;  // errors are cleared while arming
    if (d.status().axis_error != 0) {
      fail(FirmwareFault::kDriveError, i, d.status().axis_error, now_ns);
      return false;
    }
    if (!d.closed_loop()) {
      fail(FirmwareFault::kDriveLeftClosedLoop, i, static_cast<std::uint32_t>(d.status().axis_state), now_ns);
      return false;
    }
    if (!d.encoder_fresh(now_ns, enc_timeout)) {
      fail(FirmwareFault::kEncoderStale, i, 0, now_ns);
      return false;
    }
  }
  return true;
}

bool Firmware::check_buses(std::int64_t now_ns) noexcept {
  const SafetyConfig& sc = config_.safety;
  // A bus-off that lasts longer than the encoders may be bridged (a
  // controller restarting after restart-ms can come back in time).
  const std::int64_t bridge_ns = seconds_to_ns((sc.encoder_bridge_cycles + 1) * dt_s_);
  std::uint64_t rx_overflow = 0;
  for (std::size_t b = 0; b < buses_.size(); ++b) {
    if (!distinct_bus_[b]) continue;
    const BusState st = buses_[b]->state();
    rx_overflow += buses_[b]->counters().rx_overflow;
    std::int64_t& off_since = bus_off_since_ns_[b];
    std::int64_t& passive_since = error_passive_since_ns_[b];
    off_since = st == BusState::kBusOff ? (off_since == 0 ? now_ns : off_since) : 0;
    passive_since = st == BusState::kErrorPassive ? (passive_since == 0 ? now_ns : passive_since) : 0;
    if (off_since != 0 && now_ns - off_since >= bridge_ns) {
      fail(FirmwareFault::kBusOff, -1, static_cast<std::uint32_t>(b), now_ns);
      return false;
    }
    if (passive_since != 0 && now_ns - passive_since >= seconds_to_ns(sc.error_passive_max_s)) {
      fail(FirmwareFault::kBusErrors, -1, static_cast<std::uint32_t>(b), now_ns);
      return false;
    }
  }
  if (!rx_overflow_started_) {
    rx_overflow_started_ = true;
    rx_overflow_start_ = rx_overflow;
  }
  if (rx_overflow - rx_overflow_start_ > sc.rx_overflow_max) {
    fail(FirmwareFault::kBusErrors, -1, 0, now_ns);
    return false;
  }
  return true;
}

bool Firmware::check_control(const CycleTelemetry& tm, Fault f, std::int64_t now_ns) noexcept {
  const SafetyConfig& sc = config_.safety;
  const RigModel& m = config_.model;
  if (f == Fault::kNonFiniteOutput || f == Fault::kNonFiniteInput || f == Fault::kFkNoRealSolution) {
    fail(FirmwareFault::kControl, -1, static_cast<std::uint32_t>(f), now_ns);
    return false;
  }
  // While a drive's estimate is bridged its length is a prediction, and the
  // lengths stop meeting because of it: the geometric rules (FK residual,
  // slack) hold their timers until the bridge ends, at most
  // encoder_bridge_cycles periods, when encoder_stale names that drive. Run
  // on, they named another (slack of a cable let out at its floor) or none.
  if (!estimate_missing_) {
    fk_bad_s_ = tm.fk_residual_m > sc.fk_residual_max_m ? fk_bad_s_ + dt_s_ : 0.0;
    if (fk_bad_s_ >= sc.fk_residual_s) {
      fail(FirmwareFault::kFkResidual, -1, 0, now_ns);
      return false;
    }
  }
  // A cable at its floor tension that keeps paying out while the lengths no
  // longer meet in one point is slack: its drum pays out more than the grab
  // moves away (caught, resting, or run off). At the floor tension and paying
  // out alone is normal: the law lets a cable out at T_min as the grab
  // moves away from its pulley (the paper's saturated start).
  for (int i = 0; i < kNumCables; ++i) {
    const bool slack = tm.tension_cmd_N(i) <= m.tension_min_N * 1.001 && tm.length_rate_mps(i) > sc.slack_rate_mps &&
                       tm.fk_residual_m > settings_.home_residual_tolerance_m;
    double& t = slack_s_[static_cast<std::size_t>(i)];
    if (estimate_missing_) continue;
    t = slack ? t + dt_s_ : 0.0;
    if (t >= sc.slack_s) {
      fail(FirmwareFault::kSlackCable, i, 0, now_ns);
      return false;
    }
  }
  // LANDING and FAULT_HOLD are already the reaction to the faults below.
  if (state_ == FirmwareState::kLanding || state_ == FirmwareState::kFaultHold) return true;
  const Vec3 lo = m.workspace_min_m - Vec3::Constant(sc.workspace_margin_m);
  const Vec3 hi = m.workspace_max_m + Vec3::Constant(sc.workspace_margin_m);
  const Vec3& p = tm.p_WG_est_m;
  if ((p.array() < lo.array()).any() || (p.array() > hi.array()).any()) {
    fail(FirmwareFault::kWorkspace, -1, 0, now_ns);
    return false;
  }
  if (tm.v_WG_est_mps.norm() > m.max_speed_mps * sc.speed_margin) {
    fail(FirmwareFault::kSpeedLimit, -1, 0, now_ns);
    return false;
  }
  infeasible_s_ = tm.tension_feasible ? 0.0 : infeasible_s_ + dt_s_;
  if (state_ == FirmwareState::kTracking && infeasible_s_ > sc.infeasible_max_s) {
    fail(FirmwareFault::kTensionInfeasible, -1, 0, now_ns);
    return false;
  }
  return true;
}

void Firmware::open_loop(const Vec4& tension_N) noexcept {
  telemetry_.cycle.tension_cmd_N = tension_N.cwiseMax(0.0);  // the log shows what is commanded
  send_torques(motor_torques_for_tensions_Nm(config_.model, telemetry_.cycle.tension_cmd_N));
}

// From TRACKING (the reference is the trajectory at telemetry_.tracking_t_s,
// set with it in control_step): along the path. Otherwise from the last
// reference, on a straight line.
void Firmware::plan_stop(double decel_mps2) noexcept {
  stop_on_path_ = state_ == FirmwareState::kTracking;
  if (stop_on_path_) {
    // Before the first TRACKING period's control step (a fault raised at its
    // start) no reference has been flown yet: the path from its start.
    path_stop_.plan(trajectory_, std::max(0.0, telemetry_.tracking_t_s), decel_mps2, settings_.stop_min_s);
  } else {
    line_stop_.plan(telemetry_.cycle.reference, decel_mps2, settings_.stop_min_s);
  }
}

// TRACKING, HOLDING, FAULT_HOLD, LANDING: the law on the reference of the state.
void Firmware::control_step(std::int64_t now_ns) noexcept {
  const SafetyConfig& sc = config_.safety;
  const double in_state_s = 1e-9 * static_cast<double>(now_ns - state_since_ns_);
  if (state_ == FirmwareState::kLanding && unloading_) {
    // On the floor: tensions ramp to zero open loop, then the drives idle.
    const double r = std::clamp(1e-9 * static_cast<double>(now_ns - unload_since_ns_) / sc.unload_s, 0.0, 1.0);
    open_loop((1.0 - r) * ramp_from_N_);
    if (r >= 1.0)
      finish(fault_ == FirmwareFault::kNone ? FirmwareState::kStopped : FirmwareState::kFault, false, now_ns);
    return;
  }
  cycle_.read(encoders(now_ns));
  TrajectorySample ref;
  telemetry_.tracking_t_s = 1e-9 * static_cast<double>(now_ns - tracking_start_ns_);
  switch (state_) {
    case FirmwareState::kTracking: ref = trajectory_.sample(telemetry_.tracking_t_s); break;
    case FirmwareState::kLanding: ref = landing_.sample(in_state_s); break;
    default: ref = stop_sample(in_state_s); break;  // HOLDING, FAULT_HOLD
  }
  const Fault f = cycle_.update(ref, dt_s_);
  telemetry_.cycle = cycle_.telemetry();
  if (!check_control(telemetry_.cycle, f, now_ns)) {
    // FAULT_HOLD: this period's law output is still good; FAULT_OPEN_LOOP:
    // the last good tensions; FAULT: the drives were just disarmed.
    if (state_ == FirmwareState::kFaultHold) send_torques(cycle_.motor_torque_Nm());
    if (state_ == FirmwareState::kFaultOpenLoop) open_loop(last_good_tension_N_);
    return;
  }
  send_torques(cycle_.motor_torque_Nm());
  if (fault_ == FirmwareFault::kNone) {
    last_good_tension_N_ = telemetry_.cycle.tension_cmd_N;
    last_good_p_WG_m_ = telemetry_.cycle.p_WG_est_m;
  }

  switch (state_) {
    case FirmwareState::kTracking:
      if (stop_requested_ || telemetry_.tracking_t_s + 0.5 * dt_s_ >= settings_.tracking_duration_s) {
        plan_stop(settings_.stop_decel_mps2);
        enter(FirmwareState::kHolding, now_ns);
      }
      break;
    case FirmwareState::kHolding:
    case FirmwareState::kFaultHold: {
      const double hold_s = state_ == FirmwareState::kHolding ? settings_.hold_s : sc.fault_hold_s;
      if (in_state_s + 0.5 * dt_s_ >= stop_duration_s() + hold_s) {
        landing_.plan(stop_rest_point_m(), landing_pose_m(config_), sc.landing_speed_mps, 0.5);
        enter(FirmwareState::kLanding, now_ns);
      }
      break;
    }
    case FirmwareState::kLanding:
      if (in_state_s + 0.5 * dt_s_ >= landing_.duration_s()) {
        unloading_ = true;
        unload_since_ns_ = now_ns;
        ramp_from_N_ = telemetry_.cycle.tension_cmd_N;
      }
      break;
    default: break;
  }
}

void Firmware::step(std::int64_t now_ns, bool overran) noexcept {
  if (!started_) {
    started_ = true;
    t0_ns_ = now_ns;
    state_since_ns_ = now_ns;
  }
  ++counters_.steps;
  if (overran) {
    ++counters_.overruns;
    ++consecutive_overruns_;
  } else {
    consecutive_overruns_ = 0;
  }
  telemetry_.t_s = 1e-9 * static_cast<double>(now_ns - t0_ns_);
  telemetry_.overran = overran;
  telemetry_.rx_to_tx_us = -1.0;
  const std::uint64_t send_failures_before = counters_.send_failures;
  receive_all(now_ns);
  rx_done_ns_ = monotonic_now_ns();
  const SafetyConfig& sc = config_.safety;

  if (state_ != FirmwareState::kFault && state_ != FirmwareState::kStopped) {
    if (consecutive_overruns_ >= sc.overrun_periods) fail(FirmwareFault::kOverruns, -1, 0, now_ns);
  }
  const double in_state_s = 1e-9 * static_cast<double>(now_ns - state_since_ns_);

  switch (state_) {
    case FirmwareState::kBoot: {
      bool all = true;
      for (const WinchDrive& d : drives_) all = all && d.status().heartbeat_seen && d.status().encoder_seen;
      if (all) {
        // The grab is at the configured home at power-up (docs/firmware.md).
        cycle_.home(encoders(now_ns), config_.model.p_WHome);
        if (stop_requested_) {
          finish(FirmwareState::kStopped, false, now_ns);
        } else {
          enter(FirmwareState::kArming, now_ns);
        }
      } else if (in_state_s > settings_.boot_timeout_s) {
        int missing = 0;
        while (missing < kNumCables && drives_[static_cast<std::size_t>(missing)].status().heartbeat_seen &&
               drives_[static_cast<std::size_t>(missing)].status().encoder_seen)
          ++missing;
        fail(FirmwareFault::kBootTimeout, missing, 0, now_ns);
      }
      break;
    }
    case FirmwareState::kArming: {
      if (!check_buses(now_ns) || !check_drives(now_ns)) break;
      send_torques(Vec4::Zero());  // keeps the drives' watchdogs fed
      // Request closed loop 20 ms after the mode was set, again every 200 ms
      // for drives that have not confirmed it. A drive whose watchdog expired
      // while the others were still arming (this loop woke late: nothing is
      // lifted yet, so the expiry is the loop's, not the drive's) refuses
      // closed loop until its error is cleared: Clear_Errors goes 20 ms
      // before the retry and always a period before it (Set_Axis_State's
      // lower id would overtake it on the bus). Any other error stays, and
      // arming times out naming the drive and the bits.
      const double next_request_s = 0.02 + 0.2 * closed_loop_requests_;
      if (closed_loop_requests_ > 0 && !arming_errors_cleared_ && in_state_s >= next_request_s - 0.02) {
        arming_errors_cleared_ = true;
        for (const WinchDrive& d : drives_)
          if (!d.closed_loop() &&
              d.status().axis_error == static_cast<std::uint32_t>(odrive::ODriveError::kWatchdogTimerExpired))
            send(d.bus(), d.clear_errors_frame());
      } else if (in_state_s >= next_request_s) {
        ++closed_loop_requests_;
        arming_errors_cleared_ = false;
        for (const WinchDrive& d : drives_)
          if (!d.closed_loop()) send(d.bus(), d.closed_loop_frame());
      }
      bool all = true;
      for (const WinchDrive& d : drives_) all = all && d.closed_loop();
      if (stop_requested_) {
        finish(FirmwareState::kStopped, false, now_ns);
      } else if (all) {
        enter(FirmwareState::kPretension, now_ns);
      } else if (in_state_s > settings_.arming_timeout_s) {
        int first = 0;
        while (first < kNumCables && drives_[static_cast<std::size_t>(first)].closed_loop()) ++first;
        const std::uint32_t bits =
            first < kNumCables ? drives_[static_cast<std::size_t>(first)].status().axis_error : 0;
        fail(FirmwareFault::kArmingTimeout, first, bits, now_ns);
      }
      break;
    }
    case FirmwareState::kPretension: {
      if (!check_buses(now_ns) || !check_drives(now_ns)) break;
      cycle_.read(encoders(now_ns));
      const CycleTelemetry& est = cycle_.estimate(dt_s_);
      telemetry_.cycle = est;
      const double ramp = std::clamp(in_state_s / settings_.pretension_s, 0.0, 1.0);
      Vec4 tension = ramp * holding_tension_N_;
      if (stop_requested_) {
        // Nothing tracked yet: set the grab back down on its support.
        ramp_from_N_ = tension;
        enter(FirmwareState::kSetDown, now_ns);
        open_loop(tension);
        break;
      }
      if (ramp >= 1.0) {
        if (!direction_stepping_ && direction_cable_ == 0 &&
            !(est.fk_residual_m <= settings_.home_residual_tolerance_m)) {
          last_good_tension_N_ = tension;
          fail(FirmwareFault::kHomeInconsistent, -1, 0, now_ns);
          open_loop(tension);
          break;
        }
        // Direction check: one cable at a time, a tension step must shorten it.
        const double step_s = settings_.direction_step_s;
        if (!direction_stepping_) {
          direction_stepping_ = true;
          direction_since_ns_ = now_ns;
          direction_length_before_m_ = est.length_m(direction_cable_);
        }
        const double in_step_s = 1e-9 * static_cast<double>(now_ns - direction_since_ns_);
        if (in_step_s < step_s) {
          tension(direction_cable_) += settings_.direction_step_N;
        } else {
          const double change_m = est.length_m(direction_cable_) - direction_length_before_m_;
          if (!(change_m <= -settings_.direction_min_shortening_m)) {
            last_good_tension_N_ = tension;
            fail(FirmwareFault::kDirectionCheck, direction_cable_, 0, now_ns);
            open_loop(tension);
            break;
          }
          direction_stepping_ = false;
          if (++direction_cable_ == kNumCables) {
            enter(FirmwareState::kTracking, now_ns);
            // fall through to TRACKING next period; hold this period
          }
        }
      }
      last_good_tension_N_ = tension;
      open_loop(tension);
      break;
    }
    case FirmwareState::kTracking:
    case FirmwareState::kHolding:
    case FirmwareState::kFaultHold:
    case FirmwareState::kLanding: {
      if (!check_buses(now_ns) || !check_drives(now_ns)) {
        if (state_ == FirmwareState::kFaultOpenLoop) open_loop(last_good_tension_N_);
        break;
      }
      control_step(now_ns);
      break;
    }
    case FirmwareState::kFaultOpenLoop: {
      // The estimate is not believed: the last good tensions, open loop (this
      // also feeds the remaining drives' watchdogs), then disarm.
      open_loop(last_good_tension_N_);
      if (in_state_s + 0.5 * dt_s_ >= sc.open_loop_hold_s) finish(FirmwareState::kFault, true, now_ns);
      break;
    }
    case FirmwareState::kSetDown: {
      const double r = std::clamp(in_state_s / settings_.pretension_s, 0.0, 1.0);
      open_loop((1.0 - r) * ramp_from_N_);
      if (r >= 1.0)
        finish(fault_ == FirmwareFault::kNone ? FirmwareState::kStopped : FirmwareState::kFault, false, now_ns);
      break;
    }
    case FirmwareState::kStopped:
    case FirmwareState::kFault: break;
  }
  // A period in which a bus refused a frame; a run of them is a fault.
  // (While a bus is bus-off its refused frames are the bus-off rule's.)
  bool any_bus_off = false;
  for (const std::int64_t since : bus_off_since_ns_) any_bus_off = any_bus_off || since != 0;
  send_failure_run_ = counters_.send_failures != send_failures_before && !any_bus_off ? send_failure_run_ + 1 : 0;
  if (send_failure_run_ >= sc.send_failure_periods) fail(FirmwareFault::kBusErrors, -1, 0, now_ns);
  telemetry_.state = state_;
  telemetry_.fault = fault_;
  telemetry_.reaction = reaction_;
}

}  // namespace cdpr
