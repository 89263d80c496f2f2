// The firmware's drive I/O (firmware/drive_io.hpp) on a scripted bus: every
// frame goes to the drive it is addressed to or is counted, a CanBus shared
// by two config buses is drained and read once, refused sends are counted,
// and a missing encoder estimate is bridged by prediction.
#include "firmware/drive_io.hpp"

#include <gtest/gtest.h>

#include <stdexcept>
#include <vector>

#include "hal/odrive_can.hpp"
#include "scripted_bus.hpp"

namespace cdpr {
namespace {

constexpr double kPeriod_s = 1e-3;

using testing::ScriptedBus;

template <class Msg>
TimedFrame frame(std::uint8_t node, const Msg& m, std::int64_t t_ns) {
  return {odrive::encode(node, m), t_ns};
}

// Nodes 0, 1 on config bus 0 (bus a), 2, 3 on config bus 1 (bus b, or a too).
struct Rig {
  CanConfig can{};
  ScriptedBus a, b;
  FrameCounters counters{};
  std::vector<CanBus*> buses;
  DriveIo io;
  explicit Rig(bool shared = false)
      : buses{&a, shared ? static_cast<CanBus*>(&a) : &b}, io(can, buses, kPeriod_s, 20, true, counters) {}
};

TEST(DriveIo, EachFrameGoesToItsDriveAndTheOthersAreCounted) {
  Rig r;
  r.a.inbox = {frame(1, odrive::Heartbeat{0, odrive::AxisState::kClosedLoopControl}, 5),
               frame(9, odrive::Heartbeat{}, 6),   // another node
               frame(2, odrive::Heartbeat{}, 7)};  // node 2 is on the other bus
  TimedFrame short_frame = frame(0, odrive::EncoderEstimates{1.0f, 2.0f}, 8);
  short_frame.frame.dlc = 4;  // malformed: for drive 0, rejected
  r.a.inbox.push_back(short_frame);
  r.b.inbox = {frame(3, odrive::EncoderEstimates{1.5f, -0.5f}, 9)};
  r.io.receive_all();
  EXPECT_EQ(r.counters.frames_rx, 5u);
  EXPECT_EQ(r.counters.frames_unclaimed, 2u);
  EXPECT_EQ(r.counters.frames_rejected, 1u);
  EXPECT_TRUE(r.io.drives()[1].closed_loop());
  EXPECT_EQ(r.io.drives()[1].status().last_heartbeat_ns, 5);
  EXPECT_FALSE(r.io.drives()[2].status().heartbeat_seen);
  EXPECT_FALSE(r.io.drives()[0].status().encoder_seen);
  EXPECT_EQ(r.io.drives()[3].status().motor_turns, 1.5);
}

TEST(DriveIo, ABusIsDrainedUntilItIsEmptyEvenPastTheReceiveBuffer) {
  Rig r;
  for (int i = 0; i < 150; ++i) r.a.inbox.push_back(frame(0, odrive::EncoderEstimates{float(i), 0.0f}, i));
  r.io.receive_all();
  EXPECT_EQ(r.counters.frames_rx, 150u);
  EXPECT_EQ(r.io.drives()[0].status().motor_turns, 149.0);
  EXPECT_EQ(r.a.drains, 3);  // 64 + 64 + 22
}

TEST(DriveIo, ACanBusSharedByTwoConfigBusesIsDrainedAndReadOnce) {
  Rig r(true);
  r.a.inbox = {frame(0, odrive::Heartbeat{}, 1), frame(3, odrive::Heartbeat{}, 2)};
  r.a.bus_state = BusState::kErrorPassive;
  r.a.bus_counters.rx_overflow = 7;
  r.io.receive_all();
  EXPECT_EQ(r.a.drains, 1);
  EXPECT_EQ(r.counters.frames_unclaimed, 0u);  // drive 3 (config bus 1) claims its frame
  EXPECT_TRUE(r.io.drives()[3].status().heartbeat_seen);
  const std::span<const BusReading> readings = r.io.read_buses();
  ASSERT_EQ(readings.size(), 2u);
  EXPECT_TRUE(readings[0].read);
  EXPECT_EQ(readings[0].state, BusState::kErrorPassive);
  EXPECT_EQ(readings[0].rx_overflow, 7u);
  EXPECT_FALSE(readings[1].read);
}

TEST(DriveIo, TorquesGoOnePerDriveOnItsBusAndRefusedFramesAreCounted) {
  Rig r;
  r.b.send_result = SendResult::kQueueFull;
  r.io.send_torques(Vec4(0.1, 0.2, 0.3, 0.4));
  ASSERT_EQ(r.a.sent.size(), 2u);
  ASSERT_EQ(r.b.sent.size(), 2u);
  EXPECT_EQ(r.a.sent[1], r.io.drives()[1].torque_frame(0.2));
  EXPECT_EQ(r.b.sent[0], r.io.drives()[2].torque_frame(0.3));
  EXPECT_EQ(r.counters.send_failures, 2u);
}

TEST(DriveIo, ADriveOnABusThatIsNotConnectedIsRefusedAtStartUp) {
  CanConfig can{};
  ScriptedBus a;
  FrameCounters counters{};
  std::vector<CanBus*> one{&a};
  EXPECT_THROW(DriveIo(can, one, kPeriod_s, 20, true, counters), std::invalid_argument);
}

TEST(DriveIo, AMissingEstimateIsPredictedWithItsVelocityAndFlagged) {
  Rig r;
  const std::int64_t ms = 1'000'000;
  r.a.inbox = {frame(0, odrive::EncoderEstimates{1.0f, 2.0f}, 10 * ms),
               frame(1, odrive::EncoderEstimates{1.0f, 2.0f}, 10 * ms)};
  r.b.inbox = {frame(2, odrive::EncoderEstimates{1.0f, 2.0f}, 10 * ms),
               frame(3, odrive::EncoderEstimates{1.0f, 2.0f}, 7 * ms)};
  r.io.receive_all();
  const EncoderReading e = r.io.read_encoders(10 * ms);
  EXPECT_TRUE(e.estimate_missing);  // 3 ms behind: more than a period and an encoder period
  EXPECT_DOUBLE_EQ(e.sample.motor_turns(3), 1.0 + 3e-3 * 2.0);
  EXPECT_EQ(e.sample.motor_turns(0), 1.0);
  EXPECT_EQ(e.sample.age_s, 0.0);  // every sample brought to the freshest one's time, received now

  Rig fresh;
  fresh.a.inbox = {frame(0, odrive::EncoderEstimates{}, 9 * ms), frame(1, odrive::EncoderEstimates{}, 9 * ms)};
  fresh.b.inbox = {frame(2, odrive::EncoderEstimates{}, 9 * ms), frame(3, odrive::EncoderEstimates{}, 9 * ms)};
  fresh.io.receive_all();
  const EncoderReading f = fresh.io.read_encoders(10 * ms);
  EXPECT_FALSE(f.estimate_missing);
  EXPECT_NEAR(f.sample.age_s, 1e-3, 1e-12);
}

TEST(DriveIo, FirstDriveNotNamesTheFirstDriveThatIsNotReady) {
  Rig r;
  r.a.inbox = {frame(0, odrive::Heartbeat{}, 1), frame(1, odrive::Heartbeat{}, 1)};
  r.b.inbox = {frame(3, odrive::Heartbeat{}, 1)};
  r.io.receive_all();
  const auto heard = [](const WinchDrive& d) { return d.status().heartbeat_seen; };
  EXPECT_EQ(r.io.first_drive_not(heard), 2);
  EXPECT_EQ(r.io.first_drive_not([](const WinchDrive&) { return true; }), kNumCables);
}

}  // namespace
}  // namespace cdpr
