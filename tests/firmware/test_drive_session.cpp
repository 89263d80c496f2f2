// The request-and-answer session of `winchctl scan` and `configure-drives`
// (firmware/drive_session.hpp) against scripted drives on a scripted bus:
// a scan finds configured drives by their heartbeats and answers and
// unconfigured ones (node 0x3F, no heartbeat) by their Address answers; a
// read gives the value or nothing; a write waits for its confirmation only
// where asked to.
#include "firmware/drive_session.hpp"

#include <gtest/gtest.h>

#include <map>
#include <vector>

#include "hal/odrive_sdo.hpp"
#include "scripted_bus.hpp"

namespace cdpr {
namespace {

using odrive::Cmd;

using testing::ScriptedBus;

// Node 5 is configured (heartbeat every 100 ms, answers Get_Version,
// Get_Error, Address and SDO on endpoint 232); two drives without a node id
// answer only the Address request, at node 0x3F.
struct Bench {
  ScriptedBus bus;
  VirtualClock clock{0};
  std::size_t seen = 0;
  std::int64_t next_heartbeat_ns = 50'000'000;
  std::map<std::uint16_t, odrive::SdoValue> values{{232, {10, 0, 0, 0}}};
  bool confirms = false;
  std::uint8_t value_bytes = 4;
  DriveSession session{{&bus}, clock, [this](std::int64_t until) { advance(until); }};

  void answer(const CanFrame& f, std::int64_t t) {
    const odrive::Decoded d = odrive::decode_any(f);
    if (d.status != odrive::DecodeStatus::kOk) return;
    const auto put = [&](std::uint8_t node, const auto& m) { bus.inbox.push_back({odrive::encode(node, m), t}); };
    if (const auto* r = std::get_if<odrive::Request>(&d.msg)) {
      if (r->what == Cmd::kAddress && d.node == odrive::kBroadcastNode) {
        put(5, odrive::Address{5, 0x3868345A3539, 0});
        put(odrive::kBroadcastNode, odrive::Address{odrive::kBroadcastNode, 0x111111111111, 0});
        put(odrive::kBroadcastNode, odrive::Address{odrive::kBroadcastNode, 0x222222222222, 0});
      } else if (d.node == 5 && r->what == Cmd::kGetVersion) {
        put(5, odrive::Version{2, 6, 2, 0, 0, 6, 10, 0});
      } else if (d.node == 5 && r->what == Cmd::kGetError) {
        put(5, odrive::ErrorStatus{0x20, 0x20});
      }
    } else if (const auto* s = std::get_if<odrive::RxSdo>(&d.msg); s != nullptr && d.node == 5) {
      const auto it = values.find(s->endpoint_id);
      if (it == values.end()) return;
      if (s->opcode == odrive::SdoOpcode::kWrite) {
        it->second = s->value;
        if (!confirms) return;
      }
      put(5, odrive::TxSdo{s->endpoint_id, it->second, value_bytes});
    }
  }
  void advance(std::int64_t until) {
    while (clock.now_ns() < until) {
      clock.advance_ns(1'000'000);
      for (; seen < bus.sent.size(); ++seen) answer(bus.sent[seen], clock.now_ns());
      if (clock.now_ns() >= next_heartbeat_ns) {
        bus.inbox.push_back(
            {odrive::encode(5, odrive::Heartbeat{0x20, odrive::AxisState::kIdle, 0, true}), clock.now_ns()});
        next_heartbeat_ns += 100'000'000;
      }
    }
  }
};

TEST(DriveSession, AScanFindsConfiguredDrivesAndThoseWithoutANodeIdWithoutWaitingForTheirHeartbeat) {
  Bench b;
  const std::vector<NodeReport> found = b.session.scan(0, 0.3, {});
  ASSERT_EQ(found.size(), 3u);
  EXPECT_EQ(found[0].node, 5);
  ASSERT_TRUE(found[0].version.has_value());
  EXPECT_EQ(found[0].version->fw_revision, 10);
  EXPECT_EQ(found[0].serial_number, 0x3868345A3539u);
  ASSERT_TRUE(found[0].heartbeat.has_value());
  EXPECT_EQ(found[0].heartbeat->axis_state, odrive::AxisState::kIdle);
  ASSERT_TRUE(found[0].errors.has_value());
  EXPECT_EQ(found[0].errors->disarm_reason, 0x20u);
  // Two drives without a node id: one report each, by serial, nothing asked of them.
  EXPECT_EQ(found[1].node, odrive::kBroadcastNode);
  EXPECT_EQ(found[1].serial_number, 0x111111111111u);
  EXPECT_EQ(found[2].serial_number, 0x222222222222u);
  EXPECT_FALSE(found[1].version.has_value());
  EXPECT_FALSE(found[1].heartbeat.has_value());
  int to_broadcast = 0;
  for (const CanFrame& f : b.bus.sent) {
    if (f.id >> 5 != odrive::kBroadcastNode) continue;
    ++to_broadcast;
    EXPECT_TRUE(f.rtr && (f.id & 0x1F) == static_cast<std::uint32_t>(Cmd::kAddress));  // the Address request only
  }
  EXPECT_EQ(to_broadcast, 1);
}

TEST(DriveSession, AReadGivesTheValueAndNothingForAShortAnswerOrNoAnswer) {
  Bench b;
  const odrive::EndpointRef rate{232, odrive::SdoType::kUint32};
  EXPECT_EQ(b.session.read(0, 5, rate), 10.0);
  EXPECT_FALSE(b.session.read(0, 5, {233, odrive::SdoType::kUint32}).has_value());  // no such endpoint
  EXPECT_GE(b.clock.now_ns(), 3 * 50'000'000);                                      // three tries of 50 ms
  b.value_bytes = 1;
  EXPECT_FALSE(b.session.read(0, 5, rate).has_value());                   // a uint32 in one byte
  EXPECT_EQ(b.session.read(0, 5, {232, odrive::SdoType::kUint8}), 10.0);  // a uint8 fits
}

TEST(DriveSession, AWriteWaitsForTheDrivesConfirmationOnlyWhereItSendsOne) {
  Bench b;
  const odrive::EndpointRef rate{232, odrive::SdoType::kUint32};
  EXPECT_TRUE(b.session.write(0, 5, rate, 1.0, /*confirm=*/false));  // 0.6.10: nothing comes back
  EXPECT_EQ(b.session.read(0, 5, rate), 1.0);
  EXPECT_FALSE(b.session.write(0, 5, rate, 2.0, /*confirm=*/true));  // asked for one that never comes
  b.confirms = true;
  EXPECT_TRUE(b.session.write(0, 5, rate, 3.0, /*confirm=*/true));
  EXPECT_FALSE(b.session.write(0, 5, rate, -1.0, false));  // a uint32 cannot hold it: never sent
  EXPECT_TRUE(confirms_writes(odrive::Version{2, 6, 2, 0, 0, 6, 11, 0}));
  EXPECT_FALSE(confirms_writes(odrive::Version{2, 6, 2, 0, 0, 6, 10, 0}));
}

}  // namespace
}  // namespace cdpr
