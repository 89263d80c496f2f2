// libFuzzer target: the gains file loader (loader/config.hpp) on arbitrary
// YAML text, through parse_gains, the code path load_gains_file uses after
// reading the file.
//
// Properties (a violation aborts):
// * it returns or throws ConfigError (the only exception loader/config.hpp
//   documents) whose message starts with the file name; any other exception,
//   a crash or UB is a bug;
// * on ConfigError the gains passed in are unchanged (the strong guarantee);
// * gains that load satisfy the loader's checks: finite, p and q odd
//   positive integers, 1 < p/q < 2 and 1 + gamma > p/q for the NFTSM laws,
//   q < p for ftsmc, positive PD gains.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <string>
#include <string_view>
#include <type_traits>

#include "fuzz/fuzz_check.hpp"
#include "loader/config.hpp"

namespace {

using namespace cdpr;

// ControllerGains is plain doubles (no padding), so bytes compare values.
static_assert(std::is_trivially_copyable_v<ControllerGains> && sizeof(ControllerGains) % sizeof(double) == 0);

bool same(const ControllerGains& a, const ControllerGains& b) { return std::memcmp(&a, &b, sizeof a) == 0; }

bool all_finite(const ControllerGains& g) {
  double v[sizeof g / sizeof(double)];
  std::memcpy(v, &g, sizeof g);
  for (const double x : v) {
    if (!std::isfinite(x)) return false;
  }
  return true;
}

bool odd(double v) { return v >= 1 && v == std::floor(v) && std::fmod(v, 2.0) == 1.0; }

template <class G>
void check_nftsm(const G& g) {
  CDPR_FUZZ_CHECK(odd(g.p) && odd(g.q));
  CDPR_FUZZ_CHECK(g.p / g.q > 1.0 && g.p / g.q < 2.0 && 1.0 + g.gamma > g.p / g.q);
  CDPR_FUZZ_CHECK(g.alpha > 0 && g.beta > 0 && g.gamma > 0 && g.k_switch_mps2 >= 0 && g.boundary_layer >= 0);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string name = "fuzz/gains.yaml";
  const std::string text(reinterpret_cast<const char*>(data), size);
  const ControllerGains before{};
  ControllerGains gains = before;
  try {
    parse_gains(text, name, gains);
  } catch (const ConfigError& e) {
    CDPR_FUZZ_CHECK(std::string_view(e.what()).starts_with(name + ": "));
    CDPR_FUZZ_CHECK(same(gains, before));
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "parse_gains threw something other than ConfigError: %s\n", e.what());
    std::abort();
  }
  CDPR_FUZZ_CHECK(all_finite(gains));
  check_nftsm(gains.do_nftsmc);
  check_nftsm(gains.nftsmc);
  check_nftsm(gains.paper);
  CDPR_FUZZ_CHECK(gains.paper.xi_floor_mps > 0);
  CDPR_FUZZ_CHECK(odd(gains.ftsmc.p) && odd(gains.ftsmc.q) && gains.ftsmc.q < gains.ftsmc.p);
  CDPR_FUZZ_CHECK(gains.ftsmc.a_per_s > 0 && gains.ftsmc.b > 0 && gains.ftsmc.e_floor_m > 0);
  CDPR_FUZZ_CHECK(gains.pd.kp_per_s2 > 0 && gains.pd.kd_per_s > 0);
  return 0;
}
