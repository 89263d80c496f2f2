// A fixed-memory histogram of non-negative values (latencies, step times):
// record() is O(1), allocates nothing and never fails, so a loop can keep one
// for hours and its memory stays what it was at start-up. Quantiles come out
// with a bounded relative error instead of from a stored sample.
//
// Layout (log-linear, as HdrHistogram): a value v is first quantised to an
// integer u = floor(v / unit) (unit: the resolution the caller wants, e.g.
// 0.01 us). u < 2 kSub is its own bucket (exact). Above, each octave
// [2^e, 2^(e+1)) is split into kSub equal buckets, so a bucket is at most
// 1 / kSub of its lower edge wide and a quantile read at the bucket's
// midpoint is within 1 / (2 kSub) (0.8 %) of a value in it, plus one unit.
// Values past the last octave land in the last bucket; max() stays exact.
#pragma once

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstddef>
#include <cstdint>

namespace cdpr {

class LogHistogram {
 public:
  static constexpr int kSubBits = 6;
  static constexpr std::uint64_t kSub = std::uint64_t{1} << kSubBits;  // buckets per octave
  static constexpr int kOctaves = 40;                                  // u up to 2^(kSubBits + kOctaves + 1)
  static constexpr std::size_t kBuckets = 2 * kSub + static_cast<std::size_t>(kOctaves) * kSub;

  // unit > 0 and finite (otherwise 1).
  explicit LogHistogram(double unit = 1.0) noexcept
      : unit_(unit > 0.0 && std::isfinite(unit) ? unit : 1.0), inv_unit_(1.0 / unit_) {}

  // Counts v; NaN, infinite and negative values are counted in rejected()
  // and otherwise ignored.
  void record(double v) noexcept {
    if (!(v >= 0.0) || !std::isfinite(v)) {
      ++rejected_;
      return;
    }
    const double scaled = v * inv_unit_;
    constexpr double kTop = 18446744073709549568.0;  // largest double below 2^64
    const std::uint64_t u = scaled < kTop ? static_cast<std::uint64_t>(scaled) : ~std::uint64_t{0};
    ++counts_[bucket_of(u)];
    if (count_ == 0 || v < min_) min_ = v;
    if (count_ == 0 || v > max_) max_ = v;
    ++count_;
  }

  void reset() noexcept {
    counts_.fill(0);
    count_ = 0;
    rejected_ = 0;
    min_ = max_ = 0.0;
  }

  [[nodiscard]] std::uint64_t count() const noexcept { return count_; }
  [[nodiscard]] std::uint64_t rejected() const noexcept { return rejected_; }
  [[nodiscard]] double min() const noexcept { return min_; }  // 0 when empty
  [[nodiscard]] double max() const noexcept { return max_; }  // 0 when empty
  [[nodiscard]] double unit() const noexcept { return unit_; }

  // Nearest rank: the value of 0-based rank floor(q (n - 1)) of the sorted
  // sample (q clamped to [0, 1]), read at its bucket's midpoint and clamped
  // to [min, max]. 0 for an empty histogram.
  [[nodiscard]] double quantile(double q) const noexcept {
    if (count_ == 0) return 0.0;
    const double qc = std::clamp(std::isnan(q) ? 0.0 : q, 0.0, 1.0);
    const auto rank = static_cast<std::uint64_t>(qc * static_cast<double>(count_ - 1));
    std::uint64_t seen = 0;
    for (std::size_t b = 0; b < kBuckets; ++b) {
      seen += counts_[b];
      if (seen > rank) {
        const double lo = static_cast<double>(lower_edge(b));
        const double hi = static_cast<double>(lower_edge(b) + width(b));  // exclusive
        const double mid = b < 2 * kSub ? lo : 0.5 * (lo + hi);
        return std::clamp(mid * unit_, min_, max_);
      }
    }
    return max_;
  }

  // Bucket arithmetic, public for tests.
  [[nodiscard]] static constexpr std::size_t bucket_of(std::uint64_t u) noexcept {
    if (u < 2 * kSub) return static_cast<std::size_t>(u);
    const int msb = 63 - std::countl_zero(u);
    const int shift = msb - kSubBits;  // >= 1
    if (shift > kOctaves) return kBuckets - 1;
    const std::uint64_t sub = (u >> shift) - kSub;  // 0 .. kSub - 1
    return static_cast<std::size_t>(2 * kSub + static_cast<std::uint64_t>(shift - 1) * kSub + sub);
  }
  [[nodiscard]] static constexpr std::uint64_t lower_edge(std::size_t b) noexcept {
    if (b < 2 * kSub) return b;
    const std::uint64_t rel = b - 2 * kSub;
    const int shift = static_cast<int>(rel / kSub) + 1;
    return (kSub + rel % kSub) << shift;
  }
  [[nodiscard]] static constexpr std::uint64_t width(std::size_t b) noexcept {
    if (b < 2 * kSub) return 1;
    return std::uint64_t{1} << (static_cast<int>((b - 2 * kSub) / kSub) + 1);
  }

 private:
  double unit_;
  double inv_unit_;
  std::array<std::uint64_t, kBuckets> counts_{};
  std::uint64_t count_ = 0;
  std::uint64_t rejected_ = 0;
  double min_ = 0.0;
  double max_ = 0.0;
};

}  // namespace cdpr
