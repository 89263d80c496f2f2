// BOOT's check of the drives (firmware/drive_check.hpp) against scripted
// drives on a scripted bus: the requests it puts on the wire, byte for
// byte where it matters, and each way a drive can fail it, with the line
// the refusal prints.
#include "firmware/drive_check.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "hal/odrive_can.hpp"
#include "hal/odrive_sdo.hpp"
#include "loader/config.hpp"
#include "scripted_bus.hpp"

namespace cdpr {
namespace {

using odrive::Cmd;
using odrive::DriveSetting;

constexpr double kPeriod_s = 1e-3;
constexpr std::int64_t kPeriod_ns = 1'000'000;

using testing::ScriptedBus;

// A scripted ODrive 0.6.10 on hardware 6.2.0 holding the rig file's
// settings; each field below makes it misbehave.
struct ScriptedDrive {
  std::uint8_t node = 0;
  odrive::Version version{2, 6, 2, 0, 0, 6, 10, 0};
  std::uint64_t serial = 0x0D5100000101;
  std::map<std::uint16_t, odrive::TxSdo> values;  // by endpoint id
  bool answers_version = true;
  int version_copies = 1;
  int sdo_copies = 1;
  int ignore_reads = 0;          // the first n reads go unanswered
  std::int64_t late_ns = 0;      // answers this much later than the next period
  int endpoint_offset = 0;       // answers for another endpoint
  std::uint8_t value_bytes = 4;  // short frames
};

// The realistic rig's four drives, their ids from config/odrive.
struct Bench {
  RigConfig cfg;
  ScriptedBus a, b;
  FrameCounters counters{};
  std::vector<CanBus*> buses{&a, &b};
  std::unique_ptr<DriveIo> io;
  std::unique_ptr<DriveCheck> check;
  std::array<ScriptedDrive, 4> drives{};
  std::size_t seen_a = 0, seen_b = 0;
  std::int64_t now_ns = 0;
  struct Pending {
    std::int64_t at_ns;
    std::size_t bus;
    TimedFrame frame;
  };
  std::vector<Pending> pending;  // answers on their way

  // silent: drives from which no heartbeat comes (not there, or still booting).
  explicit Bench(const std::function<void(RigConfig&)>& edit = {}, std::array<bool, 4> silent = {}) {
    cfg = load_rig_config(std::filesystem::path(CDPR_SOURCE_DIR) / "config/realistic.yaml");
    if (edit) edit(cfg);
    // Each drive's heartbeat is in before the first period (IDLE, no error).
    for (std::size_t i = 0; i < 4; ++i)
      if (!silent[i])
        (cfg.can.drives[i].bus == 0 ? a : b)
            .inbox.push_back(
                {odrive::encode(cfg.can.drives[i].node_id, odrive::Heartbeat{0, odrive::AxisState::kIdle, 0, true}),
                 0});
    io = std::make_unique<DriveIo>(cfg.can, buses, kPeriod_s, 20, true, counters);
    check = std::make_unique<DriveCheck>(cfg.firmware(), kPeriod_s);
    for (std::size_t i = 0; i < 4; ++i) {
      ScriptedDrive& d = drives[i];
      d.node = cfg.can.drives[i].node_id;
      d.serial = 0x0D5100000000ull + 0x101ull * (i + 1);
      const auto values = drive_setting_values(cfg.model.drives, cfg.can, i);
      if (cfg.drive_endpoints) {
        for (std::size_t s = 0; s < odrive::kDriveSettingCount; ++s) {
          const odrive::EndpointRef& ep = cfg.drive_endpoints->settings[s];
          odrive::TxSdo t{ep.id, {}, 4};
          EXPECT_TRUE(odrive::sdo_encode(ep.type, values[s], t.value));
          d.values[ep.id] = t;
        }
      }
    }
  }

