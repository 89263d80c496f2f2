// Replay (firmware/replay.hpp): a `winchctl --sim`-like run recorded with
// the candump recorder, replayed, gives the firmware's own estimates; the
// file reader names the line of a malformed log; interfaces map onto the
// config's buses; torques become tensions; a fixed evaluation rate.
#include "firmware/replay.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "app/sim_run.hpp"
#include "firmware/bus_recorder.hpp"
#include "hal/candump.hpp"
#include "hal/odrive_can.hpp"
#include "loader/config.hpp"
#include "rig_configs.hpp"

namespace cdpr {
namespace {

RigConfig paper_config() { return testing::rig_with_tuned_gains("paper"); }

std::filesystem::path temp_path(const std::string& name) {
  return std::filesystem::temp_directory_path() / ("cdpr_replay_" + name);
}

// ---------------------------------------------------- recorded firmware run

struct Recording {
  const RigConfig* config = nullptr;
  CandumpRecorder* recorder = nullptr;
  std::vector<FirmwareLogRow> rows;
};

CanBus* wrap_bus(void* ctx, std::size_t b, CanBus& bus, const Clock& clock) {
  auto* rec = static_cast<Recording*>(ctx);
  return &rec->recorder->wrap(bus, clock, rec->config->can.buses[b].name);  // "A", "B": as winchctl --sim names them
}

bool keep_row(void* ctx, const SimLogRow& row) {
  static_cast<Recording*>(ctx)->rows.push_back(row.fw);
  return true;
}

double distance(const std::array<double, 3>& a, const Vec3& b) {
  return std::sqrt((a[0] - b.x()) * (a[0] - b.x()) + (a[1] - b.y()) * (a[1] - b.y()) + (a[2] - b.z()) * (a[2] - b.z()));
}

TEST(Replay, RecordedSimRunReplaysToTheFirmwaresOwnEstimatesDuringTracking) {
  const RigConfig cfg = paper_config();
  const Scenario sc = make_scenario("paper-smooth", cfg.model);
  const std::filesystem::path log = temp_path("sim_run.log");
  Recording rec;
  rec.config = &cfg;
  rec.rows.reserve(10000);
  FirmwareSimResult r;
  TelemetryLogStats recorded;
  {
    CandumpRecorder recorder(log, /*wait_when_full=*/true);  // virtual clock: wait, never drop
    rec.recorder = &recorder;
    FirmwareSimOptions opt;
    opt.firmware.tracking_duration_s = 3.0;
    opt.keep_log = false;
    opt.log_sink = &keep_row;
    opt.log_context = &rec;
    opt.wrap_bus = &wrap_bus;
    opt.wrap_context = &rec;
    r = run_firmware_sim(cfg, sc, opt);
    recorded = recorder.close();
  }
  ASSERT_EQ(r.final_state, FirmwareState::kStopped) << firmware_fault_name(r.fault);
  EXPECT_EQ(recorded.rows_dropped, 0u);
  EXPECT_FALSE(recorded.write_failed);
  // Every frame the firmware sent and received is in the file.
  std::uint64_t tx = 0, rx = 0;
  for (const BusReport& b : r.buses) {
    tx += b.firmware_side.tx_frames;
    rx += b.firmware_side.rx_frames;
  }
  EXPECT_EQ(rx, r.counters.frames_rx);
  // VirtualBus counts a frame sent when it wins the wire: the last period's
  // frames (4 torques, 4 idle requests) were queued but still waiting.
  EXPECT_GE(recorded.rows_written, tx + rx);
  EXPECT_LE(recorded.rows_written, tx + rx + 8u);

  std::vector<ReplayRow> rows;
  rows.reserve(10000);
  ReplayOptions ro;
  ro.controller = ControllerKind::kDoNftsmc;
  const ReplaySummary s = replay_candump(cfg.firmware(), log, ro, [&rows](const ReplayRow& x) { rows.push_back(x); });
  EXPECT_EQ(s.mapping, "by name");
  EXPECT_EQ(s.bus_interfaces, (std::vector<std::string>{"A", "B"}));
  EXPECT_EQ(s.frames, recorded.rows_written);
  EXPECT_EQ(s.frames_used, rx);  // every heartbeat and estimate the firmware received
  EXPECT_EQ(s.frames_commands, recorded.rows_written - rx);
  EXPECT_EQ(s.frames_rejected, 0u);
  EXPECT_EQ(s.frames_unclaimed, 0u);
  EXPECT_GT(s.frames_torque, 4u * 3000u);
  ASSERT_TRUE(s.homed);
  ASSERT_EQ(rows.size(), s.evaluations);

  // Each firmware period during TRACKING against the replay's last
  // evaluation before it: the same encoder samples, so the same lengths and
  // FK position; the same velocity; the observer, started earlier in the
  // replay, agrees once its start has decayed (m / rho = 47 ms).
  std::size_t compared = 0, compared_dhat = 0;
  double max_fk_m = 0.0, max_v_mps = 0.0, max_dhat_N = 0.0, max_T_N = 0.0;
  const FirmwareLogRow* prev = nullptr;
  for (const FirmwareLogRow& fw : rec.rows) {
    if (fw.state == static_cast<std::uint8_t>(FirmwareState::kTracking)) {
      const auto it =
          std::upper_bound(rows.begin(), rows.end(), fw.mono_s, [](double t, const ReplayRow& x) { return t < x.t_s; });
      ASSERT_NE(it, rows.begin());
      const ReplayRow& rp = *(it - 1);
      EXPECT_GT(rp.t_s, fw.mono_s - 1e-3);  // evaluated within this period
      max_fk_m = std::max(max_fk_m, distance(fw.p_WG_est_m, rp.p_WG_est_m));
      max_v_mps = std::max(max_v_mps, distance(fw.v_WG_est_mps, rp.v_WG_est_mps));
      for (int i = 0; i < 4; ++i) EXPECT_NEAR(rp.length_m(i), fw.length_m[static_cast<std::size_t>(i)], 1e-12);
      if (fw.t_s >= 1.0) {
        max_dhat_N = std::max(max_dhat_N, distance(fw.d_hat_N, rp.d_hat_N));
        ++compared_dhat;
      }
      // The tensions acting at this evaluation: the firmware's previous command
      // (a row's tensions are the law's once it has a trajectory time; the
      // row of the period that enters TRACKING still holds the pretension).
      if (prev != nullptr && prev->t_s >= 0.0)
        for (int i = 0; i < 4; ++i)
          max_T_N =
              std::max(max_T_N, std::fabs(rp.tension_cmd_N(i) - prev->tension_cmd_N[static_cast<std::size_t>(i)]));
      ++compared;
    }
    prev = &fw;
  }
  EXPECT_GT(compared, 2900u);
  EXPECT_GT(compared_dhat, 1900u);
  EXPECT_LE(max_fk_m, 1e-12);
  EXPECT_LE(max_v_mps, 1e-12);
  EXPECT_LE(max_dhat_N, 1e-6);
  EXPECT_LE(max_T_N, 1e-5);  // float32 torques on the wire
  std::filesystem::remove(log);
}

// ------------------------------------------------------------ synthetic logs

// A rig at rest at home: every period each drive's estimate (turns 0), a
// heartbeat from each drive at the start, and optional torques.
struct Synth {
  std::ofstream out;
  explicit Synth(const std::filesystem::path& p) : out(p) {}
  void line(std::int64_t t_ns, const std::string& iface, const CanFrame& f) {
    out << format_candump_line(t_ns, iface, f) << "\n";
  }
};

void write_rest_log(const std::filesystem::path& p, const std::string& bus_a, const std::string& bus_b, int periods,
                    bool b_first = false) {
  Synth s(p);
  std::int64_t t = 1'000'000'000;
  for (int k = 0; k < periods; ++k, t += 1'000'000) {
    for (int side = 0; side < 2; ++side) {
      const bool a = (side == 0) != b_first;
      const std::string& iface = a ? bus_a : bus_b;
      const std::uint8_t n0 = a ? 0 : 2;
      for (std::uint8_t n = n0; n < n0 + 2; ++n) {
        if (k == 0) s.line(t, iface, odrive::encode(n, odrive::Heartbeat{0, odrive::AxisState::kIdle, 0, true}));
        s.line(t + 135'000 * (n - n0 + 1), iface, odrive::encode(n, odrive::EncoderEstimates{0.0f, 0.0f}));
      }
    }
  }
}

TEST(Replay, MalformedLineIsRefusedNamingTheFileAndTheLine) {
  const std::filesystem::path p = temp_path("bad.log");
  {
    std::ofstream out(p);
    out << "(0000000001.000000) A 009#0000000000000000\n"
        << "# a comment line\n"
        << "\n"
        << "(0000000001.000135) A 029#00000000000000\n";   // 7 bytes: fine for the format, not for the drive
    out << "(0000000001.000270) A 049#000000000000000\n";  // odd number of digits
  }
  try {
    (void)replay_candump(paper_config().firmware(), p, ReplayOptions{}, {});
    FAIL() << "a malformed line was accepted";
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(p.string() + ":5: frame: odd number of hex digits"), std::string::npos) << what;
  }
  std::filesystem::remove(p);
}

TEST(Replay, InterfacesMapByExplicitListByBusNameOrFirstAppearance) {
  const RigConfig cfg = paper_config();
  const std::filesystem::path p = temp_path("map.log");
  auto run = [&](const ReplayOptions& o) { return replay_candump(cfg.firmware(), p, o, {}); };

  write_rest_log(p, "A", "B", 20, /*b_first=*/true);  // bus B's frames come first
  ReplaySummary s = run({});
  EXPECT_EQ(s.mapping, "by name");
  EXPECT_EQ(s.bus_interfaces, (std::vector<std::string>{"A", "B"}));
  EXPECT_TRUE(s.homed);
  EXPECT_EQ(s.evaluations, 20u);
  EXPECT_NEAR(s.last.p_WG_est_m.z(), cfg.model.p_WHome.z(), 1e-9);  // at rest at home

  write_rest_log(p, "can7", "can9", 20);
  s = run({});
  EXPECT_EQ(s.mapping, "first appearance");
  EXPECT_EQ(s.bus_interfaces, (std::vector<std::string>{"can7", "can9"}));
  EXPECT_TRUE(s.homed);

  write_rest_log(p, "can7", "can9", 20, /*b_first=*/true);  // first appearance now maps bus A to can9: wrong
  s = run({});
  EXPECT_EQ(s.bus_interfaces, (std::vector<std::string>{"can9", "can7"}));
  EXPECT_FALSE(s.homed);  // drives 0, 1 are never heard on "bus A"
  EXPECT_GT(s.frames_unclaimed, 0u);
  ReplayOptions named;
  named.interfaces = {"can7", "can9"};
  s = run(named);
  EXPECT_EQ(s.mapping, "explicit");
  EXPECT_TRUE(s.homed);
  EXPECT_EQ(s.frames_unclaimed, 0u);

  named.interfaces = {"can7"};  // bus B shares can7 (as --can can7): its drives are on can9, skipped
  s = run(named);
  EXPECT_EQ(s.bus_interfaces, (std::vector<std::string>{"can7", "can7"}));
  EXPECT_FALSE(s.homed);
  EXPECT_EQ(s.frames_other_iface, 20u * 2u + 2u);

  {  // a third interface: more than the config's buses
    std::ofstream out(p, std::ios::app);
    out << format_candump_line(2'000'000'000, "can3", odrive::encode(5, odrive::Heartbeat{})) << "\n";
  }
  EXPECT_THROW((void)run({}), std::runtime_error);
  std::filesystem::remove(p);
}

TEST(Replay, TorqueCommandsBecomeTensionsAndAFixedRateSetsTheEvaluations) {
  const RigConfig cfg = paper_config();
  const std::filesystem::path p = temp_path("torque.log");
  write_rest_log(p, "A", "B", 100);
  {
    std::ofstream out(p, std::ios::app);
    for (std::uint8_t n = 0; n < 4; ++n)  // sent after the last estimates
      out << format_candump_line(1'100'000'000, n < 2 ? "A" : "B",
                                 odrive::encode(n, odrive::SetInputTorque{-0.05f * static_cast<float>(n + 1)}))
          << "\n";
    for (std::uint8_t n = 0; n < 4; ++n)  // one more set of estimates
      out << format_candump_line(1'100'500'000 + 135'000 * n, n < 2 ? "A" : "B",
                                 odrive::encode(n, odrive::EncoderEstimates{0.0f, 0.0f}))
          << "\n";
  }
  std::vector<ReplayRow> rows;
  const ReplaySummary s =
      replay_candump(cfg.firmware(), p, ReplayOptions{}, [&rows](const ReplayRow& r) { rows.push_back(r); });
  ASSERT_EQ(rows.size(), 101u);
  EXPECT_EQ(s.frames_torque, 4u);
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(rows[99].tension_cmd_N(i), 0.0);
    const double torque_Nm = static_cast<double>(-0.05f * static_cast<float>(i + 1));
    EXPECT_DOUBLE_EQ(rows[100].tension_cmd_N(i), tension_for_motor_torque_N(cfg.model.winch[i], torque_Nm));
    EXPECT_GT(rows[100].tension_cmd_N(i), 0.0);  // negative torque pulls on a direction +1 winch
  }
  // The rows are stamped with the frame that completed each set.
  EXPECT_NEAR(rows[1].t_s - rows[0].t_s, 1e-3, 1e-9);

  ReplayOptions fixed;
  fixed.rate_hz = 250.0;
  std::vector<ReplayRow> slow;
  (void)replay_candump(cfg.firmware(), p, fixed, [&slow](const ReplayRow& r) { slow.push_back(r); });
  ASSERT_GE(slow.size(), 25u);
  for (std::size_t k = 1; k < slow.size(); ++k) EXPECT_NEAR(slow[k].t_s - slow[k - 1].t_s, 4e-3, 1e-9);
  std::filesystem::remove(p);
}

}  // namespace
}  // namespace cdpr
