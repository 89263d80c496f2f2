// The firmware's per-period CSV log as winchctl --sim writes it: its time
// columns are numbers in every row from TRACKING on.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>  // getpid

#include "app/sim_run.hpp"
#include "rig_configs.hpp"

namespace cdpr {
namespace {

bool write_row(void* file, const SimLogRow& row) {
  write_sim_log_row(static_cast<std::FILE*>(file), row);
  std::fputc('\n', static_cast<std::FILE*>(file));
  return true;
}

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  for (std::string cell; std::getline(ss, cell, ',');) out.push_back(cell);
  return out;
}

struct LoggedRun {
  FirmwareSimResult result;
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
};

// The paper scenario of the quick start (the grab on the floor, the
// reference 1.7 m away), through the CSV writer into a file and back.
LoggedRun run_paper_logged(ControllerKind law, double duration_s) {
  const RigConfig cfg = testing::rig_with_tuned_gains("paper");
  const Scenario sc = make_scenario("paper", cfg.model);
  const std::filesystem::path path =
      std::filesystem::temp_directory_path() / ("cdpr_test_firmware_log_" + std::to_string(::getpid()) + ".csv");
  std::FILE* f = std::fopen(path.c_str(), "w");
  EXPECT_NE(f, nullptr);
  std::fprintf(f, "%s\n", sim_log_header());
  FirmwareSimOptions opt;
  opt.firmware.controller = law;
  opt.firmware.tracking_duration_s = duration_s;
  opt.settle_s = sc.settle_s;
  opt.keep_log = false;
  opt.max_run_s = duration_s + 20.0;
  opt.log_sink = &write_row;
  opt.log_context = f;
  LoggedRun run{run_firmware_sim(cfg, sc, opt), {}, {}};
  std::fclose(f);
  std::ifstream in(path);
  std::string line;
  std::getline(in, line);
  run.header = split(line);
  while (std::getline(in, line)) run.rows.push_back(split(line));
  std::filesystem::remove(path);
  return run;
}

std::size_t column(const LoggedRun& run, const std::string& name) {
  for (std::size_t i = 0; i < run.header.size(); ++i)
    if (run.header[i] == name) return i;
  ADD_FAILURE() << "no column " << name;
  return 0;
}

// t_s is NaN before the first TRACKING row (no trajectory time yet) and a
// number in every row from it on; mono_s and fw_t_s are numbers everywhere.
void expect_times_are_numbers_from_tracking_on(const LoggedRun& run) {
  ASSERT_FALSE(run.rows.empty());
  const std::size_t state = column(run, "state"), t = column(run, "t_s"), mono = column(run, "mono_s"),
                    fw_t = column(run, "fw_t_s");
  bool tracked = false;
  std::size_t tracking_rows = 0;
  for (std::size_t r = 0; r < run.rows.size(); ++r) {
    const std::vector<std::string>& row = run.rows[r];
    ASSERT_EQ(row.size(), run.header.size()) << "row " << r;
    const bool tracking = row[state] == "TRACKING";
    tracking_rows += tracking ? 1 : 0;
    tracked = tracked || tracking;
    EXPECT_TRUE(std::isfinite(std::stod(row[mono]))) << "row " << r << " mono_s " << row[mono];
    EXPECT_TRUE(std::isfinite(std::stod(row[fw_t]))) << "row " << r << " fw_t_s " << row[fw_t];
    if (tracked)
      EXPECT_TRUE(std::isfinite(std::stod(row[t]))) << "row " << r << " (" << row[state] << ") t_s " << row[t];
    else
      EXPECT_TRUE(std::isnan(std::stod(row[t]))) << "row " << r << " (" << row[state] << ") t_s " << row[t];
  }
  EXPECT_GT(tracking_rows, 0u);
}

TEST(FirmwareLog, NoRowFromTrackingOnHasANanTimeAndTheFirstTrackingRowIsTrajectoryTimeZero) {
  const LoggedRun run = run_paper_logged(ControllerKind::kDoNftsmc, 1.0);
  EXPECT_EQ(run.result.final_state, FirmwareState::kStopped) << firmware_fault_name(run.result.fault);
  expect_times_are_numbers_from_tracking_on(run);
  // The period that enters TRACKING: trajectory time 0 and the reference
  // there, (1, 1, 1) m in the paper scenario, not the pretension's zeros.
  const std::size_t state = column(run, "state"), t = column(run, "t_s"), xd = column(run, "xd_m");
  for (const std::vector<std::string>& row : run.rows) {
    if (row[state] != "TRACKING") continue;
    EXPECT_EQ(std::stod(row[t]), 0.0);
    for (std::size_t a = 0; a < 3; ++a) EXPECT_NEAR(std::stod(row[xd + a]), 1.0, 1e-9) << "axis " << a;
    break;
  }
}

TEST(FirmwareLog, NoRowFromTrackingOnHasANanTimeWhenTheRunEndsOnAFault) {
  // FTSMC on the paper scenario asks for infeasible tensions longer than
  // infeasible_max_s: tension_infeasible, a fault landing.
  const LoggedRun run = run_paper_logged(ControllerKind::kFtsmc, 1.0);
  EXPECT_EQ(run.result.fault, FirmwareFault::kTensionInfeasible) << firmware_fault_name(run.result.fault);
  expect_times_are_numbers_from_tracking_on(run);
}

}  // namespace
}  // namespace cdpr
