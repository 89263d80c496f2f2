// `winchsim compare` and `winchsim tune`: a fair comparison of the laws.
// Fair means: the same rig, tension limits and scenarios for every law, and
// every law's gains chosen by the same automated search with the same
// budget, on tuning scenarios that are not the reported ones.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "loader/config.hpp"
#include "sim/runner.hpp"

namespace cdpr {

// One reported (or tuning) case of the comparison.
struct CompareCase {
  std::string label;     // e.g. "paper, ideal plant"
  std::string scenario;  // scenario name (ignored when trajectory_csv is set)
  PlantKind plant;
  SimParams sim;                           // sensor path / model error of this case
  double latency_compensation_s = 0.0;     // the cycle's prediction over the known measurement delay
  std::filesystem::path trajectory_csv{};  // non-empty: this waypoint CSV is the reference
  double rate_hz = 1000.0;
  std::optional<double> settle_s{};  // default: the scenario's
};
// The tuning cases (`winchsim tune --cases`):
//   kPaper: the paper rig's experiment (tune-lissajous, tune-steps,
//     tune-recovery on the ideal and winch plants, one with sensor effects);
//     what config/gains/tuned.yaml was tuned on.
//   kRig: any rig, on its own winch plant and sensor path: tune-box-lissajous
//     and tune-box-steps (scaled to the rig's workspace and limits), nominal
//     and with the robustness variants (plant mass +-20 %, cable EA +-30 %,
//     each sensor effect toggled).
enum class TuningSet : std::uint8_t { kPaper, kRig };

// The reported cases (`winchsim compare --cases`):
//   kPaper: the paper rig's experiment (paper, payload; ideal and winch
//     plant; sensor effects, latency compensated).
//   kRig: each of `trajectories` on the rig's winch plant and sensor path,
//     steady state after 2 s, at each of `rates_hz`, then at the first rate
//     with plant mass +20 % and, separately, cable EA -30 % (plant, not model).
[[nodiscard]] std::vector<CompareCase> reported_cases(const RigConfig& cfg, TuningSet set,
                                                      const std::vector<std::filesystem::path>& trajectories = {},
                                                      const std::vector<double>& rates_hz = {1000.0});
[[nodiscard]] const char* tuning_set_name(TuningSet set) noexcept;
[[nodiscard]] bool parse_tuning_set(const std::string& name, TuningSet& out) noexcept;
[[nodiscard]] std::vector<CompareCase> tuning_cases(const RigConfig& cfg, TuningSet set);

// Weights of the smoothness figures in a tuning case's cost (per N of the
// worst cable's ripple, per unit of its HF share; commanded and true summed).
inline constexpr double kTuneRippleWeight_per_N = 10.0;
inline constexpr double kTuneHfWeight = 5.0;
// One case's cost: tracking (mm of RMS and max error, 0.01 per infeasible
// cycle after settling) plus the smoothness terms; 1e12 for a run that
// diverged or measured nothing.
[[nodiscard]] double case_cost(const Metrics& m);

// Runs every law over `cases`; returns Markdown (one section per case).
// Fair by construction: each law runs with cfg.gains and with its
// documented defaults (ControllerGains{}: the paper's Section 4 gains for
// `paper`); a row reports the tuned gains unless they track worse (RMS
// norm more than 1 % + 1 um worse, or diverged) than the defaults on that
// case, in which case it reports the defaults and says so. A law that
// diverges with both is reported unstable.
[[nodiscard]] std::string compare_controllers(const RigConfig& cfg, const std::string& gains_source,
                                              const std::vector<CompareCase>& cases, bool published_row);

// Puts `section` between the lines `<!-- winchsim compare: BEGIN id -->` and
// `<!-- winchsim compare: END id -->` of `document` (replacing what was
// there), or appends it with the two marker lines when they are missing.
[[nodiscard]] std::string replace_section(const std::string& document, const std::string& id,
                                          const std::string& section);

// Scalar cost of one gain set on the tuning cases (lower is better).
[[nodiscard]] double tuning_cost(const RigConfig& cfg, ControllerKind law, const ControllerGains& gains, TuningSet set);

// Random search + local refinement, `budget` evaluations per law, seeded.
// Writes the gains file; returns a process exit code.
int tune_gains(const RigConfig& cfg, const std::string& controllers, int budget, unsigned seed,
               const std::string& out_path, TuningSet set);

// Gains as YAML (`controllers:` section), readable by load_gains_file().
[[nodiscard]] std::string gains_to_yaml(const ControllerGains& g);

}  // namespace cdpr
