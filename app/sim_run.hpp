// `winchctl --sim`: the firmware and the simulated rig in one process over
// VirtualBus, on a virtual clock (faster than real time) or paced by the
// real monotonic clock (`--realtime`: the loop-timing benchmark on machines
// without CAN). The firmware code is the same as on a real bus; only the bus
// and the clock differ.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "firmware/firmware.hpp"
#include "firmware/firmware_log.hpp"
#include "firmware/loop_timing.hpp"
#include "hal/clock.hpp"
#include "hal/virtual_bus.hpp"
#include "loader/config.hpp"
#include "sim/metrics.hpp"
#include "sim/odrive_rig.hpp"
#include "sim/runner.hpp"
#include "sim/scenario.hpp"

namespace cdpr {

// Faults on the firmware's side of the bus (the rig's own are RigFaults).
struct FirmwareSideFaults {
  int bus = -1;  // config bus whose firmware-side controller is forced, -1: none
  BusState bus_state = BusState::kBusOff;
  double bus_from_s = 0.0;       // time since power-up
  double bus_until_s = 1e30;     // then error-active again (restart-ms)
  double overrun_from_s = -1.0;  // periods in [from, until) are reported as overrun, -1: none
  double overrun_until_s = 0.0;
  // One late wake-up: the first period from stall_at_s (time since power-up)
  // starts stall_s late, as a loop preempted that long would. The periods it
  // spans are skipped and counted as overruns; the rig steps through them
  // period by period (its drives' watchdogs expire, their frames queue up).
  // Virtual clock only; stall_at_s < 0: none.
  double stall_at_s = -1.0;
  double stall_s = 0.0;
};

struct FirmwareSimOptions {
  PlantKind plant = PlantKind::kIdeal;
  FirmwareSettings firmware{};
  RigFaults faults{};
  FirmwareSideFaults firmware_faults{};
  bool realtime = false;  // pace by CLOCK_MONOTONIC instead of a virtual clock
  bool keep_log = true;   // keep the TRACKING/HOLDING rows in FirmwareSimResult::log
  // Called once per period, BOOT to the end, with the firmware's row and the
  // true state (winchctl --log: a TelemetryLog ring). Returns false when the
  // row was dropped (counted in FirmwareSimResult::log_rows_dropped).
  bool (*log_sink)(void*, const SimLogRow&) = nullptr;
  void* log_context = nullptr;
  double settle_s = 5.0;         // steady-state metrics from this trajectory time
  double max_run_s = 600.0;      // safety cap on the whole run (boot included)
  double after_end_s = 0.0;      // keep stepping rig and firmware this long after STOPPED / FAULT (fault campaign)
  double stop_request_s = -1.0;  // >= 0: request a stop (as SIGINT does) at this time since power-up
  // winchctl's signal flags (read once per period; nullptr: none). stop_flag
  // set: request_stop(), the normal stop path. abort_flag set: the run ends
  // after the current period, its row logged (FirmwareSimResult::aborted).
  const std::atomic<bool>* stop_flag = nullptr;
  const std::atomic<bool>* abort_flag = nullptr;
  // The simulated hardware's own config, where it differs from what the
  // firmware is told (wrong direction signs, drum radius...). nullptr: the same.
  const RigConfig* rig_config = nullptr;
  // Wraps the firmware's end of each bus before the firmware is built
  // (winchctl --candump: a recording decorator, firmware/bus_recorder.hpp).
  // Called once per config bus, in order, with the bus index, the firmware's
  // VirtualBus endpoint and the run's clock; returns the CanBus the firmware
  // is given: the endpoint itself or a decorator of it that outlives the
  // run. nullptr: the firmware gets the endpoints. Bus reports still count
  // the endpoints.
  CanBus* (*wrap_bus)(void*, std::size_t, CanBus&, const Clock&) = nullptr;
  void* wrap_context = nullptr;
  // Called right before the first and right after the last period (tests
  // count heap allocations between them).
  void (*on_loop_begin)(void*) = nullptr;
  void (*on_loop_end)(void*) = nullptr;
  void* hook_context = nullptr;
};

struct BusReport {
  std::string name;
  std::int64_t bitrate_bps = 0;
  double load_measured = 0.0;  // busy fraction while TRACKING
  BusCounters firmware_side{};
};

struct FirmwareSimResult {
  Metrics metrics;                     // over TRACKING, t = trajectory time (as winchsim run)
  std::vector<LogRow> log;             // TRACKING and HOLDING periods (keep_log)
  std::uint64_t log_rows_dropped = 0;  // log_sink returned false
  bool aborted = false;                // ended by abort_flag before STOPPED / FAULT
  FirmwareState final_state = FirmwareState::kBoot;
  FirmwareFault fault = FirmwareFault::kNone;
  int fault_drive = -1;
  std::uint32_t fault_detail = 0;
  FaultReaction reaction = FaultReaction::kNone;
  double fault_at_s = -1.0;        // detection, time since power-up
  double fault_reaction_s = -1.0;  // detection to the end of the reaction (disarmed)
  double boot_to_tracking_s = 0;   // time from power-up to TRACKING
  double min_z_m = 1e30;           // lowest true height while airborne, outside LANDING/STOPPED
  bool floor_hit = false;          // the grab touched the floor outside LANDING (a fall)
  FirmwareCounters counters{};
  DiagnosticsSummary diagnostics{};                 // the drives' temperatures, bus and powers over the run
  std::optional<odrive::ErrorStatus> fault_errors;  // the fault drive's Get_Error answer (drive faults)
  bool drives_checked = false;                      // BOOT's drive check ran (the rig file names can.endpoints_file)
  std::vector<std::string> drive_check_findings;    // what it found (describe_drive_check), empty: nothing
  LoopTiming timing{};                              // meaningful with realtime = true
  std::vector<BusReport> buses;
};

// One two-ended VirtualBus per config bus on `clock`: end 0 the host's (the
// firmware, or winchctl scan and configure-drives), end 1 the simulated
// rig's.
struct SimWires {
  std::vector<std::unique_ptr<VirtualBus>> wires;
  std::vector<CanBus*> host, rig;
};
[[nodiscard]] SimWires make_sim_wires(const CanConfig& can, Clock& clock);

// Throws (start-up only) on a bad configuration or scenario.
// `winchsim run`'s control cycle: the rig file's velocity low-pass and cable
// stretch (as the firmware runs them), and a prediction over the sensor
// path's delay of measurement_delay_periods periods: what the firmware
// predicts over (the rig file's can.encoder_latency_s, the sensor path's
// delay at its 1 ms encoder period, plus each sample's measured age) comes
// to that in a run without timestamps; the drive setpoints led by the
// command delay and half a period. Each replaced where the command line
// gives its own (0: none).
[[nodiscard]] inline CycleSettings closed_loop_cycle_settings(const RigConfig& cfg, double rate_hz,
                                                              std::optional<double> velocity_cutoff_hz = {},
                                                              std::optional<double> latency_compensation_s = {}) {
  CycleSettings c;
  c.velocity_cutoff_hz = velocity_cutoff_hz.value_or(cfg.estimator.velocity_cutoff_hz);
  c.latency_compensation_s = latency_compensation_s.value_or(cfg.sim.sensors.measurement_delay_periods / rate_hz);
  c.cable_stretch = cfg.estimator.cable_stretch;
  c.setpoint_lead_s = (cfg.sim.sensors.command_delay_periods + 0.5) / rate_hz;
  return c;
}

[[nodiscard]] FirmwareSimResult run_firmware_sim(const RigConfig& config, const Scenario& scenario,
                                                 const FirmwareSimOptions& options);

}  // namespace cdpr
