// The recording CanBus decorator (firmware/bus_recorder.hpp): every frame the
// firmware's end of a VirtualBus sends or takes in appears once in the
// candump log, in the order the loop saw it, with its interface and time;
// sending and draining through it allocate nothing.
#include "firmware/bus_recorder.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include "firmware/replay.hpp"
#include "hal/clock.hpp"
#include "hal/odrive_can.hpp"
#include "hal/virtual_bus.hpp"
// Last: it replaces malloc, whose declarations the headers above bring in.
#include "alloc_counter.hpp"

namespace cdpr {
namespace {

std::filesystem::path temp_log(const std::string& name) {
  return std::filesystem::temp_directory_path() / ("cdpr_bus_recorder_" + name + ".log");
}

struct Expected {
  std::int64_t time_ns;
  std::string iface;
  CanFrame frame;
};

VirtualBusConfig bus_config(std::string_view name) {
  VirtualBusConfig c;
  c.name = name;
  c.endpoints = 2;
  return c;
}

// One period of a firmware-like exchange on two buses: the rig's ends send
// estimates (and an odd frame), the recorded firmware ends drain, then send
// torques and an RTR request. Returns what the log must show, in order.
void exchange(int k, VirtualClock& clock, CanBus& rig_a, CanBus& rig_b, CanBus& fw_a, CanBus& fw_b,
              std::vector<Expected>* expected, std::array<TimedFrame, 16>& buf) {
  const float pos = 0.01f * static_cast<float>(k);
  (void)rig_a.send(odrive::encode(0, odrive::EncoderEstimates{pos, 1.0f}));
  (void)rig_a.send(odrive::encode(1, odrive::EncoderEstimates{-pos, -1.0f}));
  (void)rig_b.send(odrive::encode(2, odrive::EncoderEstimates{2 * pos, 0.5f}));
  (void)rig_b.send(odrive::encode(3, odrive::EncoderEstimates{3 * pos, 0.25f}));
  if (k % 5 == 0) {
    CanFrame ext;  // an extended, zero-length frame from someone else on bus B
    ext.id = 0x18FF00AA;
    ext.is_extended = true;
    (void)rig_b.send(ext);
  }
  clock.advance_ns(500'000);
  for (auto [bus, name] : {std::pair<CanBus*, const char*>{&fw_a, "A"}, {&fw_b, "B"}}) {
    const std::size_t n = bus->drain(buf);
    for (std::size_t i = 0; i < n && expected; ++i) expected->push_back({buf[i].rx_time_ns, name, buf[i].frame});
  }
  for (std::uint8_t node = 0; node < 4; ++node) {
    CanBus& bus = node < 2 ? fw_a : fw_b;
    const CanFrame f = odrive::encode(node, odrive::SetInputTorque{-0.1f * static_cast<float>(node + k)});
    if (bus.send(f) == SendResult::kQueued && expected) expected->push_back({clock.now_ns(), node < 2 ? "A" : "B", f});
  }
  if (k % 7 == 0) {
    const CanFrame req = odrive::encode(1, odrive::Request{odrive::Cmd::kGetTorques});
    if (fw_a.send(req) == SendResult::kQueued && expected) expected->push_back({clock.now_ns(), "A", req});
  }
  clock.advance_ns(500'000);
}

TEST(BusRecorder, EveryFrameOfAVirtualBusExchangeIsLoggedOnceInLoopOrderWithItsInterface) {
  VirtualClock clock(7'000'000'000);
  VirtualBus wire_a(clock, bus_config("A")), wire_b(clock, bus_config("B"));
  const std::filesystem::path path = temp_log("exchange");
  std::vector<Expected> expected;
  TelemetryLogStats stats;
  {
    CandumpRecorder rec(path);
    CanBus& fw_a = rec.wrap(wire_a.endpoint(0), clock, "A");
    CanBus& fw_b = rec.wrap(wire_b.endpoint(0), clock, "B");
    std::array<TimedFrame, 16> buf{};
    for (int k = 0; k < 50; ++k) exchange(k, clock, wire_a.endpoint(1), wire_b.endpoint(1), fw_a, fw_b, &expected, buf);
    // receive() is recorded too; a frame the bus refuses is not.
    (void)wire_b.endpoint(1).send(odrive::encode(3, odrive::Heartbeat{}));
    clock.advance_ns(1'000'000);
    TimedFrame got;
    ASSERT_TRUE(fw_b.receive(got, clock.now_ns()));
    expected.push_back({got.rx_time_ns, "B", got.frame});
    CanFrame bad;
    bad.id = 0x123;
    bad.dlc = 9;
    EXPECT_EQ(fw_a.send(bad), SendResult::kInvalid);
    // The decorator forwards the rest.
    EXPECT_EQ(fw_a.name(), wire_a.endpoint(0).name());
    EXPECT_EQ(&fw_a.counters(), &wire_a.endpoint(0).counters());
    EXPECT_EQ(fw_b.state(), BusState::kErrorActive);
    stats = rec.close();
  }
  EXPECT_EQ(stats.rows_dropped, 0u);
  EXPECT_FALSE(stats.write_failed);
  EXPECT_EQ(stats.rows_written, expected.size());
  // No header: the first line is a frame.
  std::ifstream raw(path);
  std::string first;
  std::getline(raw, first);
  EXPECT_EQ(first.substr(0, 1), "(");

  const std::vector<CandumpFileFrame> lines = read_candump_file(path);
  ASSERT_EQ(lines.size(), expected.size());
  std::size_t tx = 0, rx = 0;
  for (std::size_t i = 0; i < lines.size(); ++i) {
    EXPECT_EQ(lines[i].iface, expected[i].iface) << "line " << lines[i].line;
    EXPECT_EQ(lines[i].frame, expected[i].frame) << "line " << lines[i].line;
    EXPECT_EQ(lines[i].time_ns, expected[i].time_ns / 1000 * 1000) << "line " << lines[i].line;  // microseconds
    (odrive::split_id(lines[i].frame.id).cmd == odrive::Cmd::kSetInputTorque || lines[i].frame.rtr ? tx : rx) += 1;
  }
  EXPECT_EQ(tx, 4u * 50u + 8u);        // torques and requests sent
  EXPECT_EQ(rx, 4u * 50u + 10u + 1u);  // estimates, extended frames, the heartbeat received
  std::filesystem::remove(path);
}

TEST(BusRecorder, SendAndDrainThroughTheRecorderAllocateNothing) {
  // The counter sees every thread: the writer's formatting counts too.
  VirtualClock clock(0);
  VirtualBus wire_a(clock, bus_config("A")), wire_b(clock, bus_config("B"));
  const std::filesystem::path path = temp_log("no_alloc");
  CandumpRecorder rec(path, /*wait_when_full=*/true, 1u << 10);
  CanBus& fw_a = rec.wrap(wire_a.endpoint(0), clock, "A");
  CanBus& fw_b = rec.wrap(wire_b.endpoint(0), clock, "B");
  std::array<TimedFrame, 16> buf{};
  exchange(0, clock, wire_a.endpoint(1), wire_b.endpoint(1), fw_a, fw_b, nullptr, buf);  // warm up
  cdpr::testing::AllocationWindow window;
  for (int k = 1; k < 2000; ++k) exchange(k, clock, wire_a.endpoint(1), wire_b.endpoint(1), fw_a, fw_b, nullptr, buf);
  // Let the writer catch up inside the window, so its formatting is counted.
  while (rec.stats().rows_written < 8u * 2000u) std::this_thread::yield();
  EXPECT_EQ(window.stop(), 0);
  const TelemetryLogStats st = rec.close();
  EXPECT_EQ(st.rows_dropped, 0u);
  EXPECT_GE(st.rows_written, 8u * 2000u);
  std::filesystem::remove(path);
}

TEST(BusRecorder, AFullRingDropsAndCountsFramesInsteadOfWaiting) {
  VirtualClock clock(0);
  VirtualBus wire(clock, bus_config("A"));
  const std::filesystem::path path = temp_log("full");
  CandumpRecorder rec(path, /*wait_when_full=*/false, 2);
  CanBus& fw = rec.wrap(wire.endpoint(0), clock, "A");
  std::uint64_t sent = 0;
  for (int k = 0; k < 5000; ++k) {
    if (fw.send(odrive::encode(static_cast<std::uint8_t>(k % 4), odrive::SetInputTorque{static_cast<float>(k)})) ==
        SendResult::kQueued)
      ++sent;
    if (k % 100 == 99) clock.advance_ns(100'000'000);  // let the wire empty the transmit queue
  }
  const TelemetryLogStats st = rec.close();
  EXPECT_EQ(st.rows_written + st.rows_dropped, sent);
  // What was written is in send order (torque = k grows).
  const std::vector<CandumpFileFrame> lines = read_candump_file(path);
  EXPECT_EQ(lines.size(), st.rows_written);
  float last = -1.0f;
  for (const CandumpFileFrame& l : lines) {
    odrive::SetInputTorque t;
    ASSERT_EQ(odrive::decode(l.frame, t), odrive::DecodeStatus::kOk);
    EXPECT_GT(t.torque_Nm, last);
    last = t.torque_Nm;
  }
  std::filesystem::remove(path);
}

TEST(BusRecorder, InterfaceNamesDefaultToTheBusNameAndBadNamesAreRefusedAtStartUp) {
  VirtualClock clock(0);
  VirtualBus wire(clock, bus_config("A"));
  const std::filesystem::path path = temp_log("names");
  CandumpRecorder rec(path);
  EXPECT_EQ(static_cast<RecordingBus&>(rec.wrap(wire.endpoint(0), clock)).iface(), "virtual:A/0");
  try {
    (void)rec.wrap(wire.endpoint(1), clock, "bus A");
    FAIL() << "a name with a space was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("'bus A'"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(path.string()), std::string::npos) << e.what();
  }
  EXPECT_THROW((void)rec.wrap(wire.endpoint(1), clock, "longer_than_15_chars"), std::invalid_argument);
  (void)rec.close();
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace cdpr
