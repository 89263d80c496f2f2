#include "firmware/periodic_loop.hpp"

#include <algorithm>

namespace cdpr {

PeriodicLoop::PeriodicLoop(Clock& clock, std::int64_t period_ns, std::int64_t first_deadline_ns,
                           bool record_timing) noexcept
    : clock_(clock),
      period_ns_(std::max<std::int64_t>(1, period_ns)),
      next_deadline_ns_(first_deadline_ns),
      record_timing_(record_timing) {}

PeriodicLoop::Wake PeriodicLoop::wait() noexcept {
  clock_.sleep_until(next_deadline_ns_);
  Wake w;
  w.now_ns = clock_.now_ns();
  w.latency_us = 1e-3 * static_cast<double>(w.now_ns - next_deadline_ns_);
  w.missed = std::max<std::int64_t>(0, (w.now_ns - next_deadline_ns_) / period_ns_);
  overruns_ += static_cast<long>(w.missed);
  w.deadline_ns = next_deadline_ns_ + w.missed * period_ns_;
  if (record_timing_) {
    wake_us_.record(w.latency_us);
    if (periods_ > 0) period_us_.record(1e-3 * static_cast<double>(w.now_ns - last_wake_ns_));
  }
  last_wake_ns_ = w.now_ns;
  ++periods_;
  next_deadline_ns_ = w.deadline_ns + period_ns_;
  return w;
}

}  // namespace cdpr
