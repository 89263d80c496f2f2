// Every law's gains, written once: one constexpr table per gains struct
// (control/controller.hpp) gives each gain's YAML key, its member, the
// values it may take, the range the tuner searches and its unit. The rig
// file reader (loader/), the gains file writer and the tuner (sim/compare)
// all iterate these tables; nothing else lists the gains.
//
// Pure: no I/O, no allocation; start-up code reads it, the loop never does.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>
#include <tuple>

#include "control/controller.hpp"
#include "control/interval.hpp"

namespace cdpr {

// The values a gain may take: inside `range`, and if `odd_integer`, an odd
// integer (p, q of the terminal surfaces: real odd roots of negative numbers).
struct GainBound {
  Interval range;
  bool odd_integer = false;
};

inline constexpr GainBound kPositive{Interval::above(0.0)};
inline constexpr GainBound kNonNegative{Interval::at_least(0.0)};
inline constexpr GainBound kPositiveOddInteger{Interval::closed(1.0, 1e6), true};

// What `winchsim tune` samples: kFixed gains keep their value; kLog ones are
// drawn log-uniformly in [lo, hi] (then refined in log space, clamped to it).
enum class TuneScale : std::uint8_t { kFixed, kLog };

struct GainTuning {
  double lo = 0.0;
  double hi = 0.0;
  TuneScale scale = TuneScale::kFixed;
};

inline constexpr GainTuning kFixed{};
[[nodiscard]] constexpr GainTuning log_uniform(double lo, double hi) noexcept { return {lo, hi, TuneScale::kLog}; }

template <class Gains>
struct GainSpec {
  std::string_view key;  // YAML key in the law's `controllers:` section
  double Gains::*member;
  GainBound bound;
  GainTuning tuning;
  std::string_view unit;  // SI; "1": dimensionless; "": depends on the exponents
  // Only a law with an observer uses it (NftsmcGains::rho_kg_per_s under
  // `nftsmc`): still read, but neither written nor tuned there.
  bool observer_only = false;
};

// The rows of a nonsingular terminal sliding surface law (do-nftsmc, nftsmc,
// paper: the same surface and switching term), first in its table.
template <class Gains>
[[nodiscard]] constexpr std::array<GainSpec<Gains>, 7> nftsm_surface_gains() noexcept {
  return {{
      {"alpha", &Gains::alpha, kPositive, log_uniform(0.1, 30.0), ""},
      {"beta", &Gains::beta, kPositive, log_uniform(0.5, 1000.0), ""},
      {"gamma", &Gains::gamma, kPositive, kFixed, "1"},
      {"p", &Gains::p, kPositiveOddInteger, kFixed, "1"},
      {"q", &Gains::q, kPositiveOddInteger, kFixed, "1"},
      {"k_switch_mps2", &Gains::k_switch_mps2, kNonNegative, log_uniform(0.01, 20.0), "m/s^2"},
      {"boundary_layer", &Gains::boundary_layer, kNonNegative, log_uniform(1e-4, 0.1), "m"},
  }};
}

template <class T, std::size_t N, std::size_t M>
[[nodiscard]] constexpr std::array<T, N + M> join_rows(const std::array<T, N>& a, const std::array<T, M>& b) noexcept {
  std::array<T, N + M> out{};
  for (std::size_t i = 0; i < N; ++i) out[i] = a[i];
  for (std::size_t i = 0; i < M; ++i) out[N + i] = b[i];
  return out;
}

inline constexpr auto kNftsmcGainTable = join_rows(
    nftsm_surface_gains<NftsmcGains>(),
    std::array<GainSpec<NftsmcGains>, 3>{{
        {"k_linear_per_s2", &NftsmcGains::k_linear_per_s2, kNonNegative, log_uniform(0.1, 3000.0), "1/s^2"},
        {"rho_kg_per_s", &NftsmcGains::rho_kg_per_s, kNonNegative, log_uniform(0.5, 300.0), "kg/s", true},
        {"velocity_linear_mps", &NftsmcGains::velocity_linear_mps, kNonNegative, log_uniform(1e-5, 0.3), "m/s"},
    }});

inline constexpr auto kPaperGainTable =
    join_rows(nftsm_surface_gains<PaperGains>(),
              std::array<GainSpec<PaperGains>, 2>{{
                  {"xi_floor_mps", &PaperGains::xi_floor_mps, kPositive, kFixed, "m/s"},
                  {"rho_kg_per_s", &PaperGains::rho_kg_per_s, kNonNegative, log_uniform(0.5, 300.0), "kg/s"},
              }});

inline constexpr std::array<GainSpec<FtsmcGains>, 8> kFtsmcGainTable{{
    {"a_per_s", &FtsmcGains::a_per_s, kPositive, log_uniform(0.3, 100.0), "1/s"},
    {"b", &FtsmcGains::b, kPositive, log_uniform(0.1, 100.0), ""},
    {"p", &FtsmcGains::p, kPositiveOddInteger, kFixed, "1"},
    {"q", &FtsmcGains::q, kPositiveOddInteger, kFixed, "1"},
    {"k_switch_mps2", &FtsmcGains::k_switch_mps2, kNonNegative, log_uniform(0.01, 20.0), "m/s^2"},
    {"boundary_layer", &FtsmcGains::boundary_layer, kNonNegative, log_uniform(1e-4, 1.0), "m/s"},
    {"k_linear_per_s", &FtsmcGains::k_linear_per_s, kNonNegative, log_uniform(0.3, 300.0), "1/s"},
    {"e_floor_m", &FtsmcGains::e_floor_m, kPositive, kFixed, "m"},
}};

inline constexpr std::array<GainSpec<PdGains>, 2> kPdGainTable{{
    {"kp_per_s2", &PdGains::kp_per_s2, kPositive, log_uniform(1.0, 1e5), "1/s^2"},
    {"kd_per_s", &PdGains::kd_per_s, kPositive, log_uniform(0.3, 1000.0), "1/s"},
}};

// The constraint between a surface's exponents, on the final values:
//   kNonsingularTerminal (paper, nftsmc, do-nftsmc): 1 < p/q < 2, 1 + gamma > p/q
//   kTerminal (ftsmc): q/p < 1
enum class ExponentRule : std::uint8_t { kNone, kNonsingularTerminal, kTerminal };

// One law's section of `controllers:` (its YAML name is controller_name(kind)).
template <class Gains>
struct GainSection {
  ControllerKind kind;
  Gains ControllerGains::*member;
  std::span<const GainSpec<Gains>> gains;
  bool has_observer;
  ExponentRule rule = ExponentRule::kNone;
  double Gains::*p = nullptr;  // the exponents the rule reads
  double Gains::*q = nullptr;
  double Gains::*gamma = nullptr;

