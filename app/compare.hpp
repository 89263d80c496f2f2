// `winchsim compare` and `winchsim tune`: a fair comparison of the laws.
// Fair means: the same rig, tension limits and scenarios for every law, and
// every law's gains chosen by the same automated search with the same
// budget, on tuning scenarios that are not the reported ones.
#pragma once

#include <string>
#include <vector>

#include "loader/config.hpp"
#include "sim/runner.hpp"

namespace cdpr {

// One reported case of the comparison.
struct CompareCase {
  std::string label;     // e.g. "paper, ideal plant"
  std::string scenario;  // scenario name
  PlantKind plant;
  SimParams sim;                        // sensor path / model error of this case
  double latency_compensation_s = 0.0;  // the cycle's prediction over the known measurement delay
};

[[nodiscard]] std::vector<CompareCase> reported_cases(const RigConfig& cfg);
[[nodiscard]] std::vector<CompareCase> tuning_cases(const RigConfig& cfg);

// Runs every law over reported_cases(); returns Markdown.
[[nodiscard]] std::string compare_controllers(const RigConfig& cfg, const std::string& gains_source);

// Scalar cost of one gain set on the tuning cases (lower is better).
[[nodiscard]] double tuning_cost(const RigConfig& cfg, ControllerKind law, const ControllerGains& gains);

// Random search + local refinement, `budget` evaluations per law, seeded.
// Writes the gains file; returns a process exit code.
int tune_gains(const RigConfig& cfg, const std::string& controllers, int budget, unsigned seed,
               const std::string& out_path);

// Gains as YAML (`controllers:` section), readable by load_gains_file().
[[nodiscard]] std::string gains_to_yaml(const ControllerGains& g);

}  // namespace cdpr
