// `winchctl --sim`: the firmware and the simulated rig in one process over
// VirtualBus, on a virtual clock (faster than real time) or paced by the
// real monotonic clock (`--realtime`: the loop-timing benchmark on machines
// without CAN). The firmware code is the same as on a real bus; only the bus
// and the clock differ.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "firmware/firmware.hpp"
#include "firmware/firmware_log.hpp"
#include "firmware/loop_timing.hpp"
#include "sim/metrics.hpp"
#include "sim/odrive_rig.hpp"
#include "sim/runner.hpp"
#include "sim/scenario.hpp"

namespace cdpr {

struct FirmwareSimOptions {
  PlantKind plant = PlantKind::kIdeal;
  FirmwareSettings firmware{};
  RigFaults faults{};
  bool realtime = false;  // pace by CLOCK_MONOTONIC instead of a virtual clock
  bool keep_log = true;   // keep the TRACKING/HOLDING rows in FirmwareSimResult::log
  // Called once per period, BOOT to the end, with the firmware's row and the
  // true state (winchctl --log: a TelemetryLog ring). Returns false when the
  // row was dropped (counted in FirmwareSimResult::log_rows_dropped).
  bool (*log_sink)(void*, const SimLogRow&) = nullptr;
  void* log_context = nullptr;
  double settle_s = 5.0;         // steady-state metrics from this trajectory time
  double max_run_s = 600.0;      // safety cap on the whole run (boot included)
  double stop_request_s = -1.0;  // >= 0: request a stop (as SIGINT does) at this time since power-up
  // The simulated hardware's own config, where it differs from what the
  // firmware is told (wrong direction signs, drum radius...). nullptr: the same.
  const RigConfig* rig_config = nullptr;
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
  FirmwareState final_state = FirmwareState::kBoot;
  FirmwareFault fault = FirmwareFault::kNone;
  int fault_drive = -1;
  double boot_to_tracking_s = 0;  // time from power-up to TRACKING
  FirmwareCounters counters{};
  LoopTiming timing{};  // meaningful with realtime = true
  std::vector<BusReport> buses;
};

// Throws (start-up only) on a bad configuration or scenario.
[[nodiscard]] FirmwareSimResult run_firmware_sim(const RigConfig& config, const Scenario& scenario,
                                                 const FirmwareSimOptions& options);

}  // namespace cdpr
