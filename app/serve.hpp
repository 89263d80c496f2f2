// `winchsim serve`: the simulated rig in real time on real CAN interfaces
// (vcan in tests): four ODrive axes answering on the bus, so the firmware in
// another process cannot tell it from a real rig.
#pragma once

#include <atomic>
#include <string>
#include <vector>

#include "loader/config.hpp"
#include "sim/odrive_rig.hpp"
#include "sim/runner.hpp"

namespace cdpr {

struct ServeOptions {
  PlantKind plant = PlantKind::kIdeal;
  double rate_hz = 1000.0;   // rig period
  double duration_s = 60.0;  // then exit
  DisturbanceParams disturbance{};
  RigFaults faults{};
  std::string truth_log;  // CSV of the true state per rig step; mono_s = CLOCK_MONOTONIC seconds
  const std::atomic<bool>* stop = nullptr;
};

struct ServeResult {
  long steps = 0;
  RigCounters counters{};
  std::uint64_t plant_steps = 0;
  AxisCounters axes{};  // the four axes' counters, summed
};

// ifaces: one per config bus (in order; the last is repeated if fewer).
// Throws at start-up (interfaces, config).
ServeResult serve_rig(const RigConfig& cfg, const std::vector<std::string>& ifaces, const ServeOptions& opt);

}  // namespace cdpr
