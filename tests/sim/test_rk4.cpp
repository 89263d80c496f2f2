// The one RK4 step both plants use: its stages and weights.
#include "sim/rk4.hpp"

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cmath>

namespace cdpr {
namespace {

using State2 = Eigen::Matrix<double, 2, 1>;

TEST(Rk4Step, LinearSystemGainsTheFourthOrderTaylorFactor) {
  // x' = lambda x: one step multiplies x by 1 + z + z^2/2 + z^3/6 + z^4/24, z = lambda h.
  const double lambda = -3.0, h = 0.1, z = lambda * h;
  State2 x(1.0, -2.0);
  rk4_step(x, h, 0, 0, 0, [lambda](const State2& s, int) -> State2 { return lambda * s; });
  const double factor = 1.0 + z + z * z / 2.0 + z * z * z / 6.0 + z * z * z * z / 24.0;
  EXPECT_NEAR(x(0), factor, 1e-15);
  EXPECT_NEAR(x(1), -2.0 * factor, 1e-15);
}

TEST(Rk4Step, StageInputsAreWeightedOneFourOneAsSimpson) {
  // x' = u(stage): start, middle and end inputs weighted h/6 (1, 4, 1).
  const double h = 0.5;
  State2 x(0.0, 10.0);
  rk4_step(x, h, 1.0, 2.0, 7.0, [](const State2&, double u) -> State2 { return State2(u, -u); });
  const double simpson = h / 6.0 * (1.0 + 4.0 * 2.0 + 7.0);
  EXPECT_DOUBLE_EQ(x(0), simpson);
  EXPECT_DOUBLE_EQ(x(1), 10.0 - simpson);
}

TEST(Rk4Step, IsExactForACubicInTime) {
  // x = (t^3, t): x' = (3 t^2, 1) through the state's second component (t).
  const double h = 0.3;
  State2 x(8.0, 2.0);  // t = 2
  rk4_step(x, h, 0, 0, 0, [](const State2& s, int) -> State2 { return State2(3.0 * s(1) * s(1), 1.0); });
  EXPECT_NEAR(x(0), std::pow(2.3, 3), 1e-13);
  EXPECT_NEAR(x(1), 2.3, 1e-15);
}

}  // namespace
}  // namespace cdpr
