// The firmware's fault detection (docs/safety.md, "Faults"): every rule
// that watches the drives, the buses, the loop's timing and the control
// cycle's estimate, with the timers those rules keep. Built at start-up
// from the config and the period; each check takes this period's plain
// inputs and returns what it found (a FaultVerdict, or none). It knows
// nothing of the state machine: the caller says which rules apply
// (`armed`, MotionRules) and decides the reaction (Firmware::fail).
// Allocates only in its constructor; the checks never allocate or throw.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "control/cycle.hpp"
#include "control/types.hpp"
#include "firmware/firmware_config.hpp"
#include "firmware/firmware_fault.hpp"
#include "hal/can_bus.hpp"
#include "hal/winch_drive.hpp"

namespace cdpr {

// One config bus as read this period. Several config buses may share one
// CanBus; only the first of them is read and checked (`read` false for the
// others: their timers stay at rest).
struct BusReading {
  bool read = true;
  BusState state = BusState::kErrorActive;
  std::uint64_t rx_overflow = 0;  // frames lost to receive-queue overflow since the bus opened
};

// Which of the control rules a state asks for.
enum class MotionRules : std::uint8_t {
  kTracking,  // all of them; the infeasible-tension timer raises its fault
  kStopping,  // workspace and speed; the infeasible-tension timer counts but raises nothing (HOLDING)
  kReacting,  // the control and geometric rules only: workspace, speed and tensions are being reacted to
};

class SafetyMonitor {
 public:
  // home_residual_tolerance_m: the FK residual the lengths may have at home
  // (FirmwareSettings), above which a cable paying out at its floor is slack.
  SafetyMonitor(const FirmwareConfig& config, double period_s, double home_residual_tolerance_m, std::size_t bus_count);

  // Every period, whatever the state: the loop woke late (the previous
  // period missed its deadline) or not. overrun_periods in a row: overruns.
  [[nodiscard]] FaultVerdict check_overruns(bool overran) noexcept;

  // buses[b]: config bus b. A bus bus-off for longer than the encoder bridge
  // (bus_off, naming the bus), error-passive for error_passive_max_s
  // (bus_errors, naming the bus), more than rx_overflow_max frames lost to
  // receive overflow over all buses since the first check (bus_errors).
  [[nodiscard]] FaultVerdict check_buses(std::span<const BusReading> buses, std::int64_t now_ns) noexcept;

  // Per drive, in order: heartbeat age (drive_lost); once armed, axis error
  // bits (drive_error), closed loop (drive_left_closed_loop, the axis state
  // as detail) and encoder age beyond the bridge (encoder_stale).
  [[nodiscard]] FaultVerdict check_drives(const std::array<WinchDrive, kNumCables>& drives, bool armed,
                                          std::int64_t now_ns) const noexcept;
  // A drive's motor above safety.motor_temperature_max_C (Get_Temperature),
  // reported once (motor_temperature): the landing it starts runs with the
  // motor still hot.
  [[nodiscard]] FaultVerdict check_diagnostics(const std::array<WinchDrive, kNumCables>& drives) noexcept;
  // Every drive's motor supply gone at once (an emergency-stop chain): each
  // reports DC_BUS_UNDER_VOLTAGE, or (safety.bus_voltage_min_V > 0) a bus
  // voltage below it no older than two diagnostics periods. The firmware
  // checks it every period from PRETENSION on, and after a drive's
  // under-voltage ended the run, for the heartbeat timeout.
  [[nodiscard]] bool motor_power_lost(const std::array<WinchDrive, kNumCables>& drives,
                                      std::int64_t now_ns) const noexcept;

  // The cycle's result of this period: its fault (control), the FK residual
  // timer (fk_residual) and the slack timers (slack_cable, naming the cable)
  // hold while a drive's estimate is bridged (estimate_bridged); then, as
  // `rules` asks, workspace, speed and the infeasible-tension timer.
  [[nodiscard]] FaultVerdict check_control(const CycleTelemetry& tm, Fault cycle_fault, bool estimate_bridged,
                                           MotionRules rules) noexcept;

  // At the end of every period: a bus refused a frame in it (send
  // failures). send_failure_periods such periods in a row: bus_errors. While
  // a bus is bus-off its refused frames are the bus-off rule's.
  [[nodiscard]] FaultVerdict check_send_failures(bool refused_this_period) noexcept;

  [[nodiscard]] bool any_bus_off() const noexcept;

 private:
  SafetyConfig safety_;
  double tension_min_N_, max_speed_mps_;
  double period_s_;
  double home_residual_tolerance_m_;
  std::int64_t heartbeat_timeout_ns_;
  std::int64_t bridge_ns_;  // the encoder bridge: encoder_bridge_cycles + 1 periods
  std::int64_t error_passive_max_ns_;
  std::int64_t bus_reading_max_age_ns_;   // two diagnostics periods
  Vec3 workspace_lo_m_, workspace_hi_m_;  // the workspace box grown by the margin

  int consecutive_overruns_ = 0;
  std::vector<std::int64_t> bus_off_since_ns_;        // per bus, 0: not bus-off
  std::vector<std::int64_t> error_passive_since_ns_;  // per bus, 0: not error-passive
  bool rx_overflow_started_ = false;
  std::uint64_t rx_overflow_start_ = 0;
  int send_failure_run_ = 0;
  double fk_bad_s_ = 0.0, infeasible_s_ = 0.0;
  bool temperature_reported_ = false;
  std::array<double, kNumCables> slack_s_{};
};

}  // namespace cdpr
