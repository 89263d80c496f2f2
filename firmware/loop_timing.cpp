#include "firmware/loop_timing.hpp"

namespace cdpr {

LatencyStats latency_stats(const LogHistogram& h) noexcept {
  LatencyStats s;
  s.samples = static_cast<long>(h.count());
  if (h.count() == 0) return s;
  s.p50 = h.quantile(0.5);
  s.p99 = h.quantile(0.99);
  s.max = h.max();
  return s;
}

}  // namespace cdpr
