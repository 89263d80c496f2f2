// bench_control: one control step (forward kinematics + observer + law +
// tension distribution + torque conversion), i.e. ControlCycle::update().
//
// The benchmark loop includes the plant step; each case also times single
// update() calls with steady_clock and reports the median and
// p99 of the per-call times as counters (median_ns, p99_ns), next to Google
// Benchmark's own mean time per iteration. All cases run side by side in one
// process, so their ratios are meaningful on a noisy shared machine.
//   build/bin/bench_control --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <string>
#include <vector>

#include "app/scenario_choice.hpp"
#include "control/cycle.hpp"
#include "control/kinematics.hpp"
#include "control/trajectory.hpp"
#include "sim/plant.hpp"
#include "sim/scenario.hpp"

namespace cdpr {
namespace {

// The cycle runs in closed loop with the ideal plant (the plant's time is
// not measured). feasible: steady tracking of paper-smooth after a 5 s
// warm-up. saturated: the first second of the paper scenario (grab at rest
// at the origin, reference 1.7 m away and moving), restarted every second,
// where the wanted forces are mostly infeasible.
void run_case(benchmark::State& state, ControllerKind kind, bool saturated) {
  const RigModel model = paper_rig();
  const ControllerGains gains;
  auto ctrl = make_controller(kind, model, gains);
  ControlCycle cycle(model, *ctrl, CycleSettings{});
  const Scenario sc = make_scenario(saturated ? "paper" : "paper-smooth", model);
  const Disturbance dist(sc.disturbance);
  IdealPlant plant(model, ModelError{}, 2e-4);
  const double dt = 1e-3;
  long k = 0;
  auto restart = [&] {
    const TensionResult hold = cycle.holding_tensions(sc.p_WG_start_m);
    plant.reset(sc.p_WG_start_m, hold.tension_N);
    cycle.home(plant.encoders(), sc.p_WG_start_m);
    k = 0;
  };
  auto step = [&](bool timed, std::vector<double>* ns) {
    cycle.read(plant.encoders());
    const double t = static_cast<double>(k) * dt;
    const TrajectorySample ref = sc.trajectory->sample(t);
    const auto t0 = std::chrono::steady_clock::now();
    const Fault f = cycle.update(ref, dt);
    const auto t1 = std::chrono::steady_clock::now();
    benchmark::DoNotOptimize(cycle.motor_torque_Nm());
    if (timed && ns->size() < ns->capacity()) ns->push_back(std::chrono::duration<double, std::nano>(t1 - t0).count());
    plant.advance(t, dt, cycle.motor_torque_Nm(), dist);
    ++k;
    return f;
  };
  restart();
  if (!saturated) {
    for (int i = 0; i < 5000; ++i) (void)step(false, nullptr);
  }
  std::vector<double> ns;
  ns.reserve(1 << 20);
  long infeasible = 0, calls = 0;
  for (auto _ : state) {
    if (saturated && k >= 1000) {
      state.PauseTiming();
      restart();
      state.ResumeTiming();
    }
    if (step(true, &ns) == Fault::kTensionInfeasible) ++infeasible;
    ++calls;
  }
  std::sort(ns.begin(), ns.end());
  if (!ns.empty()) {
    state.counters["median_ns"] = ns[ns.size() / 2];
    state.counters["p99_ns"] = ns[static_cast<std::size_t>(0.99 * static_cast<double>(ns.size() - 1))];
  }
  state.counters["infeasible_frac"] = static_cast<double>(infeasible) / static_cast<double>(std::max(calls, 1L));
}

void BM_ControlStep_DoNftsmc_Feasible(benchmark::State& s) { run_case(s, ControllerKind::kDoNftsmc, false); }
void BM_ControlStep_DoNftsmc_Saturated(benchmark::State& s) { run_case(s, ControllerKind::kDoNftsmc, true); }
void BM_ControlStep_Paper_Feasible(benchmark::State& s) { run_case(s, ControllerKind::kPaper, false); }
void BM_ControlStep_Ftsmc_Feasible(benchmark::State& s) { run_case(s, ControllerKind::kFtsmc, false); }
void BM_ControlStep_Pd_Feasible(benchmark::State& s) { run_case(s, ControllerKind::kPd, false); }
void BM_ControlStep_Pd_Saturated(benchmark::State& s) { run_case(s, ControllerKind::kPd, true); }

BENCHMARK(BM_ControlStep_DoNftsmc_Feasible);
BENCHMARK(BM_ControlStep_DoNftsmc_Saturated);
BENCHMARK(BM_ControlStep_Paper_Feasible);
BENCHMARK(BM_ControlStep_Ftsmc_Feasible);
BENCHMARK(BM_ControlStep_Pd_Feasible);
BENCHMARK(BM_ControlStep_Pd_Saturated);

// The pieces alone, for attribution.
void BM_ForwardKinematics(benchmark::State& state) {
  const RigModel model = paper_rig();
  const Vec4 L = cable_lengths_m(model, Vec3(1.3, 0.7, 1.2));
  for (auto _ : state) benchmark::DoNotOptimize(forward_kinematics(model, L, Vec3(0, 0, 1)));
}
void BM_TensionDistribution_Feasible(benchmark::State& state) {
  const RigModel model = paper_rig();
  const Mat34 W = structure_matrix(cable_jacobian(model, Vec3(1.3, 0.7, 1.2)));
  TensionSettings ts;
  for (auto _ : state) benchmark::DoNotOptimize(distribute_tensions(W, Vec3(1.0, -0.5, 10.0), ts));
}
void BM_TensionDistribution_Infeasible(benchmark::State& state) {
  const RigModel model = paper_rig();
  const Mat34 W = structure_matrix(cable_jacobian(model, Vec3(1.3, 0.7, 1.2)));
  TensionSettings ts;
  for (auto _ : state) benchmark::DoNotOptimize(distribute_tensions(W, Vec3(30.0, -5.0, -20.0), ts));
}
BENCHMARK(BM_ForwardKinematics);
BENCHMARK(BM_TensionDistribution_Feasible);
BENCHMARK(BM_TensionDistribution_Infeasible);

// Planning a stop, done once in the period a stop starts (HOLDING,
// FAULT_HOLD): the straight StopProfile against the PathStop, which samples
// the path ahead (up to 4 rounds of 16) on the paper sinusoid and on a
// waypoint spline; then one sample of each (every period of the stop).
void BM_StopPlan_Straight(benchmark::State& state) {
  const SinusoidTrajectory paper = SinusoidTrajectory::paper();
  const TrajectorySample from = paper.sample(6.03);
  StopProfile stop;
  for (auto _ : state) {
    stop.plan(from, 5.0, 0.2);
    benchmark::DoNotOptimize(stop.duration_s());
  }
}
void BM_StopPlan_PathSinusoid(benchmark::State& state) {
  const SinusoidTrajectory paper = SinusoidTrajectory::paper();
  PathStop stop;
  for (auto _ : state) {
    stop.plan(paper, 6.03, 5.0, 0.2);
    benchmark::DoNotOptimize(stop.duration_s());
  }
}
void BM_StopPlan_PathWaypoints(benchmark::State& state) {
  const RigModel model = paper_rig();
  const Scenario sc = choose_scenario("csv", model, std::string(CDPR_SOURCE_DIR) + "/config/trajectories/square.csv");
  PathStop stop;
  for (auto _ : state) {
    stop.plan(*sc.trajectory, 6.0, 5.0, 0.2);
    benchmark::DoNotOptimize(stop.duration_s());
  }
}
void BM_StopSample_Path(benchmark::State& state) {
  const SinusoidTrajectory paper = SinusoidTrajectory::paper();
  PathStop stop;
  stop.plan(paper, 6.03, 5.0, 0.2);
  double u = 0.0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(stop.sample(u));
    u = u > 1.0 ? 0.0 : u + 1e-3;
  }
}
BENCHMARK(BM_StopPlan_Straight);
BENCHMARK(BM_StopPlan_PathSinusoid);
BENCHMARK(BM_StopPlan_PathWaypoints);
BENCHMARK(BM_StopSample_Path);

}  // namespace
}  // namespace cdpr

BENCHMARK_MAIN();