  void answer(std::size_t bus, const CanFrame& f) {
    const odrive::Decoded d = odrive::decode_any(f);
    if (d.status != odrive::DecodeStatus::kOk) return;
    for (std::size_t i = 0; i < 4; ++i) {
      ScriptedDrive& dr = drives[i];
      if (cfg.can.drives[i].bus != bus) continue;
      const std::int64_t at = now_ns + kPeriod_ns / 2 + dr.late_ns;
      if (const auto* r = std::get_if<odrive::Request>(&d.msg)) {
        if (r->what == Cmd::kAddress && d.node == odrive::kBroadcastNode)
          pending.push_back({at, bus, {odrive::encode(dr.node, odrive::Address{dr.node, dr.serial, 0}), at}});
        if (r->what == Cmd::kGetVersion && d.node == dr.node && dr.answers_version)
          for (int k = 0; k < dr.version_copies; ++k)
            pending.push_back({at, bus, {odrive::encode(dr.node, dr.version), at}});
      } else if (const auto* s = std::get_if<odrive::RxSdo>(&d.msg); s != nullptr && d.node == dr.node) {
        if (dr.ignore_reads > 0) {
          --dr.ignore_reads;
          continue;
        }
        const auto it = dr.values.find(s->endpoint_id);
        if (it == dr.values.end()) continue;
        odrive::TxSdo t = it->second;
        t.endpoint_id = static_cast<std::uint16_t>(t.endpoint_id + dr.endpoint_offset);
        t.value_bytes = dr.value_bytes;
        for (int k = 0; k < dr.sdo_copies; ++k) pending.push_back({at, bus, {odrive::encode(dr.node, t), at}});
      }
    }
  }

  // One period: what arrived by now is received, the check steps, the
  // drives answer what it sent (from the next period on).
  void period() {
    for (auto it = pending.begin(); it != pending.end();) {
      if (it->at_ns <= now_ns) {
        (it->bus == 0 ? a : b).inbox.push_back(it->frame);
        it = pending.erase(it);
      } else {
        ++it;
      }
    }
    io->receive_all();
    check->step(*io, now_ns);
    for (; seen_a < a.sent.size(); ++seen_a) answer(0, a.sent[seen_a]);
    for (; seen_b < b.sent.size(); ++seen_b) answer(1, b.sent[seen_b]);
    now_ns += kPeriod_ns;
  }

  // Periods until the check is done (at most max); how many it took.
  int run(int max = 1000) {
    int n = 0;
    while (!check->done() && n < max) {
      period();
      ++n;
    }
    return n;
  }

