// The fixed-rate loop's timing, written once for every loop that runs the
// firmware (winchctl --can on CLOCK_MONOTONIC, winchctl --sim on a virtual
// clock or, with --realtime, on CLOCK_MONOTONIC): absolute deadlines, so a
// late wake-up does not shift later periods; deadlines that passed while the
// loop slept are skipped and counted as overruns (as cyclictest counts them)
// instead of being run back to back, which would only burst stale torque
// frames onto the bus; the wake-up latency and the period between wake-ups
// go into fixed-memory histograms (control/histogram.hpp), whatever the
// run's length. No allocation after construction, no exceptions, no locks.
#pragma once

#include <cstdint>

#include "control/histogram.hpp"
#include "firmware/loop_timing.hpp"
#include "hal/clock.hpp"

namespace cdpr {

class PeriodicLoop {
 public:
  struct Wake {
    std::int64_t deadline_ns = 0;  // the period this wake-up runs (the latest deadline that has passed)
    std::int64_t now_ns = 0;       // the clock when the loop woke
    double latency_us = 0.0;       // now minus the deadline the loop slept to
    std::int64_t missed = 0;       // deadlines skipped: the wake-up was this many whole periods late
    [[nodiscard]] bool overran() const noexcept { return missed > 0; }
  };

  // The first deadline is first_deadline_ns; then every period_ns (> 0).
  // record_timing: fill the latency and period histograms (a real clock; on
  // a virtual one they would only show the simulation's own steps).
  PeriodicLoop(Clock& clock, std::int64_t period_ns, std::int64_t first_deadline_ns, bool record_timing) noexcept;

  // Sleeps until the next deadline and returns the period to run.
  [[nodiscard]] Wake wait() noexcept;

  [[nodiscard]] std::int64_t period_ns() const noexcept { return period_ns_; }
  [[nodiscard]] std::int64_t next_deadline_ns() const noexcept { return next_deadline_ns_; }
  [[nodiscard]] long overruns() const noexcept { return overruns_; }
  [[nodiscard]] long periods() const noexcept { return periods_; }
  [[nodiscard]] const LogHistogram& wakeup_latency_us() const noexcept { return wake_us_; }
  [[nodiscard]] const LogHistogram& period_us() const noexcept { return period_us_; }

 private:
  Clock& clock_;
  std::int64_t period_ns_;
  std::int64_t next_deadline_ns_;
  bool record_timing_;
  std::int64_t last_wake_ns_ = 0;
  long overruns_ = 0;
  long periods_ = 0;
  LogHistogram wake_us_{kLatencyUnit_us};
  LogHistogram period_us_{kLatencyUnit_us};
};

}  // namespace cdpr
