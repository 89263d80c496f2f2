// The fault-injection campaign, in process (docs/safety.md): each fault of
// the safety table against the simulated rig over VirtualBus, asserting the
// documented reaction, the time to react, how far the grab moves while the
// firmware reacts, that it touches the floor only when landing (or, on a rig
// without brakes, after the bounded open-loop hold), and that the log has
// every period. Each test prints its row of the campaign table.
#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "app/sim_run.hpp"
#include "loader/config.hpp"
#include "rig_configs.hpp"

namespace cdpr {
namespace {

RigConfig rig(bool brakes) { return testing::rig_with_tuned_gains("paper", brakes); }

std::vector<SimLogRow> g_rows;
bool keep(void*, const SimLogRow& r) {
  g_rows.push_back(r);
  return true;
}

// CDPR_CAMPAIGN_DIR set: each case's true height, every 10 ms, into
// <dir>/<case>.csv for tools/plot_campaign.py (docs/safety.md).
void write_case_csv(const std::string& name, double fault_t_s) {
  const char* dir = std::getenv("CDPR_CAMPAIGN_DIR");
  if (dir == nullptr || *dir == '\0') return;
  std::string slug;
  for (const char ch : name) slug += std::isalnum(static_cast<unsigned char>(ch)) ? ch : '_';
  std::filesystem::create_directories(dir);
  const std::filesystem::path path = std::filesystem::path(dir) / (slug + ".csv");
  std::FILE* f = std::fopen(path.c_str(), "w");
  ASSERT_NE(f, nullptr) << path;
  std::fprintf(f, "# %s\n# detected_s=%.6f\nt_s,z_m,state\n", name.c_str(), fault_t_s);
  for (std::size_t i = 0; i < g_rows.size(); i += 10) {
    const SimLogRow& r = g_rows[i];
    std::fprintf(f, "%.4f,%.5f,%s\n", r.fw.fw_t_s, r.truth.p_WG_m[2],
                 std::string(firmware_state_name(static_cast<FirmwareState>(r.fw.state))).c_str());
  }
  std::fclose(f);
}

struct Case {
  std::string name;
  FirmwareSimResult r;
  double sag_m = 0.0;       // travel: largest distance from where the grab was at detection, before any landing
  double fault_t_s = -1.0;  // detection, since power-up
  double end_z_m = 0.0;     // where it ends
};

// Runs paper-smooth (or `scenario`) with the faults; the rig file the
// firmware is told can differ from the hardware's (`told`).
Case run_case(const std::string& name, const RigConfig& hardware, const RigFaults& rf,
              const FirmwareSideFaults& ff = {}, const RigConfig* told = nullptr, double duration_s = 8.0,
              const std::string& scenario = "paper-smooth", PlantKind plant = PlantKind::kIdeal,
              double rate_hz = 1000.0) {
  const RigConfig& fw_cfg = told != nullptr ? *told : hardware;
  const Scenario sc = make_scenario(scenario, fw_cfg.model);
  FirmwareSimOptions opt;
  opt.plant = plant;
  opt.firmware.rate_hz = rate_hz;
  opt.firmware.tracking_duration_s = duration_s;
  opt.settle_s = sc.settle_s;
  opt.faults = rf;
  opt.firmware_faults = ff;
  opt.rig_config = &hardware;
  opt.keep_log = false;
  opt.log_sink = &keep;
  opt.max_run_s = duration_s + 60.0;
  opt.after_end_s = 2.0;  // watch the grab after the drives are disarmed
  g_rows.clear();
  g_rows.reserve(static_cast<std::size_t>((duration_s + 60.0) * 1000.0));
  Case c;
  c.name = name;
  c.r = run_firmware_sim(fw_cfg, sc, opt);
  // Sag: from the detection to the end of the reaction before any landing.
  std::size_t i0 = g_rows.size();
  for (std::size_t i = 0; i < g_rows.size(); ++i) {
    if (g_rows[i].fw.fault != 0) {
      i0 = i;
      break;
    }
  }
  if (i0 < g_rows.size()) {
    c.fault_t_s = g_rows[i0].fw.fw_t_s;
    const auto& p0 = g_rows[i0].truth.p_WG_m;
    for (std::size_t i = i0; i < g_rows.size(); ++i) {
      const auto st = static_cast<FirmwareState>(g_rows[i].fw.state);
      if (st == FirmwareState::kLanding || st == FirmwareState::kStopped) break;
      if (st == FirmwareState::kFault && c.r.reaction == FaultReaction::kHoldOpenLoopThenDisarm) break;  // falls
      const auto& p = g_rows[i].truth.p_WG_m;
      c.sag_m = std::max(c.sag_m, std::hypot(p[0] - p0[0], p[1] - p0[1], p[2] - p0[2]));
    }
  }
  if (!g_rows.empty()) c.end_z_m = g_rows.back().truth.p_WG_m[2];
  write_case_csv(name, c.fault_t_s);
  std::printf("| %s | %s (drive %d, detail 0x%x) | %s | %.3f s | %.4g s | %.1f mm | %s | %.3f m |\n", name.c_str(),
              std::string(firmware_fault_name(c.r.fault)).c_str(), c.r.fault_drive, c.r.fault_detail,
              std::string(fault_reaction_name(c.r.reaction)).c_str(), c.fault_t_s, c.r.fault_reaction_s, 1e3 * c.sag_m,
              c.r.floor_hit ? "yes" : "no", c.end_z_m);
  return c;
}

void expect_complete_log(const Case& c) {
  ASSERT_EQ(g_rows.size(), c.r.counters.steps) << c.name;
  for (std::size_t i = 0; i < g_rows.size(); ++i) ASSERT_EQ(g_rows[i].fw.k, i) << c.name;
  EXPECT_EQ(c.r.log_rows_dropped, 0u);
}

// Fault time: a fault injected on the rig at `at_s` rig time (rig time ~
// firmware time here: both start together).
constexpr double kInject_s = 5.0;  // tracking (which begins at ~1.3 s) at speed
// Stated bounds (docs/safety.md): a stop along the path at fault_stop_decel
// (config/paper.yaml: 5 m/s^2) from the paper's peak 3.6 m/s covers at most
// 0.75 v^2 / a = 1.94 m of path (the distance from where it started is less
// in a bend); a grab braked at that speed swings by at most about 1 m.
constexpr double kStopTravelBound_m = 0.75 * 3.6 * 3.6 / 5.0 + 0.05;
constexpr double kBrakedSwingBound_m = 1.2;

TEST(FaultCampaign, NormalEndHoldsThenLandsAtTheLandingPoseAndStops) {
  const Case c = run_case("normal end (no fault)", rig(false), {});
  EXPECT_EQ(c.r.final_state, FirmwareState::kStopped);
  EXPECT_EQ(c.r.fault, FirmwareFault::kNone);
  EXPECT_FALSE(c.r.floor_hit);        // only touches down in LANDING
  EXPECT_NEAR(c.end_z_m, 0.0, 2e-3);  // on the floor below home
  expect_complete_log(c);
}

TEST(FaultCampaign, SilentDriveWithBrakesIsDetectedAsStaleAndDisarmsOntoTheBrakes) {
  RigFaults f;
  f.silent_axis = 2;
  f.silent_from_s = kInject_s;
  const Case c = run_case("silent drive, brakes", rig(true), f);
  EXPECT_EQ(c.r.final_state, FirmwareState::kFault);
  EXPECT_EQ(c.r.fault, FirmwareFault::kEncoderStale);
  EXPECT_EQ(c.r.fault_drive, 2);
  EXPECT_EQ(c.r.reaction, FaultReaction::kDisarmOnBrakes);
  EXPECT_LT(c.fault_t_s - kInject_s, 0.03);  // bridge (21 periods) + a period
  // Braked at speed (up to 3.5 m/s) the grab swings on the locked cables:
  // its excursion is bounded by its kinetic energy, and it stays well above the floor.
  EXPECT_LT(c.sag_m, kBrakedSwingBound_m);
  EXPECT_GT(c.r.min_z_m, 0.2);
  EXPECT_FALSE(c.r.floor_hit);
  EXPECT_GT(c.end_z_m, 0.3);  // hangs on the brakes
  expect_complete_log(c);
}

TEST(FaultCampaign, SilentDriveWithoutBrakesHoldsTheLastTensionsForTheBoundedTimeThenDisarms) {
  RigFaults f;
  f.silent_axis = 2;
  f.silent_from_s = kInject_s;
  const RigConfig hw = rig(false);
  const Case c = run_case("silent drive, no brakes", hw, f);
  EXPECT_EQ(c.r.fault, FirmwareFault::kEncoderStale);
  EXPECT_EQ(c.r.reaction, FaultReaction::kHoldOpenLoopThenDisarm);
  EXPECT_NEAR(c.r.fault_reaction_s, hw.safety.open_loop_hold_s, 2e-3);
  EXPECT_EQ(c.r.final_state, FirmwareState::kFault);
  // Without brakes and without trustworthy feedback the grab comes down once
  // the drives are disarmed: the documented cost of a rig without brakes.
  EXPECT_TRUE(c.r.floor_hit);
  EXPECT_NEAR(c.end_z_m, 0.0, 5e-3);
  expect_complete_log(c);
}

// At 100 Hz the encoder bridge lasts 210 ms; while the grab moves, the
// bridged prediction drifts, and the geometric rules used to fire first,
// naming another drive (slack_cable) or none (fk_residual). They wait for
// the bridge now, so the silent drive is the one named.
TEST(FaultCampaign, SilentDriveAt100HzWhileMovingIsNamedAsStaleNotAsAnotherCablesSlack) {
  RigFaults f;
  f.silent_axis = 2;
  f.silent_from_s = kInject_s;
  const RigConfig hw = rig(true);
  const Case c =
      run_case("silent drive at 100 Hz, moving", hw, f, {}, nullptr, 8.0, "paper-smooth", PlantKind::kIdeal, 100.0);
  EXPECT_EQ(c.r.fault, FirmwareFault::kEncoderStale) << firmware_fault_name(c.r.fault);
  EXPECT_EQ(c.r.fault_drive, 2);
  EXPECT_EQ(c.r.reaction, FaultReaction::kDisarmOnBrakes);
  EXPECT_LT(c.fault_t_s - kInject_s, (hw.safety.encoder_bridge_cycles + 2) * 0.01 + 1e-6);
  EXPECT_LT(c.sag_m, kBrakedSwingBound_m);
  EXPECT_GT(c.r.min_z_m, 0.2);
  EXPECT_FALSE(c.r.floor_hit);
  expect_complete_log(c);
}

TEST(FaultCampaign, AxisErrorNamesTheDriveAndItsBitsAndDisarmsOntoTheBrakes) {
  RigFaults f;
  f.error_axis = 1;
  f.error_at_s = kInject_s;
  const Case c = run_case("axis error (DRV fault)", rig(true), f);
  EXPECT_EQ(c.r.fault, FirmwareFault::kDriveError);
  EXPECT_EQ(c.r.fault_drive, 1);
  EXPECT_EQ(c.r.fault_detail, f.error_code);
  EXPECT_EQ(c.r.reaction, FaultReaction::kDisarmOnBrakes);
  EXPECT_LT(c.fault_t_s - kInject_s, 0.15);  // the next heartbeat (every 100 ms) carries the bits
  EXPECT_FALSE(c.r.floor_hit);
  EXPECT_GT(c.end_z_m, 0.3);
  EXPECT_LT(c.sag_m, kBrakedSwingBound_m);
  EXPECT_GT(c.r.min_z_m, 0.2);
  expect_complete_log(c);
}

TEST(FaultCampaign, FrozenEncoderIsCaughtByTheFkResidualWhileMoving) {
  RigFaults f;
  f.frozen_encoder_axis = 0;
  f.frozen_encoder_at_s = kInject_s;
  const Case c = run_case("frozen encoder", rig(true), f);
  EXPECT_TRUE(c.r.fault == FirmwareFault::kFkResidual || c.r.fault == FirmwareFault::kSlackCable)
      << firmware_fault_name(c.r.fault);
  EXPECT_EQ(c.r.reaction, FaultReaction::kDisarmOnBrakes);
  EXPECT_LT(c.fault_t_s - kInject_s, 0.3);
  EXPECT_FALSE(c.r.floor_hit);
  EXPECT_LT(c.sag_m, kBrakedSwingBound_m);
  EXPECT_GT(c.r.min_z_m, 0.2);
  expect_complete_log(c);
}

TEST(FaultCampaign, ARopeSlippingOnItsDrumAtSpeedIsCaughtByTheLengthsDisagreeing) {
  RigFaults f;
  f.slip_axis = 3;
  f.slip_at_s = kInject_s;
  f.slip_m = 0.03;
  const RigConfig hw = rig(true);
  const Case c = run_case("rope slips 30 mm on its drum", hw, f, {}, nullptr, 8.0, "paper-smooth", PlantKind::kWinch);
  // Four lengths for three coordinates leave one residual: it says that the
  // lengths disagree, not which cable is wrong. Moving at speed, another
  // cable let out at its floor tension meets the slack rule first (both are
  // untrusted feedback: the same reaction), as with the frozen encoder.
  EXPECT_TRUE(c.r.fault == FirmwareFault::kFkResidual || c.r.fault == FirmwareFault::kSlackCable)
      << firmware_fault_name(c.r.fault);
  EXPECT_EQ(c.r.reaction, FaultReaction::kDisarmOnBrakes);
  EXPECT_GE(c.fault_t_s, kInject_s);
  EXPECT_LT(c.fault_t_s - kInject_s, hw.safety.fk_residual_s + 0.15);  // the drum winds the slip in over ~0.1 s
  EXPECT_LT(c.sag_m, kBrakedSwingBound_m);
  EXPECT_GT(c.r.min_z_m, 0.2);
  EXPECT_FALSE(c.r.floor_hit);
  expect_complete_log(c);
}

TEST(FaultCampaign, ShortBusOffIsBridgedAndTheRunEndsNormally) {
  FirmwareSideFaults ff;
  ff.bus = 1;
  ff.bus_state = BusState::kBusOff;
  ff.bus_from_s = kInject_s;
  ff.bus_until_s = kInject_s + 0.01;  // restart-ms = 10
  const Case c = run_case("bus-off 10 ms, recovers", rig(true), {}, ff);
  EXPECT_EQ(c.r.final_state, FirmwareState::kStopped) << firmware_fault_name(c.r.fault);
  expect_complete_log(c);
}

TEST(FaultCampaign, LastingBusOffIsAFaultAndDisarmsOntoTheBrakes) {
  FirmwareSideFaults ff;
  ff.bus = 1;
  ff.bus_state = BusState::kBusOff;
  ff.bus_from_s = kInject_s;
  const Case c = run_case("bus-off, lasting", rig(true), {}, ff);
  EXPECT_TRUE(c.r.fault == FirmwareFault::kBusOff || c.r.fault == FirmwareFault::kEncoderStale)
      << firmware_fault_name(c.r.fault);
  EXPECT_EQ(c.r.reaction, FaultReaction::kDisarmOnBrakes);
  EXPECT_LT(c.fault_t_s - kInject_s, 0.03);
  EXPECT_FALSE(c.r.floor_hit);
  EXPECT_LT(c.sag_m, kBrakedSwingBound_m);
  EXPECT_GT(c.r.min_z_m, 0.2);
  expect_complete_log(c);
}

TEST(FaultCampaign, LongErrorPassiveIsAFault) {
  FirmwareSideFaults ff;
  ff.bus = 0;
  ff.bus_state = BusState::kErrorPassive;
  ff.bus_from_s = kInject_s;
  const RigConfig hw = rig(true);
  const Case c = run_case("error-passive, lasting", hw, {}, ff);
  EXPECT_EQ(c.r.fault, FirmwareFault::kBusErrors);
  EXPECT_EQ(c.r.fault_detail, 0u);  // bus index
  EXPECT_NEAR(c.fault_t_s - kInject_s, hw.safety.error_passive_max_s, 3e-3);
  EXPECT_LT(c.sag_m, kBrakedSwingBound_m);
  EXPECT_GT(c.r.min_z_m, 0.2);
  expect_complete_log(c);
}

TEST(FaultCampaign, OverrunsInARowAreAFaultThatLandsTheGrab) {
  FirmwareSideFaults ff;
  ff.overrun_from_s = kInject_s;
  ff.overrun_until_s = kInject_s + 0.1;
  const Case c = run_case("20 overruns in a row", rig(false), {}, ff);
  EXPECT_EQ(c.r.fault, FirmwareFault::kOverruns);
  EXPECT_EQ(c.r.reaction, FaultReaction::kLand);
  EXPECT_NEAR(c.fault_t_s - kInject_s, 0.02, 2e-3);
  EXPECT_EQ(c.r.final_state, FirmwareState::kFault);
  EXPECT_FALSE(c.r.floor_hit);  // landed, not dropped
  EXPECT_NEAR(c.end_z_m, 0.0, 2e-3);
  EXPECT_LT(c.sag_m, kStopTravelBound_m);
  expect_complete_log(c);
}

// One late wake-up (the loop preempted): the drives run on through it on
// their last setpoints, their frames queue up, and their watchdogs
// (can.watchdog_timeout_s, 50 ms) decide what a stall costs.
TEST(FaultCampaign, ALoopStallShorterThanTheDrivesWatchdogIsRiddenThrough) {
  FirmwareSideFaults ff;
  ff.stall_at_s = kInject_s;
  ff.stall_s = 0.03;
  const Case c = run_case("30 ms loop stall", rig(false), {}, ff);
  double error_m = 0.0;  // the true position against the reference, over the 0.5 s from the stall
  for (const SimLogRow& r : g_rows) {
    if (r.fw.fw_t_s < kInject_s || r.fw.fw_t_s > kInject_s + 0.5) continue;
    const auto& p = r.truth.p_WG_m;
    const auto& d = r.fw.p_WD_m;
    error_m = std::max(error_m, std::hypot(p[0] - d[0], p[1] - d[1], p[2] - d[2]));
  }
  std::printf("  largest tracking error in the 0.5 s from the stall %.1f mm\n", 1e3 * error_m);
  EXPECT_EQ(c.r.fault, FirmwareFault::kNone) << firmware_fault_name(c.r.fault);
  EXPECT_EQ(c.r.final_state, FirmwareState::kStopped);
  EXPECT_GE(c.r.timing.overruns, 30);
  EXPECT_LT(error_m, 0.05);  // 30 ms on the last setpoints, then the law catches up
  EXPECT_FALSE(c.r.floor_hit);
  expect_complete_log(c);
}

TEST(FaultCampaign, ALoopStallLongerThanTheWatchdogIdlesTheDrivesAndTheBrakesHold) {
  FirmwareSideFaults ff;
  ff.stall_at_s = kInject_s;
  ff.stall_s = 0.1;
  const Case c = run_case("100 ms loop stall, brakes", rig(true), {}, ff);
  // The first heartbeat read after the stall says IDLE with the watchdog's bit.
  EXPECT_TRUE(c.r.fault == FirmwareFault::kDriveError || c.r.fault == FirmwareFault::kDriveLeftClosedLoop)
      << firmware_fault_name(c.r.fault);
  EXPECT_EQ(c.r.reaction, FaultReaction::kDisarmOnBrakes);
  EXPECT_LT(c.fault_t_s - kInject_s, 0.1 + 0.1 + 2e-3);  // the stall, then at most a heartbeat period
  EXPECT_LT(c.sag_m, kBrakedSwingBound_m);
  EXPECT_GT(c.r.min_z_m, 0.2);
  EXPECT_FALSE(c.r.floor_hit);
  EXPECT_GT(c.end_z_m, 0.3);
  expect_complete_log(c);
}

TEST(FaultCampaign, ALoopStallLongerThanTheWatchdogDropsAGrabWithoutBrakes) {
  FirmwareSideFaults ff;
  ff.stall_at_s = kInject_s;
  ff.stall_s = 0.1;
  const Case c = run_case("100 ms loop stall, no brakes", rig(false), {}, ff);
  EXPECT_TRUE(c.r.fault == FirmwareFault::kDriveError || c.r.fault == FirmwareFault::kDriveLeftClosedLoop)
      << firmware_fault_name(c.r.fault);
  // The drives idled themselves: nothing holds the grab, whatever the
  // firmware commands on waking. The watchdog is the rig's tolerance of a
  // stalled controller; without brakes it is also how long the grab is held.
  EXPECT_TRUE(c.r.floor_hit);
  EXPECT_NEAR(c.end_z_m, 0.0, 5e-3);
  expect_complete_log(c);
}

TEST(FaultCampaign, LeavingTheWorkspaceIsAFaultThatLandsTheGrab) {
  const RigConfig hw = rig(false);
  RigConfig told = hw;
  told.model.workspace_max_m.x() = 2.0;  // paper-smooth goes to x = 3
  const Case c = run_case("estimate leaves the workspace", hw, {}, {}, &told);
  EXPECT_EQ(c.r.fault, FirmwareFault::kWorkspace);
  EXPECT_EQ(c.r.reaction, FaultReaction::kLand);
  EXPECT_FALSE(c.r.floor_hit);
  EXPECT_NEAR(c.end_z_m, 0.0, 2e-3);
  EXPECT_LT(c.sag_m, kStopTravelBound_m);
  expect_complete_log(c);
}

TEST(FaultCampaign, OverSpeedIsAFaultThatLandsTheGrab) {
  const RigConfig hw = rig(false);
  RigConfig told = hw;
  told.model.max_speed_mps = 2.0;  // the sinusoid peaks at 3.5 m/s
  const Case c = run_case("estimated speed over the limit", hw, {}, {}, &told);
  EXPECT_EQ(c.r.fault, FirmwareFault::kSpeedLimit);
  EXPECT_EQ(c.r.reaction, FaultReaction::kLand);
  EXPECT_FALSE(c.r.floor_hit);
  EXPECT_NEAR(c.end_z_m, 0.0, 2e-3);
  EXPECT_LT(c.sag_m, kStopTravelBound_m);
  expect_complete_log(c);
}

TEST(FaultCampaign, InfeasibleTensionsForTooLongAreAFaultThatLandsTheGrab) {
  const RigConfig hw = rig(false);
  RigConfig told = hw;
  told.model.tension_max_N = 6.0;  // paper-smooth needs up to 7.4 N
  const Case c = run_case("tensions infeasible too long", hw, {}, {}, &told);
  EXPECT_EQ(c.r.fault, FirmwareFault::kTensionInfeasible);
  EXPECT_EQ(c.r.reaction, FaultReaction::kLand);
  EXPECT_FALSE(c.r.floor_hit);
  EXPECT_LT(c.sag_m, kStopTravelBound_m);
  expect_complete_log(c);
}

TEST(FaultCampaign, WrongDirectionWhilePretensioningSetsTheGrabBackDown) {
  const RigConfig hw = rig(false);
  RigConfig told = hw;
  told.model.winch[2].direction = -hw.model.winch[2].direction;
  const Case c = run_case("wrong direction sign (pretension)", hw, {}, {}, &told);
  EXPECT_EQ(c.r.fault, FirmwareFault::kDirectionCheck);
  EXPECT_EQ(c.r.reaction, FaultReaction::kSetDown);
  EXPECT_EQ(c.r.final_state, FirmwareState::kFault);
  EXPECT_FALSE(c.r.floor_hit);
  expect_complete_log(c);
}

// A wall the firmware does not know of at x = 2.5 m (paper-smooth swings to
// x = 3 m at up to 3.5 m/s): the grab stops against it, the drum of cable 1
// (A1, on the -x side), let out at its floor tension, runs on with its
// inertia and pays out slack. Only the winch plant (elastic cables on drums
// with inertia) can produce a slack cable; the ideal plant's cables are rigid.
TEST(FaultCampaign, RunningIntoAnUnknownWallSlacksACableWhichIsCaughtAndDisarmsOntoTheBrakes) {
  constexpr double kWall_m = 2.5;
  RigFaults f;
  f.obstacle.enabled = true;
  f.obstacle.normal = Vec3(-1.0, 0.0, 0.0);  // solid at x > kWall_m
  f.obstacle.z_m = -kWall_m;
  const RigConfig hw = rig(true);
  const Case c = run_case("unknown wall: slack cable", hw, f, {}, nullptr, 8.0, "paper-smooth", PlantKind::kWinch);
  double contact_s = -1.0;
  for (const SimLogRow& r : g_rows) {
    if (r.truth.p_WG_m[0] > kWall_m) {
      contact_s = r.fw.fw_t_s;
      break;
    }
  }
  ASSERT_GT(contact_s, 0.0);
  std::printf("  contact at %.3f s, detected %.0f ms later\n", contact_s, 1e3 * (c.fault_t_s - contact_s));
  EXPECT_EQ(c.r.fault, FirmwareFault::kSlackCable) << firmware_fault_name(c.r.fault);
  EXPECT_EQ(c.r.fault_drive, 0);
  EXPECT_EQ(c.r.reaction, FaultReaction::kDisarmOnBrakes);
  EXPECT_GE(c.fault_t_s, contact_s);
  EXPECT_LT(c.fault_t_s - contact_s, 0.1);  // slack_s (50 ms) once the residual is over the home tolerance
  EXPECT_LT(c.sag_m, kBrakedSwingBound_m);
  EXPECT_GT(c.r.min_z_m, 0.2);
  EXPECT_FALSE(c.r.floor_hit);
  expect_complete_log(c);
}

}  // namespace
}  // namespace cdpr