  [[nodiscard]] std::vector<std::string> findings() const { return describe_drive_check(*check, cfg.can); }
  [[nodiscard]] std::uint16_t id(DriveSetting s) const { return cfg.drive_endpoints->at(s).id; }
};

std::size_t count(const std::vector<CanFrame>& frames, Cmd cmd, bool rtr) {
  return static_cast<std::size_t>(std::count_if(frames.begin(), frames.end(), [&](const CanFrame& f) {
    return (f.id & 0x1F) == static_cast<std::uint32_t>(cmd) && f.rtr == rtr;
  }));
}

TEST(DriveCheck, DrivesThatAreWhatTheRigFileSaysPassAfterAVersionAndOneReadAtATimeOfEachSetting) {
  Bench bench;
  const int periods = bench.run();
  ASSERT_TRUE(bench.check->done());
  EXPECT_TRUE(bench.check->passed()) << ::testing::PrintToString(bench.findings());
  EXPECT_TRUE(bench.findings().empty());
  // Velocity mode on the realistic rig: 17 settings per drive.
  std::size_t reads = 0;
  for (std::size_t s = 0; s < odrive::kDriveSettingCount; ++s) reads += bench.check->expected(2)[s].checked ? 1 : 0;
  EXPECT_EQ(reads, 17u);
  EXPECT_EQ(count(bench.b.sent, Cmd::kGetVersion, true), 2u);  // one per drive of bus B
  EXPECT_EQ(count(bench.b.sent, Cmd::kRxSdo, false), 2 * reads);
  EXPECT_EQ(count(bench.b.sent, Cmd::kAddress, true), 0u);  // no serial recorded
  // The identify window (10 ms), then a read per period.
  EXPECT_LE(periods, 12 + static_cast<int>(reads) + 2);
  // The first read of drive 2 (node 2): RxSdo 0x044, opcode read, endpoint 229 (node_id), value bytes 0.
  const auto first = std::find_if(bench.b.sent.begin(), bench.b.sent.end(),
                                  [](const CanFrame& f) { return f.id == ((2u << 5) | 0x04u); });
  ASSERT_NE(first, bench.b.sent.end());
  EXPECT_EQ(first->dlc, 8);
  const std::array<std::uint8_t, 8> want{0x00, 229, 0x00, 0x00, 0, 0, 0, 0};
  EXPECT_EQ(first->data, want);
  for (std::size_t i = 0; i < 4; ++i) {
    EXPECT_TRUE(bench.check->record(i).version_seen);
    EXPECT_EQ(bench.check->record(i).actual[static_cast<std::size_t>(DriveSetting::kEncoderRateMs)], 1.0);
  }
}

TEST(DriveCheck, ADriveOfAnotherFirmwareIsRefusedBeforeAnySettingIsReadFromIt) {
  Bench bench;
  bench.drives[1].version.fw_revision = 9;
  bench.run();
  EXPECT_EQ(bench.check->first_failed(), 1);
  EXPECT_EQ(bench.check->record(1).failure, DriveCheckFailure::kVersionMismatch);
  const std::size_t to_node1 = static_cast<std::size_t>(std::count_if(
      bench.a.sent.begin(), bench.a.sent.end(), [](const CanFrame& f) { return f.id == ((1u << 5) | 0x04u); }));
  EXPECT_EQ(to_node1, 0u);
  const auto f = bench.findings();
  ASSERT_EQ(f.size(), 1u);
  EXPECT_NE(f[0].find("drive 1 (node 1, bus A): firmware 0.6.9 on hardware 6.2.0 (Get_Version), but"),
            std::string::npos)
      << f[0];
  EXPECT_NE(f[0].find("is for firmware 0.6.10 on hardware 6.2.0"), std::string::npos) << f[0];
}

TEST(DriveCheck, ADriveThatNeverAnswersGetVersionIsAskedThreeTimesThenNamed) {
  Bench bench;
  bench.drives[3].answers_version = false;
  bench.run();
  EXPECT_EQ(bench.check->record(3).failure, DriveCheckFailure::kNoVersion);
  EXPECT_EQ(bench.check->record(3).requests, 3u);
  const std::size_t to_node3 = static_cast<std::size_t>(std::count_if(
      bench.b.sent.begin(), bench.b.sent.end(), [](const CanFrame& f) { return f.id == ((3u << 5) | 0x00u); }));
  EXPECT_EQ(to_node3, 3u);
  EXPECT_TRUE(bench.check->record(2).failure == DriveCheckFailure::kNone);  // the others carry on
  EXPECT_NE(bench.findings()[0].find("drive 3 (node 3, bus B): no answer to Get_Version (3 requests)"),
            std::string::npos);
}

TEST(DriveCheck, ADriveNotHeardFromYetIsAskedForItsVersionUntilItIsThere) {
  Bench bench({}, {false, false, true, false});
  bench.drives[2].answers_version = false;  // not up yet
  for (int k = 0; k < 100; ++k) bench.period();
  EXPECT_FALSE(bench.check->done());  // BOOT's timeout, not the check, ends this wait
  EXPECT_EQ(bench.check->record(2).failure, DriveCheckFailure::kNone);
  // It comes up: its heartbeat, then its answers.
  bench.b.inbox.push_back({odrive::encode(2, odrive::Heartbeat{0, odrive::AxisState::kIdle, 0, true}), bench.now_ns});
  bench.drives[2].answers_version = true;
  bench.run();
  EXPECT_TRUE(bench.check->passed()) << ::testing::PrintToString(bench.findings());
}

TEST(DriveCheck, TwoAnswersToOneGetVersionAreTwoDrivesOnOneNodeId) {
  Bench bench;
  bench.drives[0].version_copies = 2;
  bench.run();
  EXPECT_EQ(bench.check->record(0).failure, DriveCheckFailure::kDuplicateNode);
  EXPECT_NE(bench.findings()[0].find("2 answers to one request: more than one drive answers for this node id"),
            std::string::npos);
}

TEST(DriveCheck, TwoAnswersToOneReadAreTwoDrivesOnOneNodeId) {
  Bench bench;
  bench.drives[2].sdo_copies = 2;
  bench.run();
  EXPECT_EQ(bench.check->record(2).failure, DriveCheckFailure::kDuplicateNode);
}

TEST(DriveCheck, ALateAnswerToARepeatedReadIsNotTakenForASecondDrive) {
  Bench bench;
  // Answers come 25 ms late: after the first read's 20 ms timeout, so the
  // read is repeated and both answers arrive.
  for (ScriptedDrive& d : bench.drives) d.late_ns = 25'000'000;
  bench.run(5000);
  EXPECT_TRUE(bench.check->passed()) << ::testing::PrintToString(bench.findings());
}

TEST(DriveCheck, AnAnswerForAnotherEndpointNamesBothIds) {
  Bench bench;
  bench.drives[2].endpoint_offset = 1;
  bench.run();
  const DriveCheckRecord& r = bench.check->record(2);
  EXPECT_EQ(r.failure, DriveCheckFailure::kWrongEndpoint);
  EXPECT_EQ(r.asked_endpoint, bench.id(DriveSetting::kNodeId));
  EXPECT_EQ(r.got_endpoint, bench.id(DriveSetting::kNodeId) + 1);
  EXPECT_NE(bench.findings()[0].find("asked for axis0.config.can.node_id (endpoint 229), the answer was for endpoint "
                                     "230"),
            std::string::npos)
      << bench.findings()[0];
}

TEST(DriveCheck, AShortAnswerForAWideTypeIsRefusedNamingTheBytesItCarried) {
  Bench bench;
  bench.drives[0].value_bytes = 2;
  bench.run();
  const DriveCheckRecord& r = bench.check->record(0);
  EXPECT_EQ(r.failure, DriveCheckFailure::kShortAnswer);
  EXPECT_EQ(r.got_value_bytes, 2);
  EXPECT_NE(bench.findings()[0].find("carried 2 value bytes; its type uint32 needs 4"), std::string::npos)
      << bench.findings()[0];
}

TEST(DriveCheck, AnSdoAnswerNobodyAskedForIsRefused) {
  Bench bench;
  bench.period();  // the requests go out
  bench.b.inbox.push_back({odrive::encode(3, odrive::TxSdo{7, {}, 4}), bench.now_ns});
  bench.run();
  EXPECT_EQ(bench.check->record(3).failure, DriveCheckFailure::kUnexpectedAnswer);
  EXPECT_EQ(bench.check->record(3).got_endpoint, 7);
  EXPECT_NE(bench.findings()[0].find("an SDO answer for endpoint 7 that was not asked for"), std::string::npos);
}

TEST(DriveCheck, AReadThatIsNeverAnsweredIsAskedThreeTimesAndNamed) {
  Bench bench;
  bench.drives[1].values.erase(bench.id(DriveSetting::kVelLimit));  // a firmware without that id
  bench.run();
  const DriveCheckRecord& r = bench.check->record(1);
  EXPECT_EQ(r.failure, DriveCheckFailure::kNoAnswer);
  EXPECT_EQ(r.setting, DriveSetting::kVelLimit);
  EXPECT_EQ(r.requests, 3u);
  EXPECT_NE(bench.findings()[0].find("no answer to the SDO read of axis0.controller.config.vel_limit (endpoint 388) "
                                     "(3 requests)"),
            std::string::npos)
      << bench.findings()[0];
}

TEST(DriveCheck, EverySettingThatDiffersIsListedNotOnlyTheFirst) {
  Bench bench;
  odrive::TxSdo rate{bench.id(DriveSetting::kEncoderRateMs), {10, 0, 0, 0}, 4};
  bench.drives[2].values[rate.endpoint_id] = rate;
  odrive::TxSdo limiter{bench.id(DriveSetting::kEnableTorqueModeVelLimit), {0, 0, 0, 0}, 4};
  bench.drives[2].values[limiter.endpoint_id] = limiter;
  bench.run();
  EXPECT_EQ(bench.check->record(2).failure, DriveCheckFailure::kSettingMismatch);
  const auto f = bench.findings();
  ASSERT_EQ(f.size(), 2u);
  EXPECT_EQ(f[0], "drive 2 (node 2, bus B): axis0.config.can.encoder_msg_rate_ms (endpoint 232): expected 1, got 10");
  EXPECT_EQ(f[1],
            "drive 2 (node 2, bus B): axis0.controller.config.enable_torque_mode_vel_limit (endpoint 378): expected 1, "
            "got 0");
}

TEST(DriveCheck, ARecordedSerialNumberIsAskedOncePerBusAtTheBroadcastNodeAndMustMatch) {
  Bench bench([](RigConfig& c) {
    for (std::size_t i = 0; i < 4; ++i) c.can.drives[i].serial_number = 0x0D5100000000ull + 0x101ull * (i + 1);
    c.can.drives[1].serial_number = 0x3868345A3539;  // not the drive's
  });
  bench.run();
  EXPECT_EQ(count(bench.a.sent, Cmd::kAddress, true), 1u);
  EXPECT_EQ(count(bench.b.sent, Cmd::kAddress, true), 1u);
  const auto addr =
      std::find_if(bench.a.sent.begin(), bench.a.sent.end(), [](const CanFrame& f) { return (f.id & 0x1F) == 0x06; });
  ASSERT_NE(addr, bench.a.sent.end());
  EXPECT_EQ(addr->id, (0x3Fu << 5) | 0x06u);  // node 0x3F: every drive of the bus
  EXPECT_EQ(bench.check->record(0).failure, DriveCheckFailure::kNone);
  EXPECT_EQ(bench.check->record(1).failure, DriveCheckFailure::kSerialMismatch);
  EXPECT_NE(bench.findings()[0].find("serial number D5100000202, the rig file records 3868345A3539"), std::string::npos)
      << bench.findings()[0];
}

TEST(DriveCheck, ARecordedSerialNumberThatNoAnswerGivesIsRefused) {
  Bench bench([](RigConfig& c) { c.can.drives[3].serial_number = 0x3868345A3539; });
  // The drives run a firmware before 0.6.9: none answers Address.
  bench.period();
  bench.pending.erase(std::remove_if(bench.pending.begin(), bench.pending.end(),
                                     [](const Bench::Pending& p) { return (p.frame.frame.id & 0x1F) == 0x06; }),
                      bench.pending.end());
  bench.run();
  EXPECT_EQ(bench.check->record(3).failure, DriveCheckFailure::kNoSerial);
}

TEST(DriveCheck, WithoutAnEndpointsFileTheCheckIsOffSendsNothingAndPasses) {
  Bench bench([](RigConfig& c) { c.drive_endpoints.reset(); });
  EXPECT_FALSE(bench.check->enabled());
  bench.period();
  EXPECT_TRUE(bench.check->passed());
  EXPECT_TRUE(bench.a.sent.empty());
  EXPECT_TRUE(bench.b.sent.empty());
}

}  // namespace
}  // namespace cdpr
