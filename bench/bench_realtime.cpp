// bench_realtime: the realtime factor of `winchsim run` on the realistic rig
// (simulated seconds per wall second of the closed loop: sensors, cycle,
// drives, plant; as `winchsim run` reports it), for each way the drives can be modelled, measured
// side by side: every iteration runs realistic_loop.csv (do-nftsmc, 1 kHz,
// winch plant, no log) once in each of
//   no_drives  the rig file without its drives: section (ideal torque sources)
//   torque     the drives' 8 kHz loops emulated, torque mode
//   velocity   the same, velocity mode (the rig file's)
//   position   the same, position mode
// in that order, so a load change on the shared machine hits them alike.
// Counters: each case's realtime factor over the iteration (rtf_*), and
// each drive mode's against no_drives (ratio_*) and velocity against torque.
//   build/bin/bench_realtime --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
// (docs/performance.md: the medians over the repetitions.)
#include <benchmark/benchmark.h>

#include <array>
#include <filesystem>
#include <string>

#include "app/scenario_choice.hpp"
#include "app/sim_run.hpp"
#include "loader/config.hpp"
#include "sim/runner.hpp"

namespace cdpr {
namespace {

const std::filesystem::path kSource = CDPR_SOURCE_DIR;

struct Case {
  const char* name;
  bool drives;
  DriveCommandMode mode;
};
constexpr std::array<Case, 4> kCases{{{"no_drives", false, DriveCommandMode::kTorque},
                                      {"torque", true, DriveCommandMode::kTorque},
                                      {"velocity", true, DriveCommandMode::kVelocity},
                                      {"position", true, DriveCommandMode::kPosition}}};

void BM_RealtimeFactor_RealisticLoop(benchmark::State& state) {
  const RigConfig base = load_rig_config(kSource / "config/realistic.yaml");
  const Scenario sc = choose_scenario("", base.model, kSource / "config/trajectories/realistic_loop.csv");
  std::array<RigConfig, kCases.size()> cfgs;
  for (std::size_t i = 0; i < kCases.size(); ++i) {
    cfgs[i] = base;
    cfgs[i].model.drives.emulated = kCases[i].drives;
    cfgs[i].model.drives.mode = kCases[i].mode;
  }
  RunOptions opt;
  opt.plant = PlantKind::kWinch;
  opt.controller = ControllerKind::kDoNftsmc;
  opt.rate_hz = 1000.0;
  opt.keep_log = false;
  opt.cycle = closed_loop_cycle_settings(base, opt.rate_hz);
  std::array<double, kCases.size()> wall_s{}, sim_s{};
  for (auto _ : state) {
    for (std::size_t i = 0; i < kCases.size(); ++i) {
      const RunResult r = run_closed_loop(cfgs[i].model, cfgs[i].gains, cfgs[i].sim, sc, opt);
      benchmark::DoNotOptimize(r.metrics.rms_position_error_m);
      // The loop's own wall time (as `winchsim run` reports it): set-up and
      // the metrics' spectra after the loop are not in it.
      if (!r.metrics.realtime_factor || !(*r.metrics.realtime_factor > 0.0)) {
        state.SkipWithError("the run reported no realtime factor");
        return;
      }
      wall_s[i] += r.metrics.duration_s / *r.metrics.realtime_factor;
      sim_s[i] += r.metrics.duration_s;
    }
  }
  std::array<double, kCases.size()> rtf{};
  for (std::size_t i = 0; i < kCases.size(); ++i) {
    rtf[i] = wall_s[i] > 0.0 ? sim_s[i] / wall_s[i] : 0.0;
    state.counters[std::string("rtf_") + kCases[i].name] = rtf[i];
  }
  for (std::size_t i = 1; i < kCases.size(); ++i)
    state.counters[std::string("ratio_") + kCases[i].name] = rtf[0] > 0.0 ? rtf[i] / rtf[0] : 0.0;
  state.counters["velocity_vs_torque"] = rtf[1] > 0.0 ? rtf[2] / rtf[1] : 0.0;
}

BENCHMARK(BM_RealtimeFactor_RealisticLoop)->Unit(benchmark::kMillisecond)->MinTime(2.0);

}  // namespace
}  // namespace cdpr

BENCHMARK_MAIN();
