#include "firmware/loop_timing.hpp"

#include <algorithm>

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

LatencyStats latency_stats(std::vector<double>& v) {
  LatencyStats s;
  s.samples = static_cast<long>(v.size());
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  auto at = [&v](double q) { return v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1))]; };
  s.p50 = at(0.5);
  s.p99 = at(0.99);
  s.max = v.back();
  return s;
}

}  // namespace cdpr
