// `winchctl --replay`: the estimator on a recorded candump log, no bus
// (firmware/replay.hpp), with its CSV and a summary on stdout.
#pragma once

#include <string>

#include "app/outputs.hpp"
#include "control/types.hpp"
#include "loader/config.hpp"

namespace cdpr::winchctl {

// `home`: where the grab was at power-up (the scenario's start, as --sim
// homes there) or nullptr for the configured home. Returns the process exit
// code; a signal ends it between two rows (128 + the signal). Throws on a
// malformed log or an unwritable CSV.
[[nodiscard]] int run_replay(const RigConfig& cfg, const std::string& log_path, const std::string& ifaces_arg,
                             double rate_hz, const std::string& controller, const Vec3* home, const Outputs& out);

}  // namespace cdpr::winchctl
