// Worst-case CAN bus load of a configuration, before anything is sent.
// Per drive and control period: the command mode's setpoint
// (Set_Input_Torque: 4 data bytes; Set_Input_Vel, Set_Input_Pos: 8); per
// encoder period: one Get_Encoder_Estimates (8 bytes); per heartbeat period:
// one Heartbeat (8 bytes); per diagnostics period (can.diagnostics_period_s)
// three RTR requests and their 8-byte answers (Get_Temperature,
// Get_Bus_Voltage_Current, Get_Powers). Each frame counts its worst-case length with bit
// stuffing and interframe space (worst_case_frame_bits: 55 + 10 n bits).
// Config buses mapped onto the same interface (`--can` with one interface
// for two buses) add up.
#pragma once

#include <cstddef>
#include <span>
#include <string>
#include <vector>

#include "control/rig_model.hpp"
#include "hal/can_config.hpp"

namespace cdpr {

struct BusBudget {
  std::string name;  // the interface (or the config bus name)
  std::uint32_t bitrate_bps = 0;
  int drives = 0;
  double bits_per_s = 0.0;
  double load = 0.0;  // bits_per_s / bitrate
};

inline constexpr double kMaxBusLoad = 0.9;  // refuse a configuration above this

// iface_of_bus[b]: the interface index config bus b is mapped onto (empty:
// one interface per config bus). names: one per interface.
[[nodiscard]] std::vector<BusBudget> bus_budget(const CanConfig& can, double rate_hz,
                                                std::span<const std::size_t> iface_of_bus = {},
                                                std::span<const std::string> iface_names = {},
                                                DriveCommandMode mode = DriveCommandMode::kTorque);

}  // namespace cdpr
