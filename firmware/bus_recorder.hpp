// Recording all bus traffic as a candump log (hal/candump.hpp): the file
// `candump -l` would have written, which can-utils' canplayer replays and
// `winchctl --replay` (firmware/replay.hpp) runs the estimator on.
//
//   CandumpRecorder rec("run.log");                     // start-up: opens the file, starts the writer
//   CanBus& a = rec.wrap(can0, clock);  CanBus& b = rec.wrap(can1, clock, "B");
//   Firmware fw(cfg, {&a, &b}, ...);                    // the firmware sees the decorators
//   ... loop ...
//   const TelemetryLogStats s = rec.close();            // s.rows_written frames, s.rows_dropped
//
// RecordingBus forwards every call to the bus it wraps and copies into the
// recorder's ring every frame that bus queued for sending (send() returned
// kQueued) and every frame drain() or receive() handed out. The ring is a
// TelemetryLog (firmware/telemetry_log.hpp): lock-free, no allocation, no
// system call in the loop; a copy that finds it full is dropped and counted
// (rows_dropped), never waited for, unless the recorder was made for a
// virtual clock (wait_when_full). A writer thread formats the lines.
//
// One file for every wrapped bus. Lines are in the order the loop saw the
// frames (a period's drained frames, then what it sent), each with the name
// of its interface and its time:
//   received: the frame's rx_time_ns (kernel receive stamp on SocketCAN,
//             wire time on VirtualBus);
//   sent:     now_ns() of the clock given to wrap(), at send().
// Timestamps are CLOCK_MONOTONIC seconds (the firmware loop's clock and the
// clock of its log's mono_s column; virtual time in `--sim`), not the wall
// clock candump writes: canplayer only uses their differences. Because a
// received frame carries its arrival time, a frame that arrived while the
// loop was sending can be stamped a little earlier than the line before it.
//
// Contract: every wrapped bus is used from one thread (the loop: the ring has
// one producer). The recorder outlives its decorators' use and the decorators
// outlive their use by the firmware; wrap() and the constructor are start-up
// only (they allocate and throw, naming the file or the interface).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <span>
#include <string_view>
#include <vector>

#include "firmware/telemetry_log.hpp"
#include "hal/can_bus.hpp"
#include "hal/candump.hpp"
#include "hal/clock.hpp"

namespace cdpr {

// One ring slot: a frame, its time and its interface name.
struct CandumpRecord {
  std::int64_t time_ns = 0;
  CanFrame frame{};
  std::array<char, kCandumpIfaceMaxChars + 1> iface{};  // NUL-terminated
};

// The writer thread's format function: one candump line (no line end).
void write_candump_record(std::FILE* f, const CandumpRecord& r);

class CandumpRecorder;

class RecordingBus final : public CanBus {
 public:
  // Throws std::invalid_argument when `iface` is not a name canplayer takes
  // (1..15 characters, no space, '#', '(' or ')').
  RecordingBus(CanBus& inner, std::string_view iface, const Clock& clock, CandumpRecorder& recorder);

  [[nodiscard]] std::string_view name() const noexcept override { return inner_.name(); }
  [[nodiscard]] SendResult send(const CanFrame& frame) noexcept override;
  [[nodiscard]] std::size_t drain(std::span<TimedFrame> out) noexcept override;
  [[nodiscard]] bool receive(TimedFrame& out, std::int64_t deadline_ns) noexcept override;
  [[nodiscard]] BusState state() const noexcept override { return inner_.state(); }
  [[nodiscard]] const BusCounters& counters() const noexcept override { return inner_.counters(); }

  [[nodiscard]] CanBus& inner() const noexcept { return inner_; }
  [[nodiscard]] std::string_view iface() const noexcept { return std::string_view(record_.iface.data()); }

 private:
  void record(std::int64_t time_ns, const CanFrame& frame) noexcept;

  CanBus& inner_;
  const Clock& clock_;
  CandumpRecorder& recorder_;
  CandumpRecord record_{};  // the interface name, filled in once
};

class CandumpRecorder {
 public:
  // Rows of the ring: at 1 kHz with four drives on two buses about ten
  // frames a period, so 2^16 frames are 6 s of writer stall before a drop.
  static constexpr std::size_t kDefaultRingFrames = std::size_t{1} << 16;

  // Opens (truncates) `path`. wait_when_full: for runs on a virtual clock
  // only, where nothing is real time: a copy into a full ring waits for the
  // writer instead of being dropped.
  explicit CandumpRecorder(const std::filesystem::path& path, bool wait_when_full = false,
                           std::size_t ring_frames = kDefaultRingFrames);

  CandumpRecorder(const CandumpRecorder&) = delete;
  CandumpRecorder& operator=(const CandumpRecorder&) = delete;

  // A recording decorator of `bus`, owned by the recorder, named `iface` in
  // the log (default: bus.name()); `clock` (the loop's) stamps what it
  // sends. Start-up only; throws std::invalid_argument for a name canplayer
  // cannot take.
  CanBus& wrap(CanBus& bus, const Clock& clock, std::string_view iface = {});

  // The loop's call (through RecordingBus): false when the copy was dropped.
  bool push(const CandumpRecord& r) noexcept { return wait_when_full_ ? log_.push_wait(r) : log_.push(r); }

  // Writes what is still in the ring, closes the file; idempotent.
  // rows_written: lines in the file; rows_dropped: frames not recorded.
  TelemetryLogStats close() noexcept { return log_.close(); }
  [[nodiscard]] TelemetryLogStats stats() const noexcept { return log_.stats(); }
  [[nodiscard]] const std::filesystem::path& path() const noexcept { return log_.path(); }

 private:
  bool wait_when_full_;
  TelemetryLog<CandumpRecord> log_;
  std::vector<std::unique_ptr<RecordingBus>> buses_;
};

}  // namespace cdpr
