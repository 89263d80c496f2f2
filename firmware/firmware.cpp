#include "firmware/firmware.hpp"

#include <algorithm>
#include <cmath>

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
  }
  return "unknown";
}

namespace {

std::int64_t seconds_to_ns(double s) { return static_cast<std::int64_t>(std::llround(s * 1e9)); }

std::array<WinchDrive, kNumCables> make_drives(const RigConfig& c) {
  auto d = [&c](int i) {
    const DriveConfig& dc = c.can.drives[static_cast<std::size_t>(i)];
    return WinchDrive(dc.node_id, dc.bus, c.model.winch[static_cast<std::size_t>(i)]);
  };
  return {d(0), d(1), d(2), d(3)};
}

}  // namespace

Firmware::Firmware(const RigConfig& config, std::span<CanBus* const> buses, const Trajectory& trajectory,
                   const FirmwareSettings& settings)
    : config_(config),
      settings_(settings),
      buses_(buses.begin(), buses.end()),
      drives_(make_drives(config)),
      trajectory_(trajectory),
      controller_(make_controller(settings.controller, config.model, config.gains)),
      cycle_(config.model, *controller_, settings.cycle),
      rx_buffer_(64),
      dt_s_(1.0 / settings.rate_hz) {
  for (const DriveConfig& d : config.can.drives) {
    if (d.bus >= buses_.size() || buses_[d.bus] == nullptr) {
      throw ConfigError(config.source.string() + ": can.drives: a drive is on bus " + std::to_string(d.bus) +
                        ", but only " + std::to_string(buses_.size()) + " bus(es) are connected");
    }
  }
  holding_tension_N_ = cycle_.holding_tensions(config.model.p_WHome).tension_N;
}

void Firmware::send(std::size_t bus, const CanFrame& f) noexcept {
  if (buses_[bus]->send(f) != SendResult::kQueued) ++counters_.send_failures;
}

void Firmware::send_torques(const Vec4& torque_Nm) noexcept {
  telemetry_.torque_cmd_Nm = torque_Nm;
  for (int i = 0; i < kNumCables; ++i) {
    const WinchDrive& d = drives_[static_cast<std::size_t>(i)];
    send(d.bus(), d.torque_frame(torque_Nm(i)));
  }
  telemetry_.rx_to_tx_us = 1e-3 * static_cast<double>(monotonic_now_ns() - rx_done_ns_);
}

Vec4 Firmware::torques_for(const Vec4& tension_N) const noexcept {
  Vec4 t;
  for (int i = 0; i < kNumCables; ++i) t(i) = motor_torque_for_tension_Nm(config_.model.winch[i], tension_N(i));
  return t;
}

EncoderSample Firmware::encoders() const noexcept {
  EncoderSample s;
  for (int i = 0; i < kNumCables; ++i) {
    s.motor_turns(i) = drives_[static_cast<std::size_t>(i)].status().motor_turns;
    s.motor_turns_per_s(i) = drives_[static_cast<std::size_t>(i)].status().motor_turns_per_s;
  }
  return s;
}

void Firmware::receive_all(std::int64_t) noexcept {
  // Several config buses may share one CanBus: drain each distinct one once.
  for (std::size_t b = 0; b < buses_.size(); ++b) {
    bool seen = false;
    for (std::size_t a = 0; a < b; ++a) seen = seen || buses_[a] == buses_[b];
    if (seen) continue;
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
      break;
    case FirmwareState::kPretension:
      direction_cable_ = 0;
      direction_stepping_ = false;
      break;
    case FirmwareState::kTracking: tracking_start_ns_ = now_ns; break;
    case FirmwareState::kStopped:
      for (const WinchDrive& d : drives_) send(d.bus(), d.idle_frame());
      break;
    case FirmwareState::kFault:
      for (const WinchDrive& d : drives_) send(d.bus(), d.estop_frame());
      break;
    default: break;
  }
}

void Firmware::fail(FirmwareFault f, int drive, std::int64_t now_ns) noexcept {
  fault_ = f;
  fault_drive_ = drive;
  enter(FirmwareState::kFault, now_ns);
}

