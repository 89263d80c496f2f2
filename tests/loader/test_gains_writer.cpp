// The gains file writer: what it writes, read back by parse_gains, gives the
// same doubles for every law.
#include "loader/gains_writer.hpp"

#include <gtest/gtest.h>

#include <string>

#include "control/gain_table.hpp"
#include "loader/config.hpp"
#include "tests/gains_testing.hpp"

namespace cdpr {
namespace {

using cdpr::testing::expect_gains_equal;

// Every gain a law uses moved off its default to a value without a short
// decimal form (x (1 + 1/3) + 1e-9 x); p, q to other valid odd pairs.
ControllerGains awkward_gains() {
  ControllerGains g;
  for_each_gain_section([&g](const auto& section) {
    for (const auto& spec : section.gains) {
      if (!section.uses(spec) || spec.bound.odd_integer) continue;
      double& v = g.*section.member.*spec.member;
      v = v * (4.0 / 3.0) + 1e-9 * v;
    }
  });
  for (auto* n : {&g.do_nftsmc, &g.nftsmc}) {
    n->p = 9.0;
    n->q = 7.0;
  }
  g.paper.p = 11.0;
  g.paper.q = 7.0;
  g.ftsmc.p = 9.0;
  g.ftsmc.q = 3.0;
  return g;
}

TEST(GainsWriter, WrittenGainsReadBackToTheSameDoublesForEveryLaw) {
  const ControllerGains written = awkward_gains();
  ControllerGains read{};  // nftsmc's rho is not written: it keeps this default, as in `written`
  parse_gains(gains_yaml(written), "written.yaml", read);
  expect_gains_equal(read, written);
}

TEST(GainsWriter, DefaultGainsAreWrittenInTableOrderWithShortNumbers) {
  EXPECT_EQ(gains_yaml(ControllerGains{}),
            "controllers:\n"
            "  do-nftsmc:\n    alpha: 3\n    beta: 10\n    gamma: 0.5\n    p: 7\n    q: 5\n    k_switch_mps2: 2\n"
            "    boundary_layer: 0.001\n    k_linear_per_s2: 100\n    rho_kg_per_s: 20\n    velocity_linear_mps: 0\n"
            "  nftsmc:\n    alpha: 3\n    beta: 10\n    gamma: 0.5\n    p: 7\n    q: 5\n    k_switch_mps2: 2\n"
            "    boundary_layer: 0.001\n    k_linear_per_s2: 100\n    velocity_linear_mps: 0\n"
            "  paper:\n    alpha: 3\n    beta: 1000\n    gamma: 0.5\n    p: 7\n    q: 5\n    k_switch_mps2: 1000\n"
            "    boundary_layer: 0.01\n    xi_floor_mps: 0.001\n    rho_kg_per_s: 0.5\n"
            "  ftsmc:\n    a_per_s: 5\n    b: 5\n    p: 7\n    q: 5\n    k_switch_mps2: 1\n    boundary_layer: 0.01\n"
            "    k_linear_per_s: 10\n    e_floor_m: 1e-04\n"
            "  pd:\n    kp_per_s2: 400\n    kd_per_s: 40\n");
}

TEST(GainsWriter, TheShippedTunedGainsFileReadsBackUnchangedThroughTheWriter) {
  ControllerGains shipped{};
  load_gains_file(std::string(CDPR_SOURCE_DIR) + "/config/gains/tuned.yaml", shipped);
  ControllerGains again{};
  parse_gains(gains_yaml(shipped), "again.yaml", again);
  expect_gains_equal(again, shipped);
}

}  // namespace
}  // namespace cdpr