  [[nodiscard]] constexpr bool uses(const GainSpec<Gains>& g) const noexcept {
    return has_observer || !g.observer_only;
  }
};

// The sections in file order (the reader lists them in this order).
inline constexpr std::tuple kGainSections{
    GainSection<NftsmcGains>{ControllerKind::kDoNftsmc, &ControllerGains::do_nftsmc, kNftsmcGainTable, true,
                             ExponentRule::kNonsingularTerminal, &NftsmcGains::p, &NftsmcGains::q, &NftsmcGains::gamma},
    GainSection<NftsmcGains>{ControllerKind::kNftsmc, &ControllerGains::nftsmc, kNftsmcGainTable, false,
                             ExponentRule::kNonsingularTerminal, &NftsmcGains::p, &NftsmcGains::q, &NftsmcGains::gamma},
    GainSection<PaperGains>{ControllerKind::kPaper, &ControllerGains::paper, kPaperGainTable, true,
                            ExponentRule::kNonsingularTerminal, &PaperGains::p, &PaperGains::q, &PaperGains::gamma},
    GainSection<FtsmcGains>{ControllerKind::kFtsmc, &ControllerGains::ftsmc, kFtsmcGainTable, false,
                            ExponentRule::kTerminal, &FtsmcGains::p, &FtsmcGains::q},
    GainSection<PdGains>{ControllerKind::kPd, &ControllerGains::pd, kPdGainTable, false},
};

// f(section) for every section, in file order.
template <class F>
constexpr void for_each_gain_section(F&& f) {
  std::apply([&f](const auto&... section) { (f(section), ...); }, kGainSections);
}

// f(section) for the section of one law.
template <class F>
constexpr void visit_gain_section(ControllerKind kind, F&& f) {
  for_each_gain_section([&](const auto& section) {
    if (section.kind == kind) f(section);
  });
}

// Whether v is a value the bound admits.
[[nodiscard]] constexpr bool admits(const GainBound& b, double v) noexcept {
  if (!b.range.contains(v)) return false;
  if (!b.odd_integer) return true;
  const auto i = static_cast<std::int64_t>(v);
  return static_cast<double>(i) == v && i % 2 == 1;
}

}  // namespace cdpr
