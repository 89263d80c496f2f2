// A CanBus a test scripts by hand: the frames it is given to receive
// (inbox, taken from the front by drain()), every frame sent, and the send
// result, bus state and counters the code under test reads.
#pragma once

#include <span>
#include <string_view>
#include <vector>

#include "hal/can_bus.hpp"

namespace cdpr::testing {

class ScriptedBus final : public CanBus {
 public:
  std::vector<TimedFrame> inbox;  // delivered by the next drain()s, in order
  std::vector<CanFrame> sent;     // every frame sent
  SendResult send_result = SendResult::kQueued;
  BusState bus_state = BusState::kErrorActive;
  BusCounters bus_counters{};
  int drains = 0;

  [[nodiscard]] std::string_view name() const noexcept override { return "scripted"; }
  [[nodiscard]] SendResult send(const CanFrame& f) noexcept override {
    sent.push_back(f);
    return send_result;
  }
  [[nodiscard]] std::size_t drain(std::span<TimedFrame> out) noexcept override {
    ++drains;
    std::size_t n = 0;
    while (n < out.size() && n < inbox.size()) {
      out[n] = inbox[n];
      ++n;
    }
    inbox.erase(inbox.begin(), inbox.begin() + static_cast<std::ptrdiff_t>(n));
    return n;
  }
  [[nodiscard]] bool receive(TimedFrame&, std::int64_t) noexcept override { return false; }
  [[nodiscard]] BusState state() const noexcept override { return bus_state; }
  [[nodiscard]] const BusCounters& counters() const noexcept override { return bus_counters; }
};

}  // namespace cdpr::testing
