// Loop timing figures for the metrics JSON (winchctl --sim --realtime and
// winchctl --can): wake-up latency, period, receive-to-send latency.
#pragma once

#include "control/histogram.hpp"

namespace cdpr {

struct LatencyStats {
  double p50 = 0, p99 = 0, max = 0;
  long samples = 0;
};

struct LoopTiming {
  LatencyStats wakeup_latency_us{};  // wake-up minus deadline, every period (real clock only)
  LatencyStats period_us{};          // between consecutive wake-ups (real clock only)
  LatencyStats rx_to_tx_us{};        // end of frame drain to last torque frame sent, periods that sent torques
  long overruns = 0;                 // deadlines missed: a wake-up n periods late skips n deadlines
};

// Loops record their timings into fixed-memory histograms (no allocation,
// memory independent of the run's length) at this resolution.
inline constexpr double kLatencyUnit_us = 0.01;

// p50/p99 (nearest rank, within the histogram's 0.8 %) and the exact max.
// Zeros for an empty one.
[[nodiscard]] LatencyStats latency_stats(const LogHistogram& h) noexcept;

}  // namespace cdpr