bool Firmware::check_drives(std::int64_t now_ns) noexcept {
  for (const CanBus* b : buses_) {
    if (b->state() == BusState::kBusOff) {
      fail(FirmwareFault::kBusOff, -1, now_ns);
      return false;
    }
  }
  const std::int64_t hb_timeout = seconds_to_ns(config_.can.heartbeat_timeout_s);
  const std::int64_t enc_timeout = seconds_to_ns(settings_.encoder_timeout_s);
  const bool armed =
      state_ == FirmwareState::kPretension || state_ == FirmwareState::kTracking || state_ == FirmwareState::kHolding;
  for (int i = 0; i < kNumCables; ++i) {
    const WinchDrive& d = drives_[static_cast<std::size_t>(i)];
    if (!d.alive(now_ns, hb_timeout)) {
      fail(FirmwareFault::kDriveLost, i, now_ns);
      return false;
    }
    if (!armed) continue;  // errors are cleared while arming
    if (d.status().axis_error != 0) {
      fail(FirmwareFault::kDriveError, i, now_ns);
      return false;
    }
    if (!d.closed_loop()) {
      fail(FirmwareFault::kDriveLeftClosedLoop, i, now_ns);
      return false;
    }
    if (!d.encoder_fresh(now_ns, enc_timeout)) {
      fail(FirmwareFault::kEncoderStale, i, now_ns);
      return false;
    }
  }
  return true;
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
  receive_all(now_ns);
  rx_done_ns_ = monotonic_now_ns();
  const double in_state_s = 1e-9 * static_cast<double>(now_ns - state_since_ns_);

  if (state_ != FirmwareState::kFault && state_ != FirmwareState::kStopped) {
    if (consecutive_overruns_ >= settings_.overrun_fault_count) fail(FirmwareFault::kOverruns, -1, now_ns);
  }

  switch (state_) {
    case FirmwareState::kBoot: {
      bool all = true;
      for (const WinchDrive& d : drives_) all = all && d.status().heartbeat_seen && d.status().encoder_seen;
      if (all) {
        // The grab is at the configured home at power-up (docs/firmware.md).
        cycle_.home(encoders(), config_.model.p_WHome);
        enter(stop_requested_ ? FirmwareState::kStopped : FirmwareState::kArming, now_ns);
      } else if (in_state_s > settings_.boot_timeout_s) {
        int missing = 0;
        while (missing < kNumCables && drives_[static_cast<std::size_t>(missing)].status().heartbeat_seen &&
               drives_[static_cast<std::size_t>(missing)].status().encoder_seen)
          ++missing;
        fail(FirmwareFault::kBootTimeout, missing, now_ns);
      }
      break;
    }
    case FirmwareState::kArming: {
      if (!check_drives(now_ns)) break;
      send_torques(Vec4::Zero());  // keeps the drives' watchdogs fed
      // Request closed loop 20 ms after the mode was set, again every 200 ms
      // for drives that have not confirmed it.
      if (in_state_s >= 0.02 + 0.2 * closed_loop_requests_) {
        ++closed_loop_requests_;
        for (const WinchDrive& d : drives_)
          if (!d.closed_loop()) send(d.bus(), d.closed_loop_frame());
      }
      bool all = true;
      for (const WinchDrive& d : drives_) all = all && d.closed_loop();
      if (stop_requested_) {
        enter(FirmwareState::kStopped, now_ns);
      } else if (all) {
        enter(FirmwareState::kPretension, now_ns);
      } else if (in_state_s > settings_.arming_timeout_s) {
        int first = 0;
        while (first < kNumCables && drives_[static_cast<std::size_t>(first)].closed_loop()) ++first;
        fail(FirmwareFault::kArmingTimeout, first, now_ns);
      }
      break;
    }
    case FirmwareState::kPretension: {
      if (!check_drives(now_ns)) break;
      cycle_.read(encoders());
      const CycleTelemetry& est = cycle_.estimate(dt_s_);
      telemetry_.cycle = est;
      if (stop_requested_) {
        enter(FirmwareState::kStopped, now_ns);
        break;
      }
      const double ramp = std::clamp(in_state_s / settings_.pretension_s, 0.0, 1.0);
      Vec4 tension = ramp * holding_tension_N_;
      if (ramp >= 1.0) {
        if (!direction_stepping_ && direction_cable_ == 0 &&
            !(est.fk_residual_m <= settings_.home_residual_tolerance_m)) {
          fail(FirmwareFault::kHomeInconsistent, -1, now_ns);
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
            fail(FirmwareFault::kDirectionCheck, direction_cable_, now_ns);
            break;
          }
          direction_stepping_ = false;
          if (++direction_cable_ == kNumCables) {
            enter(FirmwareState::kTracking, now_ns);
            // fall through to TRACKING next period; hold this period
          }
        }
      }
      tension = tension.cwiseMax(0.0);
      send_torques(torques_for(tension));
      break;
    }
    case FirmwareState::kTracking:
    case FirmwareState::kHolding: {
      if (!check_drives(now_ns)) break;
      cycle_.read(encoders());
      TrajectorySample ref;
      telemetry_.tracking_t_s = 1e-9 * static_cast<double>(now_ns - tracking_start_ns_);
      if (state_ == FirmwareState::kTracking) {
        ref = trajectory_.sample(telemetry_.tracking_t_s);
      } else {
        ref = stop_.sample(in_state_s);
      }
      if (settings_.compensate_sample_age) {
        double age_s = 0.0;
        for (const WinchDrive& d : drives_) age_s += 1e-9 * static_cast<double>(now_ns - d.status().last_encoder_ns);
        cycle_.set_latency_compensation_s(std::clamp(age_s / kNumCables, 0.0, settings_.encoder_timeout_s));
      }
      const Fault f = cycle_.update(ref, dt_s_);
      telemetry_.cycle = cycle_.telemetry();
      if (f == Fault::kNonFiniteOutput) {
        fail(FirmwareFault::kControl, -1, now_ns);
        break;
      }
      send_torques(cycle_.motor_torque_Nm());
      if (state_ == FirmwareState::kTracking &&
          (stop_requested_ || telemetry_.tracking_t_s + 0.5 * dt_s_ >= settings_.tracking_duration_s)) {
        stop_.plan(ref, settings_.stop_decel_mps2, settings_.stop_min_s);
        enter(FirmwareState::kHolding, now_ns);
      } else if (state_ == FirmwareState::kHolding &&
                 in_state_s + 0.5 * dt_s_ >= stop_.duration_s() + settings_.hold_s) {
        enter(FirmwareState::kStopped, now_ns);
      }
      break;
    }
    case FirmwareState::kStopped:
    case FirmwareState::kFault: break;
  }
  telemetry_.state = state_;
  telemetry_.fault = fault_;
}

}  // namespace cdpr
