// A recording decorator for the firmware's end of each bus in a
// `winchctl --sim` run (FirmwareSimOptions::wrap_bus): every frame the
// firmware sends, with the firmware state of the period that sent it.
#pragma once

#include <memory>
#include <span>
#include <string_view>
#include <utility>
#include <vector>

#include "app/sim_run.hpp"
#include "hal/can_bus.hpp"

namespace cdpr::testing {

// Every frame the firmware sends, with the firmware state before the period
// that sent it (the log sink closes each period).
struct SentFrames {
  std::vector<std::pair<FirmwareState, CanFrame>> frames;
  std::vector<CanFrame> pending;
  FirmwareState state = FirmwareState::kBoot;
};

class RecordingBus final : public CanBus {
 public:
  RecordingBus(CanBus& bus, SentFrames& out) : bus_(bus), out_(out) {}
  [[nodiscard]] std::string_view name() const noexcept override { return bus_.name(); }
  [[nodiscard]] SendResult send(const CanFrame& f) noexcept override {
    out_.pending.push_back(f);
    return bus_.send(f);
  }
  [[nodiscard]] std::size_t drain(std::span<TimedFrame> out) noexcept override { return bus_.drain(out); }
  [[nodiscard]] bool receive(TimedFrame& out, std::int64_t deadline_ns) noexcept override {
    return bus_.receive(out, deadline_ns);
  }
  [[nodiscard]] BusState state() const noexcept override { return bus_.state(); }
  [[nodiscard]] const BusCounters& counters() const noexcept override { return bus_.counters(); }

 private:
  CanBus& bus_;
  SentFrames& out_;
};

struct ModeRecording {
  SentFrames sent;
  std::vector<std::unique_ptr<RecordingBus>> buses;
};

inline CanBus* record_sends(void* ctx, std::size_t, CanBus& bus, const Clock&) {
  auto* rec = static_cast<ModeRecording*>(ctx);
  rec->buses.push_back(std::make_unique<RecordingBus>(bus, rec->sent));
  return rec->buses.back().get();
}

inline bool close_period(void* ctx, const SimLogRow& row) {
  SentFrames& s = static_cast<ModeRecording*>(ctx)->sent;
  for (const CanFrame& f : s.pending) s.frames.emplace_back(s.state, f);
  s.pending.clear();
  s.state = static_cast<FirmwareState>(row.fw.state);
  return true;
}

}  // namespace cdpr::testing
