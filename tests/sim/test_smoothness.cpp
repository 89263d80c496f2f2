// Tension smoothness figures (sim/smoothness.hpp) against hand-computed
// signals: ripple (RMS about a 51-sample centred moving average at 1 kHz)
// and HF share (power of T - mean(T) strictly above 10 Hz).
#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <numbers>
#include <random>
#include <vector>

#include "sim/smoothness.hpp"

#include "alloc_counter.hpp"  // last: it replaces malloc

namespace cdpr {
namespace {

constexpr double kFs = 1000.0;
constexpr double kPi = std::numbers::pi;

std::vector<double> sampled(std::size_t n, double fs, auto f) {
  std::vector<double> x(n);
  for (std::size_t k = 0; k < n; ++k) x[k] = f(static_cast<double>(k) / fs);
  return x;
}

// The HF share by the definition, with an O(N^2) DFT.
double naive_hf_share(const std::vector<double>& x, double fs) {
  const std::size_t n = x.size();
  double mean = 0.0;
  for (double v : x) mean += v / static_cast<double>(n);
  double total = 0.0, high = 0.0;
  for (std::size_t k = 1; k < n; ++k) {
    std::complex<double> X = 0.0;
    for (std::size_t m = 0; m < n; ++m)
      X += (x[m] - mean) * std::polar(1.0, -2.0 * kPi * static_cast<double>((k * m) % n) / static_cast<double>(n));
    total += std::norm(X);
    if (static_cast<double>(std::min(k, n - k)) * fs / static_cast<double>(n) > 10.0) high += std::norm(X);
  }
  return high / total;
}

TEST(Smoothness, SamplesPerPeriodAreAtMostOneMillisecondApart) {
  EXPECT_EQ(tension_samples_per_period(1e-3), 1);
  EXPECT_EQ(tension_samples_per_period(1.0 / 1000.0), 1);
  EXPECT_EQ(tension_samples_per_period(1.0 / 2000.0), 1);
  EXPECT_EQ(tension_samples_per_period(1.0 / 500.0), 2);
  EXPECT_EQ(tension_samples_per_period(1.0 / 250.0), 4);
  EXPECT_EQ(tension_samples_per_period(1.0 / 300.0), 4);  // 1200 Hz
  EXPECT_EQ(tension_samples_per_period(1.0 / 100.0), 10);
  EXPECT_EQ(ripple_half_window(1000.0), 25);  // 51 samples: 50 ms
  EXPECT_EQ(ripple_half_window(2000.0), 50);
}

TEST(Smoothness, AConstantHasNoRippleAndAnHfShareOfZero) {
  const std::vector<double> x(2000, 12.3456789);
  EXPECT_EQ(tension_ripple_N(x, kFs), 0.0);
  EXPECT_EQ(tension_hf_share(x, kFs), 0.0);  // zero variance: 0, not NaN
}

TEST(Smoothness, AFiveHertzSineHasNoHighFrequencyPower) {
  const auto x = sampled(2000, kFs, [](double t) { return 10.0 + 2.0 * std::sin(2 * kPi * 5 * t); });
  EXPECT_LT(tension_hf_share(x, kFs), 1e-12);
}

TEST(Smoothness, AFiftyHertzSineIsAllHighFrequencyWithTheRippleOfA51SampleAverage) {
  const double a = 1.5, w = 2 * kPi * 50 / kFs;  // 20 samples a period
  const auto x = sampled(1000, kFs, [&](double t) { return 20.0 + a * std::sin(2 * kPi * 50 * t); });
  EXPECT_NEAR(tension_hf_share(x, kFs), 1.0, 1e-12);
  // The centred 51-sample mean of a sin(w n) is a sin(w n) D / 51, D =
  // sum_{j=-25}^{25} cos(w j) = sin(51 w / 2) / sin(w / 2); the residual
  // a sin(w n) (1 - D / 51) over n = 25..974 (95 periods of sin^2) has RMS
  // a (1 - D / 51) / sqrt 2.
  const double D = std::sin(51 * w / 2) / std::sin(w / 2);
  EXPECT_NEAR(D, 6.3138, 1e-4);
  EXPECT_NEAR(tension_ripple_N(x, kFs), a * (1 - D / 51) / std::sqrt(2.0), 1e-12);
}

TEST(Smoothness, TwoSinesSplitTheirPowerAtTenHertz) {
  const double a = 3.0, b = 0.5;  // 2 Hz (2 periods in 1 s) and 100 Hz
  const auto x = sampled(1000, kFs, [&](double t) {
    return 15.0 + a * std::sin(2 * kPi * 2 * t) + b * std::sin(2 * kPi * 100 * t + 0.3);
  });
  EXPECT_NEAR(tension_hf_share(x, kFs), b * b / (a * a + b * b), 1e-12);
}

TEST(Smoothness, ABinAtExactlyTenHertzIsNotHighFrequency) {
  const auto at10 = sampled(1000, kFs, [](double t) { return std::sin(2 * kPi * 10 * t); });
  const auto at11 = sampled(1000, kFs, [](double t) { return std::sin(2 * kPi * 11 * t); });
  EXPECT_LT(tension_hf_share(at10, kFs), 1e-12);
  EXPECT_NEAR(tension_hf_share(at11, kFs), 1.0, 1e-12);
}

TEST(Smoothness, AnAlternatingSquareWaveHasTheRippleComputedByHand) {
  // x_n = +-a alternating: a 51-sample window centred on n holds 25 samples
  // of x_n's sign (the even offsets -24..24) and 26 of the other (the odd
  // offsets -25..25), so its mean is -x_n / 51 and the residual x_n 52 / 51
  // everywhere.
  const double a = 0.8;
  std::vector<double> x(500);
  for (std::size_t n = 0; n < x.size(); ++n) x[n] = 10.0 + (n % 2 == 0 ? a : -a);
  EXPECT_NEAR(tension_ripple_N(x, kFs), a * 52.0 / 51.0, 1e-12);
  EXPECT_NEAR(tension_hf_share(x, kFs), 1.0, 1e-12);  // all at 500 Hz
}

TEST(Smoothness, TheRippleIsEvaluatedOnlyWhereTheWholeAverageFits) {
  std::vector<double> x(50, 1.0);
  EXPECT_TRUE(std::isnan(tension_ripple_N(x, kFs)));  // shorter than 51 samples
  x.assign(51, 0.0);
  x[25] = 51.0;  // one value: x_25 - mean = 51 - 1
  EXPECT_DOUBLE_EQ(tension_ripple_N(x, kFs), 50.0);
  x[0] = 1e6;  // only within the one window: mean moves by 1e6 / 51
  EXPECT_NEAR(tension_ripple_N(x, kFs), std::abs(51.0 - (51.0 + 1e6) / 51.0), 1e-9);
  EXPECT_TRUE(std::isnan(tension_hf_share(std::vector<double>(1, 3.0), kFs)));
}

TEST(Smoothness, TheWholeWindowOfAnyLengthIsTransformedExactly) {
  // 997 samples (a prime): the chirp-z DFT against the O(N^2) definition.
  std::mt19937_64 rng(7);
  std::normal_distribution<double> g(0.0, 1.0);
  std::vector<double> x(997);
  double lp = 0.0;
  for (double& v : x) v = 12.0 + (lp = 0.97 * lp + g(rng));  // mostly low-frequency
  const double hf = tension_hf_share(x, kFs);
  EXPECT_GT(hf, 0.01);
  EXPECT_LT(hf, 0.99);
  EXPECT_NEAR(hf, naive_hf_share(x, kFs), 1e-10);
}

TEST(Smoothness, PerCableFiguresTheWorstAndANonFiniteCable) {
  std::vector<Vec4> s(1000);
  for (std::size_t n = 0; n < s.size(); ++n) {
    const double t = static_cast<double>(n) / kFs;
    s[n] = Vec4(10.0, 10.0 + std::sin(2 * kPi * 5 * t), 10.0 + std::sin(2 * kPi * 50 * t), 10.0 + (n % 2 ? 1 : -1));
  }
  TensionSmoothness f = tension_smoothness(s, kFs);
  EXPECT_EQ(f.ripple_N(0), 0.0);
  EXPECT_NEAR(f.hf_share(2), 1.0, 1e-12);
  EXPECT_NEAR(f.worst_ripple_N, 52.0 / 51.0, 1e-12);  // the square wave
  EXPECT_NEAR(f.worst_hf_share, 1.0, 1e-12);
  s[500](1) = std::nan("");
  f = tension_smoothness(s, kFs);
  EXPECT_TRUE(std::isnan(f.ripple_N(1)));
  EXPECT_TRUE(std::isnan(f.hf_share(1)));
  EXPECT_TRUE(std::isnan(f.worst_ripple_N));
  EXPECT_TRUE(std::isnan(f.worst_hf_share));
  EXPECT_EQ(f.ripple_N(0), 0.0);
}

TEST(Smoothness, TheStoreAllocatesNothingWhenAddingAndCountsWhatItCannotHold) {
  TensionSampleStore store(kFs, 100);
  {
    testing::AllocationWindow w;
    for (int k = 0; k < 150; ++k) store.add(Vec4::Constant(1.0 + k % 2), Vec4::Constant(2.0));
    EXPECT_EQ(w.stop(), 0);
  }
  EXPECT_EQ(store.size(), 100u);
  EXPECT_EQ(store.over_capacity(), 50);
  EXPECT_NEAR(store.commanded().worst_ripple_N, 52.0 / 51.0 * 0.5, 1e-7);
  EXPECT_EQ(store.true_tensions().worst_ripple_N, 0.0);
  EXPECT_EQ(store.true_tensions().worst_hf_share, 0.0);
}

}  // namespace
}  // namespace cdpr
