#include <gtest/gtest.h>

#include <cmath>

#include "control/controller.hpp"
#include "control/sig.hpp"

namespace cdpr {
namespace {

// Each law's closed loop on the point mass it was derived for, forces applied
// directly (no cables): m q'' = tau - m g e_z + d, semi-implicit Euler at 1 kHz.
struct LoopResult {
  double final_error_m;
  double max_error_after_m;
  bool finite;
};

LoopResult run_loop(ControllerKind kind, const ControllerGains& gains, const Vec3& d_N, double t_end_s,
                    double window_start_s) {
  RigModel model = paper_rig();
  auto ctrl = make_controller(kind, model, gains);
  const double dt = 1e-3;
  Vec3 q(0.3, -0.2, 1.4), v = Vec3::Zero();
  const Vec3 target(0.0, 0.0, 1.0);
  ControlInput in;
  in.p_WG_m = q;
  in.v_WG_mps = v;
  in.reference.p_WD_m = target;
  in.dt_s = dt;
  ctrl->reset(in);
  LoopResult r{0, 0, true};
  for (int k = 0; k * dt < t_end_s; ++k) {
    in.p_WG_m = q;
    in.v_WG_mps = v;
    const ControlOutput out = ctrl->compute(in);
    if (!out.force_N.allFinite()) r.finite = false;
    ctrl->commit(in, out.force_N, dt);
    const Vec3 a = (out.force_N + d_N) / model.mass_kg - Vec3(0, 0, model.gravity_mps2);
    v += a * dt;
    q += v * dt;
    if (k * dt >= window_start_s) r.max_error_after_m = std::max(r.max_error_after_m, (q - target).norm());
  }
  r.final_error_m = (q - target).norm();
  return r;
}

// gtest parameter names: "do-nftsmc" -> "do_nftsmc".
std::string law_test_name(const ::testing::TestParamInfo<ControllerKind>& info) {
  std::string n(controller_name(info.param));
  for (char& c : n) c = (c == '-') ? '_' : c;
  return n;
}

class EveryLaw : public ::testing::TestWithParam<ControllerKind> {};

TEST_P(EveryLaw, ConvergesToASetPointWithoutDisturbance) {
  ControllerGains g;
  const LoopResult r = run_loop(GetParam(), g, Vec3::Zero(), 6.0, 4.0);
  EXPECT_TRUE(r.finite);
  EXPECT_LT(r.max_error_after_m, 1e-3) << controller_name(GetParam());
}

// The paper's law is not in this list: it drifts under a non-zero-mean
// disturbance (PaperLaw.DriftsUnderANonZeroMeanDisturbance).
class EveryLawButThePapers : public ::testing::TestWithParam<ControllerKind> {};

TEST_P(EveryLawButThePapers, StaysWithinAFewMillimetresUnderAConstantDisturbance) {
  ControllerGains g;
  const LoopResult r = run_loop(GetParam(), g, Vec3(0.2, -0.1, 0.3), 8.0, 6.0);
  EXPECT_TRUE(r.finite);
  EXPECT_LT(r.max_error_after_m, 5e-3) << controller_name(GetParam());
}

INSTANTIATE_TEST_SUITE_P(Laws, EveryLaw,
                         ::testing::Values(ControllerKind::kDoNftsmc, ControllerKind::kPaper, ControllerKind::kFtsmc,
                                           ControllerKind::kNftsmc, ControllerKind::kPd),
                         law_test_name);

INSTANTIATE_TEST_SUITE_P(Laws, EveryLawButThePapers,
                         ::testing::Values(ControllerKind::kDoNftsmc, ControllerKind::kFtsmc, ControllerKind::kNftsmc,
                                           ControllerKind::kPd),
                         law_test_name);

TEST(DoNftsmc, ObserverRemovesTheConstantDisturbanceOffset) {
  // Without the observer a constant disturbance leaves an offset set by the
  // switching gain / boundary layer; with it the offset vanishes.
  ControllerGains g;
  g.do_nftsmc.k_switch_mps2 = g.nftsmc.k_switch_mps2 = 0.5;
  g.do_nftsmc.boundary_layer = g.nftsmc.boundary_layer = 0.05;
  const Vec3 d(0.2, -0.1, 0.3);
  const LoopResult with_obs = run_loop(ControllerKind::kDoNftsmc, g, d, 10.0, 8.0);
  const LoopResult without = run_loop(ControllerKind::kNftsmc, g, d, 10.0, 8.0);
  EXPECT_LT(with_obs.final_error_m, 1e-4);
  EXPECT_GT(without.final_error_m, 10 * with_obs.final_error_m);
}

TEST(PaperLaw, DriftsUnderANonZeroMeanDisturbance) {
  // Erratum 10: xi = e' - int M0^-1 d_hat; under a constant disturbance the
  // integral grows without bound, the reaching term can no longer hold s = 0
  // and the position runs away. (Zero-mean d = 0.25 sin t does not show it.)
  ControllerGains g;
  const LoopResult r = run_loop(ControllerKind::kPaper, g, Vec3(0.2, -0.1, 0.3), 20.0, 18.0);
  EXPECT_TRUE(r.finite);
  EXPECT_GT(r.final_error_m, 0.1);
  const LoopResult ours = run_loop(ControllerKind::kDoNftsmc, g, Vec3(0.2, -0.1, 0.3), 20.0, 18.0);
  EXPECT_LT(ours.final_error_m, 1e-3);
}

TEST(PaperLaw, ConvergesUnderAZeroMeanSinusoid) {
  ControllerGains g;
  RigModel model = paper_rig();
  auto ctrl = make_controller(ControllerKind::kPaper, model, g);
  const double dt = 1e-3;
  Vec3 q(0.3, -0.2, 1.4), v = Vec3::Zero();
  ControlInput in;
  in.p_WG_m = q;
  in.reference.p_WD_m = Vec3(0, 0, 1);
  in.dt_s = dt;
  ctrl->reset(in);
  double worst = 0;
  for (int k = 0; k < 10000; ++k) {
    in.p_WG_m = q;
    in.v_WG_mps = v;
    const ControlOutput out = ctrl->compute(in);
    ctrl->commit(in, out.force_N, dt);
    const Vec3 d = Vec3::Constant(0.25 * std::sin(k * dt));
    v += ((out.force_N + d) / model.mass_kg - Vec3(0, 0, model.gravity_mps2)) * dt;
    q += v * dt;
    if (k * dt > 5.0) worst = std::max(worst, (q - in.reference.p_WD_m).norm());
  }
  EXPECT_LT(worst, 1e-2);
}

TEST(DoNftsmc, EquivalentControlIsFiniteAtZeroVelocityError) {
  // The non-singular law only uses the power 2 - p/q > 0 of e'.
  ControllerGains g;
  RigModel model = paper_rig();
  auto c = make_controller(ControllerKind::kDoNftsmc, model, g);
  ControlInput in;
  in.p_WG_m = Vec3(0.001, 0, 1);
  in.reference.p_WD_m = Vec3(0, 0, 1);
  c->reset(in);
  const ControlOutput out = c->compute(in);
  EXPECT_TRUE(out.force_N.allFinite());
}

TEST(PaperLaw, SingularPowerIsGuardedWhenXiIsZero) {
  ControllerGains g;
  RigModel model = paper_rig();
  auto c = make_controller(ControllerKind::kPaper, model, g);
  ControlInput in;
  in.p_WG_m = Vec3(0.1, 0.1, 1);
  in.v_WG_mps = Vec3(0.5, 0, 0);
  in.reference.p_WD_m = Vec3(0, 0, 1);
  in.reference.v_WD_mps = Vec3(0.5, 0, 0);  // xi = 0 while e != 0
  c->reset(in);
  const ControlOutput out = c->compute(in);
  EXPECT_TRUE(out.force_N.allFinite());
  EXPECT_LT(out.force_N.norm(), 1e6);
}

TEST(Ftsmc, SingularTermIsGuardedAtZeroError) {
  ControllerGains g;
  RigModel model = paper_rig();
  auto c = make_controller(ControllerKind::kFtsmc, model, g);
  ControlInput in;
  in.p_WG_m = Vec3(0, 0, 1);
  in.v_WG_mps = Vec3(0.2, 0, 0);
  in.reference.p_WD_m = Vec3(0, 0, 1);
  c->reset(in);
  EXPECT_TRUE(c->compute(in).force_N.allFinite());
}

TEST(Pd, HoldsGravityAtZeroError) {
  ControllerGains g;
  RigModel model = paper_rig();
  auto c = make_controller(ControllerKind::kPd, model, g);
  ControlInput in;
  in.p_WG_m = in.reference.p_WD_m = Vec3(0, 0, 1);
  c->reset(in);
  const Vec3 f = c->compute(in).force_N;
  EXPECT_NEAR(f.z(), model.mass_kg * model.gravity_mps2, 1e-12);
  EXPECT_NEAR(f.head<2>().norm(), 0.0, 1e-12);
}

TEST(FeedForward, IsTheReferencesMassTimesAccelerationPlusGravityWhateverTheError) {
  ControllerGains g;
  RigModel model = paper_rig();
  auto c = make_controller(ControllerKind::kFeedForward, model, g);
  EXPECT_FALSE(law_has_position_feedback(ControllerKind::kFeedForward));
  ControlInput in;
  in.reference.p_WD_m = Vec3(0, 0, 1);
  in.reference.a_WD_mps2 = Vec3(0.5, -0.25, 1.0);
  c->reset(in);
  for (const Vec3& err : {Vec3(0, 0, 0), Vec3(0.1, -0.2, 0.05)}) {
    in.p_WG_m = in.reference.p_WD_m + err;
    in.v_WG_mps = 3.0 * err;
    const Vec3 f = c->compute(in).force_N;
    EXPECT_NEAR((f - model.mass_kg * Vec3(0.5, -0.25, 1.0 + model.gravity_mps2)).norm(), 0.0, 1e-12) << err.transpose();
  }
}

TEST(ControllerNames, RoundTrip) {
  for (auto k : kAllControllers) {
    ControllerKind out;
    ASSERT_TRUE(parse_controller_name(controller_name(k), out));
    EXPECT_EQ(out, k);
  }
  ControllerKind out;
  EXPECT_FALSE(parse_controller_name("lqr", out));
}

TEST(Sig, IsTheRealOddRootForNegativeArguments) {
  EXPECT_NEAR(sig(-8.0, 1.0 / 3.0), -2.0, 1e-12);
  EXPECT_NEAR(sig(8.0, 1.0 / 3.0), 2.0, 1e-12);
  EXPECT_EQ(sig(0.0, 0.6), 0.0);
  EXPECT_NEAR(sig(-2.0, 7.0 / 5.0), -std::pow(2.0, 1.4), 1e-12);
  EXPECT_EQ(sat(5.0, 1.0), 1.0);
  EXPECT_EQ(sat(-0.5, 1.0), -0.5);
  EXPECT_EQ(sat(-0.5, 0.0), -1.0);
}

TEST(Sig, LinearBelowBoundsTheSlopeAndEqualsThePowerAboveIt) {
  const double a = 0.6, eps = 0.01;
  EXPECT_EQ(sig_linear_below(0.5, a, eps), sig(0.5, a));
  EXPECT_EQ(sig_linear_below(-0.02, a, eps), sig(-0.02, a));
  EXPECT_NEAR(sig_linear_below(eps, a, eps), std::pow(eps, a), 1e-15);  // continuous at eps
  EXPECT_NEAR(sig_linear_below(0.5 * eps, a, eps), 0.5 * std::pow(eps, a), 1e-15);
  EXPECT_NEAR(sig_linear_below(-0.25 * eps, a, eps), -0.25 * std::pow(eps, a), 1e-15);
  EXPECT_EQ(sig_linear_below(0.0, a, eps), 0.0);
  // Slope near 0: eps^(a-1) (the plain power's grows without bound).
  const double h = 1e-9;
  EXPECT_NEAR(sig_linear_below(h, a, eps) / h, std::pow(eps, a - 1.0), 1e-9);
  EXPECT_GT(sig(h, a) / h, 100.0 * std::pow(eps, a - 1.0));
  // eps = 0: the plain power.
  EXPECT_EQ(sig_linear_below(1e-7, a, 0.0), sig(1e-7, a));
}

TEST(DoNftsmc, VelocityLinearZoneBoundsTheGainOnASmallVelocityError) {
  // A velocity error of 1 um/s at e = 0: the plain law answers with
  // (beta q/p) (1e-6)^(2-p/q) per unit mass, a gain of about 1800 1/s for the
  // defaults; below velocity_linear_mps the answer is the chord's, at most
  // (beta q/p) v_lin^(1-p/q) per m/s.
  ControllerGains plain, linear;
  linear.do_nftsmc.velocity_linear_mps = 0.1;
  plain.do_nftsmc.k_switch_mps2 = linear.do_nftsmc.k_switch_mps2 = 0.0;
  plain.do_nftsmc.k_linear_per_s2 = linear.do_nftsmc.k_linear_per_s2 = 0.0;
  plain.do_nftsmc.rho_kg_per_s = linear.do_nftsmc.rho_kg_per_s = 0.0;
  const RigModel model = paper_rig();
  ControlInput in;
  in.reference.p_WD_m = Vec3(0.0, 0.0, 1.0);
  in.p_WG_m = in.reference.p_WD_m;
  in.v_WG_mps = Vec3(1e-6, 0.0, 0.0);
  const NftsmcGains& g = linear.do_nftsmc;
  const double pq = g.p / g.q;
  auto gain_per_s = [&](const ControllerGains& gains) {
    auto c = make_controller(ControllerKind::kDoNftsmc, model, gains);
    c->reset(in);
    return -c->compute(in).force_N.x() / model.mass_kg / in.v_WG_mps.x();
  };
  EXPECT_NEAR(gain_per_s(linear), (g.beta / pq) * std::pow(0.1, 1.0 - pq), 1e-6);
  EXPECT_NEAR(gain_per_s(plain), (g.beta / pq) * std::pow(1e-6, 1.0 - pq), 1.0);
  EXPECT_GT(gain_per_s(plain), 50.0 * gain_per_s(linear));
}

}  // namespace
}  // namespace cdpr
