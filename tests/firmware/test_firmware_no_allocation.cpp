// The firmware's loop (and the simulated rig and VirtualBus behind it)
// allocates nothing after start: malloc is counted over whole runs from
// BOOT to STOPPED, and through a fault.
#include <gtest/gtest.h>

#include <filesystem>
#include <memory>

#include "app/sim_run.hpp"
#include "firmware/telemetry_log.hpp"
#include "loader/config.hpp"
// Last: it replaces malloc, whose declarations the headers above bring in.
#include "alloc_counter.hpp"

namespace cdpr {
namespace {

void begin(void* w) { static_cast<cdpr::testing::AllocationWindow*>(w)->start(); }
void end(void* w) { (void)static_cast<cdpr::testing::AllocationWindow*>(w)->stop(); }

bool push_row(void* log, const SimLogRow& row) { return static_cast<TelemetryLog<SimLogRow>*>(log)->push_wait(row); }

long allocations_in_loop(PlantKind plant, const RigFaults& faults, TelemetryLog<SimLogRow>* log = nullptr,
                         const FirmwareSideFaults& firmware_faults = {}) {
  RigConfig cfg = load_rig_config(std::filesystem::path(CDPR_SOURCE_DIR) / "config/paper.yaml");
  const Scenario sc = make_scenario("paper-smooth", cfg.model);
  cdpr::testing::AllocationWindow window;
  (void)window.stop();
  FirmwareSimOptions opt;
  opt.plant = plant;
  opt.faults = faults;
  opt.firmware_faults = firmware_faults;
  opt.firmware.tracking_duration_s = 3.0;
  opt.keep_log = true;
  opt.on_loop_begin = &begin;
  opt.on_loop_end = &end;
  opt.hook_context = &window;
  if (log != nullptr) {
    opt.log_sink = &push_row;
    opt.log_context = log;
  }
  const FirmwareSimResult r = run_firmware_sim(cfg, sc, opt);
  EXPECT_TRUE(r.final_state == FirmwareState::kStopped || r.final_state == FirmwareState::kFault);
  return cdpr::testing::g_allocation_count.load();
}

TEST(FirmwareLoop, AllocatesNothingFromBootToStoppedOnBothPlants) {
  EXPECT_EQ(allocations_in_loop(PlantKind::kIdeal, {}), 0);
  EXPECT_EQ(allocations_in_loop(PlantKind::kWinch, {}), 0);
}

TEST(FirmwareLoop, AllocatesNothingWhileTheTelemetryLogWritesEveryPeriod) {
  // The ring push in the loop and the writer thread's formatting both count
  // (the counter sees every thread).
  const std::filesystem::path path = std::filesystem::temp_directory_path() / "cdpr_no_alloc_log.csv";
  auto log = std::make_unique<TelemetryLog<SimLogRow>>(path, sim_log_header(), &write_sim_log_row, 1u << 12);
  EXPECT_EQ(allocations_in_loop(PlantKind::kIdeal, {}, log.get()), 0);
  const TelemetryLogStats st = log->close();
  EXPECT_GT(st.rows_written, 3000u);
  EXPECT_EQ(st.rows_dropped, 0u);
  std::filesystem::remove(path);
}

TEST(FirmwareLoop, AllocatesNothingThroughAFault) {
  RigFaults f;
  f.error_axis = 3;
  f.error_at_s = 2.5;
  EXPECT_EQ(allocations_in_loop(PlantKind::kIdeal, f), 0);
}

TEST(FirmwareLoop, AllocatesNothingThroughATrustedFaultsStopAlongThePathAndItsLanding) {
  // 20 overruns in a row while tracking at speed: FAULT_HOLD plans a PathStop
  // (it samples the trajectory ahead), then LANDING and the unload.
  FirmwareSideFaults ff;
  ff.overrun_from_s = 2.5;
  ff.overrun_until_s = 2.6;
  EXPECT_EQ(allocations_in_loop(PlantKind::kIdeal, {}, nullptr, ff), 0);
}

}  // namespace
}  // namespace cdpr
