// Signed fractional powers: sig^a(x) = |x|^a sgn(x) (erratum 11 of the paper:
// x^(p/q) for negative x is the real odd root, which is exactly sig^(p/q)).
#pragma once

#include <cmath>

#include "control/types.hpp"

namespace cdpr {

[[nodiscard]] inline double sgn(double x) noexcept { return (x > 0.0) - (x < 0.0); }

[[nodiscard]] inline double sig(double x, double a) noexcept {
  return x == 0.0 ? 0.0 : std::copysign(std::pow(std::fabs(x), a), x);
}

// sig^a(x) for 0 < a < 1 with its slope bounded: below |x| = eps the chord
// eps^(a-1) x through (eps, eps^a). sig^a itself has an infinite slope at 0
// (an infinite gain on a noisy signal near zero); this one's slope is at
// most eps^(a-1), and it equals sig^a for |x| >= eps. eps <= 0: sig^a.
[[nodiscard]] inline double sig_linear_below(double x, double a, double eps) noexcept {
  if (!(eps > 0.0) || std::fabs(x) >= eps) return sig(x, a);
  return std::pow(eps, a - 1.0) * x;
}

// Saturation used as the boundary-layer switching function: sat(s/phi).
// phi <= 0 gives the pure signum.
[[nodiscard]] inline double sat(double s, double phi) noexcept {
  if (phi <= 0.0) return sgn(s);
  const double r = s / phi;
  return r > 1.0 ? 1.0 : (r < -1.0 ? -1.0 : r);
}

[[nodiscard]] inline Vec3 sig(const Vec3& x, double a) noexcept {
  return Vec3(sig(x.x(), a), sig(x.y(), a), sig(x.z(), a));
}

[[nodiscard]] inline Vec3 sig_linear_below(const Vec3& x, double a, double eps) noexcept {
  return Vec3(sig_linear_below(x.x(), a, eps), sig_linear_below(x.y(), a, eps), sig_linear_below(x.z(), a, eps));
}

[[nodiscard]] inline Vec3 sat(const Vec3& s, double phi) noexcept {
  return Vec3(sat(s.x(), phi), sat(s.y(), phi), sat(s.z(), phi));
}

}  // namespace cdpr
