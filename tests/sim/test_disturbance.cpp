#include "sim/disturbance.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <numbers>
#include <stdexcept>

#include "eigen_testing.hpp"

namespace cdpr {
namespace {

using cdpr::testing::CompareMatrices;

TEST(Disturbance, DefaultIsZeroForceAndNoAddedMass) {
  const Disturbance d;
  EXPECT_TRUE(CompareMatrices(d.force_N(0.0), Vec3::Zero(), 0.0));
  EXPECT_TRUE(CompareMatrices(d.force_N(12.3), Vec3::Zero(), 0.0));
  EXPECT_EQ(d.added_mass_kg(100.0), 0.0);
  const Disturbance d2{DisturbanceParams{}};
  EXPECT_TRUE(CompareMatrices(d2.force_N(-4.0), Vec3::Zero(), 0.0));
}

TEST(Disturbance, PaperSinusoidIsQuarterNewtonSineOfTimeOnEachAxis) {
  const Disturbance d(DisturbanceParams::paper());
  for (double t : {0.0, 0.3, 1.0, std::numbers::pi / 2, 7.5, 20.0}) {
    EXPECT_TRUE(CompareMatrices(d.force_N(t), Vec3::Constant(0.25 * std::sin(t)), 1e-15)) << "t = " << t;
  }
  EXPECT_EQ(d.added_mass_kg(10.0), 0.0);
}

TEST(Disturbance, SinusoidUsesOmegaPhaseAndPerAxisAmplitudePlusConstant) {
  DisturbanceParams p;
  p.sinus_amplitude_N = Vec3(0.3, -0.2, 0.35);
  p.sinus_omega_rad_s = 1.7;
  p.sinus_phase_rad = 0.4;
  p.constant_N = Vec3(0.1, -0.1, -0.2);
  const Disturbance d(p);
  const double t = 2.25;
  const double s = std::sin(1.7 * t + 0.4);
  EXPECT_TRUE(CompareMatrices(d.force_N(t), Vec3(0.1 + 0.3 * s, -0.1 - 0.2 * s, -0.2 + 0.35 * s), 1e-15));
}

TEST(Disturbance, PayloadMassStepsUpAtPickupTime) {
  DisturbanceParams p;
  p.added_mass_kg = 0.5;
  p.pickup_time_s = 8.0;
  const Disturbance d(p);
  EXPECT_EQ(d.added_mass_kg(0.0), 0.0);
  EXPECT_EQ(d.added_mass_kg(7.999999), 0.0);
  EXPECT_EQ(d.added_mass_kg(8.0), 0.5);
  EXPECT_EQ(d.added_mass_kg(15.0), 0.5);
  EXPECT_TRUE(CompareMatrices(d.force_N(9.0), Vec3::Zero(), 0.0));  // mass only, no force
}

TEST(Disturbance, PayloadIsPutDownAfterItsHoldAndPickedUpAgainEveryPeriod) {
  DisturbanceParams p;
  p.added_mass_kg = 0.4;
  p.pickup_time_s = 10.0;
  p.payload_hold_s = 6.0;
  p.payload_period_s = 20.0;
  const Disturbance d(p);
  EXPECT_EQ(d.added_mass_kg(9.9), 0.0);
  EXPECT_EQ(d.added_mass_kg(10.0), 0.4);
  EXPECT_EQ(d.added_mass_kg(15.9), 0.4);
  EXPECT_EQ(d.added_mass_kg(16.1), 0.0);
  EXPECT_EQ(d.added_mass_kg(29.9), 0.0);
  EXPECT_EQ(d.added_mass_kg(30.1), 0.4);
  EXPECT_EQ(d.added_mass_kg(2010.5), 0.4);  // the 101st pickup
  EXPECT_EQ(d.added_mass_kg(2016.5), 0.0);
}

TEST(Disturbance, PayloadHoldWithoutPeriodPutsItDownOnce) {
  DisturbanceParams p;
  p.added_mass_kg = 0.4;
  p.pickup_time_s = 1.0;
  p.payload_hold_s = 2.0;
  const Disturbance d(p);
  EXPECT_EQ(d.added_mass_kg(2.0), 0.4);
  EXPECT_EQ(d.added_mass_kg(3.5), 0.0);
  EXPECT_EQ(d.added_mass_kg(1e4), 0.0);
}

TEST(Disturbance, RejectsAPayloadPeriodNotLongerThanItsHold) {
  DisturbanceParams p;
  p.added_mass_kg = 0.4;
  p.payload_period_s = 5.0;
  EXPECT_THROW(Disturbance{p}, std::invalid_argument);  // no hold
  p.payload_hold_s = 5.0;
  EXPECT_THROW(Disturbance{p}, std::invalid_argument);  // hold == period
  p.payload_hold_s = -1.0;
  p.payload_period_s = 0.0;
  EXPECT_THROW(Disturbance{p}, std::invalid_argument);
}

DisturbanceParams noise_params(std::uint64_t seed) {
  DisturbanceParams p;
  p.noise_std_N = 0.05;
  p.noise_hold_s = 0.01;
  p.noise_seed = seed;
  return p;
}

TEST(Disturbance, NoiseIsPiecewiseConstantOverHoldIntervals) {
  const Disturbance d(noise_params(7));
  const Vec3 a = d.force_N(0.1001);
  EXPECT_TRUE(CompareMatrices(d.force_N(0.1049), a, 0.0));
  EXPECT_TRUE(CompareMatrices(d.force_N(0.10999), a, 0.0));
  EXPECT_FALSE(CompareMatrices(d.force_N(0.1101), a, 0.0));
  EXPECT_FALSE(CompareMatrices(d.force_N(0.0999), a, 0.0));
}

TEST(Disturbance, NoiseIsDeterministicForASeedRegardlessOfCallOrder) {
  const Disturbance d1(noise_params(7));
  const Disturbance d2(noise_params(7));
  std::array<Vec3, 50> forward{};
  for (int k = 0; k < 50; ++k) forward[static_cast<std::size_t>(k)] = d1.force_N(0.0037 + 0.0131 * k);
  for (int k = 49; k >= 0; --k) {
    EXPECT_TRUE(CompareMatrices(d2.force_N(0.0037 + 0.0131 * k), forward[static_cast<std::size_t>(k)], 0.0));
  }
  // Negative times are valid intervals too.
  EXPECT_TRUE(CompareMatrices(d1.force_N(-0.5), d2.force_N(-0.5), 0.0));
}

TEST(Disturbance, NoiseDiffersForAnotherSeed) {
  const Disturbance a(noise_params(7));
  const Disturbance b(noise_params(8));
  int differing = 0;
  for (int k = 0; k < 100; ++k) {
    const double t = 0.005 + 0.01 * k;
    for (int axis = 0; axis < 3; ++axis) differing += a.force_N(t)(axis) != b.force_N(t)(axis) ? 1 : 0;
  }
  EXPECT_EQ(differing, 300);
}

TEST(Disturbance, NoiseHasZeroMeanAndConfiguredStdPerAxisAndUncorrelatedAxes) {
  const Disturbance d(noise_params(11));
  constexpr int kIntervals = 40000;
  Vec3 sum = Vec3::Zero(), sum_sq = Vec3::Zero();
  double sum_xy = 0.0, sum_lag = 0.0;
  double prev_x = 0.0;
  for (int k = 0; k < kIntervals; ++k) {
    const Vec3 f = d.force_N((k + 0.5) * 0.01);
    sum += f;
    sum_sq += f.cwiseProduct(f);
    sum_xy += f.x() * f.y();
    if (k > 0) sum_lag += f.x() * prev_x;
    prev_x = f.x();
  }
  const Vec3 mean = sum / kIntervals;
  const Vec3 stddev = (sum_sq / kIntervals - mean.cwiseProduct(mean)).cwiseSqrt();
  const double var = 0.05 * 0.05;
  for (int axis = 0; axis < 3; ++axis) {
    EXPECT_NEAR(mean(axis), 0.0, 4.0 * 0.05 / std::sqrt(kIntervals)) << "axis " << axis;
    EXPECT_NEAR(stddev(axis), 0.05, 0.02 * 0.05) << "axis " << axis;
  }
  EXPECT_NEAR(sum_xy / kIntervals / var, 0.0, 0.03);         // axes independent
  EXPECT_NEAR(sum_lag / (kIntervals - 1) / var, 0.0, 0.03);  // intervals independent
}

TEST(Disturbance, MemoisedForceIsBitIdenticalToPlainForce) {
  DisturbanceParams p = noise_params(3);
  p.sinus_amplitude_N = Vec3(0.25, 0.25, 0.25);
  p.sinus_omega_rad_s = 1.0;
  const Disturbance d(p);
  const Disturbance other(noise_params(4));
  NoiseMemo memo;
  for (int k = 0; k < 2000; ++k) {
    const double t = 1e-4 * k * 3.7;
    EXPECT_TRUE(CompareMatrices(d.force_N(t, memo), d.force_N(t), 0.0));
    // A memo filled by another disturbance is not reused for this one.
    if (k % 7 == 0) {
      EXPECT_TRUE(CompareMatrices(other.force_N(t, memo), other.force_N(t), 0.0));
    }
  }
}

TEST(Disturbance, ConstructorRejectsInvalidParameters) {
  DisturbanceParams p;
  p.noise_std_N = 0.1;  // noise without a hold interval
  EXPECT_THROW(Disturbance{p}, std::invalid_argument);
  p = {};
  p.added_mass_kg = -1.0;
  EXPECT_THROW(Disturbance{p}, std::invalid_argument);
  p = {};
  p.sinus_omega_rad_s = std::nan("");
  EXPECT_THROW(Disturbance{p}, std::invalid_argument);
}

}  // namespace
}  // namespace cdpr
