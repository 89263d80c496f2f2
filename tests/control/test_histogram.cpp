#include "control/histogram.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

namespace cdpr {
namespace {

double nearest_rank(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1))];
}

TEST(LogHistogram, EmptyReportsZeros) {
  const LogHistogram h(0.01);
  EXPECT_EQ(h.count(), 0u);
  EXPECT_EQ(h.quantile(0.5), 0.0);
  EXPECT_EQ(h.max(), 0.0);
}

TEST(LogHistogram, BucketsTileTheIntegersWithoutGapsOrOverlap) {
  for (std::size_t b = 0; b + 1 < LogHistogram::kBuckets; ++b) {
    ASSERT_EQ(LogHistogram::lower_edge(b) + LogHistogram::width(b), LogHistogram::lower_edge(b + 1)) << b;
    ASSERT_EQ(LogHistogram::bucket_of(LogHistogram::lower_edge(b)), b);
    ASSERT_EQ(LogHistogram::bucket_of(LogHistogram::lower_edge(b + 1) - 1), b);
  }
  // Bucket width is at most 1/kSub of its lower edge above the exact range.
  for (std::size_t b = 2 * LogHistogram::kSub; b < LogHistogram::kBuckets; ++b)
    ASSERT_LE(LogHistogram::width(b) * LogHistogram::kSub, LogHistogram::lower_edge(b)) << b;
}

TEST(LogHistogram, SmallValuesAreExactToOneUnit) {
  LogHistogram h(1.0);
  for (int v = 0; v < 100; ++v) h.record(static_cast<double>(v));
  EXPECT_EQ(h.quantile(0.5), 49.0);  // rank floor(0.5 * 99) = 49
  EXPECT_EQ(h.quantile(0.0), 0.0);
  EXPECT_EQ(h.quantile(1.0), 99.0);
  EXPECT_EQ(h.max(), 99.0);
}

TEST(LogHistogram, QuantilesOfASkewedSampleAreWithinOnePercentOfTheSortedSample) {
  std::mt19937_64 rng(20261213);
  std::lognormal_distribution<double> dist(std::log(50.0), 1.0);  // latencies in us, long tail
  std::vector<double> v;
  LogHistogram h(0.01);
  for (int i = 0; i < 200000; ++i) {
    const double x = dist(rng);
    v.push_back(x);
    h.record(x);
  }
  for (const double q : {0.01, 0.5, 0.9, 0.99, 0.999}) {
    const double exact = nearest_rank(v, q);
    EXPECT_NEAR(h.quantile(q), exact, exact / 128.0 + 2 * h.unit()) << "q " << q;
  }
  EXPECT_EQ(h.max(), *std::max_element(v.begin(), v.end()));
  EXPECT_EQ(h.min(), *std::min_element(v.begin(), v.end()));
}

TEST(LogHistogram, RejectsNanInfAndNegativeWithoutCountingThem) {
  LogHistogram h(1.0);
  h.record(std::numeric_limits<double>::quiet_NaN());
  h.record(std::numeric_limits<double>::infinity());
  h.record(-1.0);
  h.record(5.0);
  EXPECT_EQ(h.count(), 1u);
  EXPECT_EQ(h.rejected(), 3u);
  EXPECT_EQ(h.quantile(0.99), 5.0);
}

TEST(LogHistogram, HugeValuesSaturateIntoTheLastBucketWithAnExactMax) {
  LogHistogram h(1e-9);
  h.record(1.0);
  h.record(1e300);
  EXPECT_EQ(h.count(), 2u);
  EXPECT_EQ(h.max(), 1e300);
  EXPECT_LE(h.quantile(1.0), 1e300);
  EXPECT_NEAR(h.quantile(0.0), 1.0, 1.0 / 128.0);
}

TEST(LogHistogram, ResetForgetsEverything) {
  LogHistogram h(1.0);
  h.record(3.0);
  h.record(-3.0);
  h.reset();
  EXPECT_EQ(h.count(), 0u);
  EXPECT_EQ(h.rejected(), 0u);
  EXPECT_EQ(h.quantile(0.5), 0.0);
}

}  // namespace
}  // namespace cdpr
