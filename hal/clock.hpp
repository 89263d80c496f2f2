// Clocks for the fixed-rate loop. The loop sleeps to absolute deadlines, so
// a late wake-up does not shift every later period (no drift).
//   MonotonicClock: CLOCK_MONOTONIC, clock_nanosleep(TIMER_ABSTIME)
//   VirtualClock:   time that the simulation advances; sleep_until() jumps
#pragma once

#include <cstdint>

namespace cdpr {

class Clock {
 public:
  virtual ~Clock() = default;
  [[nodiscard]] virtual std::int64_t now_ns() const noexcept = 0;
  // Returns at or after deadline_ns (never blocks for a deadline in the past).
  virtual void sleep_until(std::int64_t deadline_ns) noexcept = 0;
};

// CLOCK_MONOTONIC now (vDSO: no system call); shared by every process on the host.
[[nodiscard]] std::int64_t monotonic_now_ns() noexcept;

class MonotonicClock final : public Clock {
 public:
  [[nodiscard]] std::int64_t now_ns() const noexcept override;
  void sleep_until(std::int64_t deadline_ns) noexcept override;
};

class VirtualClock final : public Clock {
 public:
  explicit VirtualClock(std::int64_t start_ns = 0) noexcept : now_ns_(start_ns) {}
  [[nodiscard]] std::int64_t now_ns() const noexcept override { return now_ns_; }
  void sleep_until(std::int64_t deadline_ns) noexcept override {
    if (deadline_ns > now_ns_) now_ns_ = deadline_ns;
  }
  void advance_ns(std::int64_t dt_ns) noexcept { now_ns_ += dt_ns; }

 private:
  std::int64_t now_ns_;
};

}  // namespace cdpr
