// winchctl's checks before any motion (docs/firmware.md, "Checks before
// motion"): the trajectory and every stop it could need, and the buses'
// worst-case load. Each prints why it refuses.
#pragma once

#include <cstddef>
#include <span>
#include <string>

#include "control/controller.hpp"
#include "control/trajectory.hpp"
#include "loader/config.hpp"

namespace cdpr::winchctl {

// Before any motion: the whole path against the workspace, the pulleys'
// hull, the speed and acceleration limits and tension feasibility, at the
// control period. Prints the first offending time and reason; false: refuse.
// Then the stops and landings it would need (verify_stop_paths): refused
// too if one of them cannot be flown.
[[nodiscard]] bool trajectory_accepted(const RigConfig& cfg, const Trajectory& trajectory, double duration_s,
                                       double rate_hz, const std::string& what);

// The worst-case load of every bus at rate_hz (iface_of_bus/iface_names:
// config buses mapped onto interfaces, empty: one per config bus) with the
// command mode's setpoints, printed; false (with the reason on stderr):
// above firmware/bus_budget.hpp's limit.
[[nodiscard]] bool bus_load_accepted(const CanConfig& can, double rate_hz,
                                     std::span<const std::size_t> iface_of_bus = {},
                                     std::span<const std::string> iface_names = {},
                                     DriveCommandMode mode = DriveCommandMode::kTorque);

// The law against the rig file's command mode: ff (no position feedback)
// only with a drive-loop mode. Prints why it refuses (who: "winchctl",
// "winchsim"); false: refuse before anything is sent.
[[nodiscard]] bool law_accepted(const RigConfig& cfg, ControllerKind law, const char* who);

}  // namespace cdpr::winchctl
