// Proves the control path allocates nothing: malloc itself (not only
// operator new) is counted over whole closed-loop runs of every law on both
// plants, through the saturated transient of the paper scenario, and over
// the cycle's fault branches (NaN encoders, inconsistent lengths, bad dt,
// an infeasible force), each of which reports its fault.
//
// The counting allocator (tests/alloc_counter.hpp) replaces glibc's malloc
// family in this executable; under ASan/UBSan, which own malloc, it counts
// operator new instead, so the same tests run in both builds.
#include <gtest/gtest.h>

#include <array>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <vector>

#include "control/cycle.hpp"
#include "control/kinematics.hpp"
#include "loader/config.hpp"
#include "sim/runner.hpp"
#include "sim/scenario.hpp"

#include "alloc_counter.hpp"

namespace cdpr {
namespace {

using cdpr::testing::g_allocation_count;
using cdpr::testing::g_counting_allocations;

void begin(void*) {
  g_allocation_count = 0;
  g_counting_allocations = true;
}
void end(void*) { g_counting_allocations = false; }

TEST(NoAllocation, CounterSeesMallocAndNew) {
  // The guard must be able to fail: an allocation inside the window counts.
  begin(nullptr);
  void* p = std::malloc(16);
  auto* q = new int(3);
  end(nullptr);
  std::free(p);
  delete q;
  // Under the sanitizers only operator new is counted (alloc_counter.hpp).
  EXPECT_EQ(g_allocation_count.load(), cdpr::testing::kCountsMalloc ? 2 : 1);
}

class EveryLawEveryPlant : public ::testing::TestWithParam<std::tuple<ControllerKind, PlantKind>> {};

TEST_P(EveryLawEveryPlant, ClosedLoopRunAllocatesNothingInTheLoop) {
  RigConfig cfg;
  cfg.model = paper_rig();
  cfg.sim.sensors.quantise_encoders = true;
  cfg.sim.sensors.encoder_pll_bandwidth_rad_s = 1000.0;
  cfg.sim.sensors.measurement_delay_periods = 1;
  cfg.sim.sensors.command_delay_periods = 1;
  const Scenario sc = make_scenario("paper", cfg.model);  // saturated transient
  RunOptions opt;
  opt.controller = std::get<0>(GetParam());
  opt.plant = std::get<1>(GetParam());
  opt.duration_s = 3.0;
  opt.keep_log = true;
  opt.cycle.velocity_cutoff_hz = 50.0;
  opt.on_loop_begin = &begin;
  opt.on_loop_end = &end;
  const RunResult r = run_closed_loop(cfg.model, cfg.gains, cfg.sim, sc, opt);
  EXPECT_GT(r.metrics.tension_infeasible_cycles, 0) << "the run should pass through saturation";
  EXPECT_EQ(g_allocation_count.load(), 0);
}

TEST(NoAllocation, StoringTheTensionSamplesOfASubRatePeriodAllocatesNothingInTheLoop) {
  // 250 Hz: four sample instants per period, stored from t = 0.5 s.
  RigConfig cfg;
  cfg.model = paper_rig();
  const Scenario sc = make_scenario("paper", cfg.model);
  for (const PlantKind plant : {PlantKind::kIdeal, PlantKind::kWinch}) {
    RunOptions opt;
    opt.plant = plant;
    opt.rate_hz = 250.0;
    opt.duration_s = 2.0;
    opt.settle_s = 0.5;
    opt.on_loop_begin = &begin;
    opt.on_loop_end = &end;
    const RunResult r = run_closed_loop(cfg.model, cfg.gains, cfg.sim, sc, opt);
    EXPECT_EQ(r.metrics.tension_samples, 4 * r.metrics.steady_state_samples);
    EXPECT_GT(r.metrics.tension_samples, 1000);
    EXPECT_EQ(g_allocation_count.load(), 0) << plant_name(plant);
  }
}

INSTANTIATE_TEST_SUITE_P(All, EveryLawEveryPlant,
                         ::testing::Combine(::testing::Values(ControllerKind::kDoNftsmc, ControllerKind::kPaper,
                                                              ControllerKind::kFtsmc, ControllerKind::kNftsmc,
                                                              ControllerKind::kPd),
                                            ::testing::Values(PlantKind::kIdeal, PlantKind::kWinch)));

TEST(NoAllocation, CycleFaultBranchesReportTheirFaultsAndAllocateNothing) {
  const RigModel model = paper_rig();
  ControllerGains gains;
  auto ctrl = make_controller(ControllerKind::kDoNftsmc, model, gains);
  ControlCycle cycle(model, *ctrl, CycleSettings{});
  const Vec3 home(0, 0, 1);
  EncoderSample zero;
  cycle.home(zero, home);
  TrajectorySample ref;
  ref.p_WD_m = home;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  // The fault each branch k % 5 must report (branch 0, a clean period in
  // between, is not judged), and how often it did, counted inside the window
  // (a fixed array: counting allocates nothing).
  constexpr std::array<Fault, 5> kWant = {Fault::kNone, Fault::kNonFiniteInput, Fault::kFkInconsistent,
                                          Fault::kBadTimeStep, Fault::kTensionInfeasible};
  std::array<int, 5> reported{};
  constexpr int kRounds = 400;
  begin(nullptr);
  for (int k = 0; k < 5 * kRounds; ++k) {
    EncoderSample s = zero;
    double dt = 1e-3;
    TrajectorySample r = ref;
    switch (k % 5) {
      case 1: s.motor_turns(k % 4) = nan; break;                                      // non-finite encoder
      case 2: s.motor_turns(0) = 0.3 / metres_per_motor_turn(model.winch[0]); break;  // inconsistent lengths
      case 3: dt = 0.0; break;                                                        // bad time step
      case 4: r.a_WD_mps2 = Vec3(0, 0, -1e3); break;                                  // infeasible force
      default: break;
    }
    cycle.read(s);
    if (cycle.update(r, dt) == kWant[static_cast<std::size_t>(k % 5)]) ++reported[static_cast<std::size_t>(k % 5)];
  }
  end(nullptr);
  EXPECT_EQ(g_allocation_count.load(), 0);
  for (std::size_t b = 1; b < kWant.size(); ++b)
    EXPECT_EQ(reported[b], kRounds) << "branch " << b << ": " << fault_name(kWant[b]);
}

}  // namespace
}  // namespace cdpr
