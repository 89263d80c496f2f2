// `winchctl --sim`: the firmware against the simulated rig in this process
// (app/sim_run.hpp), with winchctl's log, candump recording, metrics and
// plots (and, for the plots, the same run with FTSMC for the paper's Fig. 4).
#pragma once

#include <optional>
#include <string>

#include "app/outputs.hpp"
#include "control/controller.hpp"
#include "firmware/realtime.hpp"
#include "loader/config.hpp"
#include "sim/runner.hpp"
#include "sim/scenario.hpp"

namespace cdpr::winchctl {

struct SimRequest {
  PlantKind plant = PlantKind::kIdeal;
  ControllerKind controller = ControllerKind::kDoNftsmc;
  double rate_hz = 1000.0;
  double duration_s = 20.0;        // tracking time
  bool realtime = false;           // pace by CLOCK_MONOTONIC (the loop-timing benchmark)
  RealtimeRequest rt{};            // with realtime: SCHED_FIFO and the CPU, as on a rig
  std::string candump_path;        // record the firmware's end of every bus ("" : none)
  std::optional<double> settle_s;  // steady-state metrics from this trajectory time (default: the scenario's)
};

// Runs it; returns the process exit code (0 STOPPED, 1 otherwise, 128 + the
// signal when a second signal cut the run short). Throws at start-up.
[[nodiscard]] int run_sim(const RigConfig& cfg, const Scenario& sc, const SimRequest& req, const Outputs& out);

}  // namespace cdpr::winchctl
