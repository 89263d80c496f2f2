#include "sim/disturbance.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace cdpr {
namespace {

// SplitMix64 finaliser (Steele, Lea, Flood 2014): a good 64-bit mixer.
[[nodiscard]] constexpr std::uint64_t mix64(std::uint64_t x) noexcept {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

// Uniform in [-1, 1) from 53 random bits.
[[nodiscard]] constexpr double to_signed_unit(std::uint64_t bits) noexcept {
  return static_cast<double>(bits >> 11) * 0x1.0p-52 - 1.0;
}

// Standard normal value for (key, axis): Marsaglia's polar method on the
// SplitMix64 stream seeded by (key, axis). Rejection succeeds with
// probability pi/4 per attempt; after 64 failed attempts (probability
// ~1e-43) the value is 0.
[[nodiscard]] double standard_normal(std::uint64_t key, std::uint64_t axis) noexcept {
  std::uint64_t s = mix64(key + 0xd1b54a32d192ed03ULL * (axis + 1));
  for (int attempt = 0; attempt < 64; ++attempt) {
    const double u = to_signed_unit(s = mix64(s));
    const double v = to_signed_unit(s = mix64(s));
    const double r2 = u * u + v * v;
    if (r2 > 0.0 && r2 < 1.0) return u * std::sqrt(-2.0 * std::log(r2) / r2);
  }
  return 0.0;
}

void require(bool ok, const char* what) {
  if (!ok) throw std::invalid_argument(std::string("DisturbanceParams: ") + what);
}

}  // namespace

DisturbanceParams DisturbanceParams::paper() noexcept {
  DisturbanceParams p;
  p.sinus_amplitude_N = Vec3::Constant(0.25);
  p.sinus_omega_rad_s = 1.0;
  p.sinus_phase_rad = 0.0;
  return p;
}

Disturbance::Disturbance(const DisturbanceParams& params) : params_(params) {
  require(params.sinus_amplitude_N.allFinite() && std::isfinite(params.sinus_omega_rad_s) &&
              std::isfinite(params.sinus_phase_rad),
          "sinusoid parameters must be finite");
  require(params.constant_N.allFinite(), "constant_N must be finite");
  require(std::isfinite(params.added_mass_kg) && params.added_mass_kg >= 0.0, "added_mass_kg must be finite and >= 0");
  require(std::isfinite(params.pickup_time_s), "pickup_time_s must be finite");
  require(std::isfinite(params.payload_hold_s) && params.payload_hold_s >= 0.0,
          "payload_hold_s must be finite and >= 0");
  require(std::isfinite(params.payload_period_s) && params.payload_period_s >= 0.0,
          "payload_period_s must be finite and >= 0");
  require(params.payload_period_s == 0.0 ||
              (params.payload_hold_s > 0.0 && params.payload_period_s > params.payload_hold_s),
          "payload_period_s needs 0 < payload_hold_s < payload_period_s");
  require(std::isfinite(params.noise_std_N) && params.noise_std_N >= 0.0, "noise_std_N must be finite and >= 0");
  if (params.noise_std_N > 0.0) {
    require(std::isfinite(params.noise_hold_s) && params.noise_hold_s > 0.0,
            "noise_hold_s must be > 0 when noise_std_N > 0");
  }
  has_sinus_ = !params.sinus_amplitude_N.isZero(0.0);
  has_noise_ = params.noise_std_N > 0.0;
  inv_noise_hold_per_s_ = has_noise_ ? 1.0 / params.noise_hold_s : 0.0;
}

std::int64_t Disturbance::noise_interval(double t_s) const noexcept {
  const double k = std::floor(t_s * inv_noise_hold_per_s_);
  // Clamp keeps the cast defined for absurd times (and maps NaN to 0).
  return (k > -9e18 && k < 9e18) ? static_cast<std::int64_t>(k) : 0;
}

Vec3 Disturbance::unit_normal(std::int64_t interval) const noexcept {
  const std::uint64_t key = mix64(mix64(params_.noise_seed) ^ static_cast<std::uint64_t>(interval));
  return {standard_normal(key, 0), standard_normal(key, 1), standard_normal(key, 2)};
}

Vec3 Disturbance::noise_N(double t_s) const noexcept {
  if (!has_noise_) return Vec3::Zero();
  return params_.noise_std_N * unit_normal(noise_interval(t_s));
}

Vec3 Disturbance::deterministic_part_N(double t_s) const noexcept {
  Vec3 f = params_.constant_N;
  if (has_sinus_) f += params_.sinus_amplitude_N * std::sin(params_.sinus_omega_rad_s * t_s + params_.sinus_phase_rad);
  return f;
}

Vec3 Disturbance::force_N(double t_s) const noexcept {
  Vec3 f = deterministic_part_N(t_s);
  if (has_noise_) f += noise_N(t_s);
  return f;
}

Vec3 Disturbance::force_N(double t_s, NoiseMemo& memo) const noexcept {
  Vec3 f = deterministic_part_N(t_s);
  if (has_noise_) {
    const std::int64_t k = noise_interval(t_s);
    if (!memo.valid || memo.interval != k || memo.seed != params_.noise_seed || memo.hold_s != params_.noise_hold_s) {
      memo.unit_normal = unit_normal(k);
      memo.interval = k;
      memo.seed = params_.noise_seed;
      memo.hold_s = params_.noise_hold_s;
      memo.valid = true;
    }
    f += params_.noise_std_N * memo.unit_normal;
  }
  return f;
}

double Disturbance::added_mass_kg(double t_s) const noexcept {
  if (!(t_s >= params_.pickup_time_s)) return 0.0;
  double since_s = t_s - params_.pickup_time_s;
  if (params_.payload_period_s > 0.0) since_s = std::fmod(since_s, params_.payload_period_s);
  return (params_.payload_hold_s == 0.0 || since_s < params_.payload_hold_s) ? params_.added_mass_kg : 0.0;
}

}  // namespace cdpr
