// The closed-loop runner: a simulated plant coupled straight to the
// firmware's ControlCycle (no bus, no drives): the paper's experiment.
// The cycle sees only what the firmware sees: encoder turns and turn rates
// (through the sensor model: quantisation, PLL, delay), never the true state.
#pragma once

#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "control/controller.hpp"
#include "control/cycle.hpp"
#include "control/rig_model.hpp"
#include "sim/metrics.hpp"
#include "sim/scenario.hpp"
#include "sim/sim_params.hpp"

namespace cdpr {

enum class PlantKind : std::uint8_t { kIdeal = 0, kWinch = 1 };
[[nodiscard]] const char* plant_name(PlantKind k) noexcept;
[[nodiscard]] bool parse_plant_name(const std::string& name, PlantKind& out) noexcept;

class Plant;
// The plant of `kind` for `model` changed as `sim` says (start-up; throws
// what the plant's constructor throws).
[[nodiscard]] std::unique_ptr<Plant> make_plant(PlantKind kind, const RigModel& model, const SimParams& sim);

struct RunOptions {
  PlantKind plant = PlantKind::kIdeal;
  ControllerKind controller = ControllerKind::kDoNftsmc;
  double rate_hz = 1000.0;
  std::optional<double> duration_s;  // default: the scenario's
  std::optional<double> settle_s;    // default: the scenario's
  bool keep_log = true;              // keep every row (for CSV/plots); metrics need no log
  CycleSettings cycle{};
  // Called right before the first and right after the last period (tests
  // count heap allocations between them). Not called inside the loop.
  void (*on_loop_begin)(void*) = nullptr;
  void (*on_loop_end)(void*) = nullptr;
  void* hook_context = nullptr;
};

struct RunResult {
  Metrics metrics;
  std::vector<LogRow> log;
};

// The controller is given `model` and `gains`; the plant and the sensor path
// are `model` changed as `sim` says.
[[nodiscard]] RunResult run_closed_loop(const RigModel& model, const ControllerGains& gains, const SimParams& sim,
                                        const Scenario& scenario, const RunOptions& options);

}  // namespace cdpr
