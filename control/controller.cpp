#include "control/controller.hpp"

#include <cmath>

#include "control/sig.hpp"

namespace cdpr {
namespace {

// |x|^a element-wise with |x| floored: the guard of negative exponents.
Vec3 abs_pow_floored(const Vec3& x, double a, double floor) noexcept {
  return Vec3(std::pow(std::max(std::fabs(x.x()), floor), a), std::pow(std::max(std::fabs(x.y()), floor), a),
              std::pow(std::max(std::fabs(x.z()), floor), a));
}

Vec3 abs_pow(const Vec3& x, double a) noexcept {
  return Vec3(std::pow(std::fabs(x.x()), a), std::pow(std::fabs(x.y()), a), std::pow(std::fabs(x.z()), a));
}

Vec3 gravity_force_N(const RigModel& m) noexcept { return Vec3(0.0, 0.0, m.mass_kg * m.gravity_mps2); }

ObserverModel observer_model(const RigModel& m, double rho) noexcept {
  return ObserverModel{m.mass_kg, m.gravity_mps2, rho};
}

// do-nftsmc (with observer) and nftsmc (without).
class NftsmcController final : public Controller {
 public:
  NftsmcController(const RigModel& model, const NftsmcGains& g, bool use_observer)
      : model_(model), g_(g), use_observer_(use_observer), obs_(observer_model(model, g.rho_kg_per_s)) {}

  ControllerKind kind() const noexcept override {
    return use_observer_ ? ControllerKind::kDoNftsmc : ControllerKind::kNftsmc;
  }

  void reset(const ControlInput& first) noexcept override {
    observer_reset(obs_, obs_state_, first.v_WG_mps, first.dt_s);
  }

  ControlOutput compute(const ControlInput& in) noexcept override {
    const Vec3 e = in.p_WG_m - in.reference.p_WD_m;
    const Vec3 ed = in.v_WG_mps - in.reference.v_WD_mps;
    const double pq = g_.p / g_.q;
    ControlOutput out;
    out.surface = e + sig(e, 1.0 + g_.gamma) / g_.alpha + sig(ed, pq) / g_.beta;
    out.d_hat_N = use_observer_ ? observer_estimate_N(obs_, obs_state_, in.v_WG_mps, in.dt_s) : Vec3::Zero();
    // Equivalent control cancels e'(1 + ((1+gamma)/alpha)|e|^gamma) in s'; the
    // power 2 - p/q in (0, 1) keeps it finite (non-singular) everywhere.
    const Vec3 shape = Vec3::Ones() + ((1.0 + g_.gamma) / g_.alpha) * abs_pow(e, g_.gamma);
    const Vec3 accel_mps2 =
        in.reference.a_WD_mps2 -
        (g_.beta / pq) * sig_linear_below(ed, 2.0 - pq, g_.velocity_linear_mps).cwiseProduct(shape) -
        g_.k_switch_mps2 * sat(out.surface, g_.boundary_layer) - g_.k_linear_per_s2 * out.surface;
    out.force_N = gravity_force_N(model_) - out.d_hat_N + model_.mass_kg * accel_mps2;
    return out;
  }

  void commit(const ControlInput& in, const Vec3& applied_force_N, double dt_s) noexcept override {
    if (use_observer_) observer_step(obs_, obs_state_, in.v_WG_mps, applied_force_N, dt_s);
  }

 private:
  const RigModel& model_;
  NftsmcGains g_;
  bool use_observer_;
  ObserverModel obs_;
  ObserverState obs_state_{};
};

// The paper's Eq. (9)-(10), d on the right-hand side (docs/derivation.md).
class PaperController final : public Controller {
 public:
  PaperController(const RigModel& model, const PaperGains& g)
      : model_(model), g_(g), obs_(observer_model(model, g.rho_kg_per_s)) {}

  ControllerKind kind() const noexcept override { return ControllerKind::kPaper; }

  void reset(const ControlInput& first) noexcept override {
    observer_reset(obs_, obs_state_, first.v_WG_mps, first.dt_s);
    integral_mps_.setZero();
  }

  ControlOutput compute(const ControlInput& in) noexcept override {
    const Vec3 e = in.p_WG_m - in.reference.p_WD_m;
    const Vec3 ed = in.v_WG_mps - in.reference.v_WD_mps;
    const double pq = g_.p / g_.q;
    ControlOutput out;
    out.d_hat_N = observer_estimate_N(obs_, obs_state_, in.v_WG_mps, in.dt_s);
    const Vec3 xi = ed - integral_mps_;
    out.surface = e + sig(e, 1.0 + g_.gamma) / g_.alpha + sig(xi, pq) / g_.beta;
    // sig^(1-p/q)(xi) has a negative exponent: |xi| is floored at xi_floor.
    Vec3 sig_neg = abs_pow_floored(xi, 1.0 - pq, g_.xi_floor_mps);
    for (int i = 0; i < 3; ++i) sig_neg(i) *= (xi(i) < 0.0 ? -1.0 : 1.0);
    const Vec3 e_term = ((1.0 + g_.gamma) / g_.alpha) * abs_pow(e, g_.gamma).cwiseProduct(ed);
    const Vec3 accel_mps2 = in.reference.a_WD_mps2 - (g_.beta / pq) * sig(xi, 2.0 - pq) -
                            (g_.beta / pq) * sig_neg.cwiseProduct(e_term) -
                            g_.k_switch_mps2 * sat(out.surface, g_.boundary_layer);
    out.force_N = gravity_force_N(model_) + model_.mass_kg * accel_mps2;
    last_d_hat_N_ = out.d_hat_N;
    return out;
  }

  void commit(const ControlInput& in, const Vec3& applied_force_N, double dt_s) noexcept override {
    integral_mps_ += last_d_hat_N_ * (dt_s / model_.mass_kg);
    observer_step(obs_, obs_state_, in.v_WG_mps, applied_force_N, dt_s);
  }

 private:
  const RigModel& model_;
  PaperGains g_;
  ObserverModel obs_;
  ObserverState obs_state_{};
  Vec3 integral_mps_ = Vec3::Zero();
  Vec3 last_d_hat_N_ = Vec3::Zero();
};

class FtsmcController final : public Controller {
 public:
  FtsmcController(const RigModel& model, const FtsmcGains& g) : model_(model), g_(g) {}
  ControllerKind kind() const noexcept override { return ControllerKind::kFtsmc; }
  void reset(const ControlInput&) noexcept override {}

  ControlOutput compute(const ControlInput& in) noexcept override {
    const Vec3 e = in.p_WG_m - in.reference.p_WD_m;
    const Vec3 ed = in.v_WG_mps - in.reference.v_WD_mps;
    const double qp = g_.q / g_.p;
    ControlOutput out;
    out.surface = ed + g_.a_per_s * e + g_.b * sig(e, qp);
    // d/dt sig^(q/p)(e) = (q/p)|e|^(q/p-1) e': singular at e = 0, floored.
    const Vec3 de_term = (g_.b * qp) * abs_pow_floored(e, qp - 1.0, g_.e_floor_m).cwiseProduct(ed);
    const Vec3 accel_mps2 = in.reference.a_WD_mps2 - g_.a_per_s * ed - de_term -
                            g_.k_switch_mps2 * sat(out.surface, g_.boundary_layer) - g_.k_linear_per_s * out.surface;
    out.force_N = gravity_force_N(model_) + model_.mass_kg * accel_mps2;
    return out;
  }

  void commit(const ControlInput&, const Vec3&, double) noexcept override {}

 private:
  const RigModel& model_;
  FtsmcGains g_;
};

class PdController final : public Controller {
 public:
  PdController(const RigModel& model, const PdGains& g) : model_(model), g_(g) {}
  ControllerKind kind() const noexcept override { return ControllerKind::kPd; }
  void reset(const ControlInput&) noexcept override {}

  ControlOutput compute(const ControlInput& in) noexcept override {
    const Vec3 e = in.p_WG_m - in.reference.p_WD_m;
    const Vec3 ed = in.v_WG_mps - in.reference.v_WD_mps;
    ControlOutput out;
    out.surface = e;
    out.force_N =
        gravity_force_N(model_) + model_.mass_kg * (in.reference.a_WD_mps2 - g_.kp_per_s2 * e - g_.kd_per_s * ed);
    return out;
  }

  void commit(const ControlInput&, const Vec3&, double) noexcept override {}

 private:
  const RigModel& model_;
  PdGains g_;
};

class FeedForwardController final : public Controller {
 public:
  explicit FeedForwardController(const RigModel& model) : model_(model) {}
  ControllerKind kind() const noexcept override { return ControllerKind::kFeedForward; }
  void reset(const ControlInput&) noexcept override {}

  ControlOutput compute(const ControlInput& in) noexcept override {
    ControlOutput out;
    out.surface = in.p_WG_m - in.reference.p_WD_m;  // reported, not used
    out.force_N = gravity_force_N(model_) + model_.mass_kg * in.reference.a_WD_mps2;
    return out;
  }

  void commit(const ControlInput&, const Vec3&, double) noexcept override {}

 private:
  const RigModel& model_;
};

}  // namespace

std::string_view controller_name(ControllerKind k) noexcept {
  switch (k) {
    case ControllerKind::kDoNftsmc: return "do-nftsmc";
    case ControllerKind::kPaper: return "paper";
    case ControllerKind::kFtsmc: return "ftsmc";
    case ControllerKind::kNftsmc: return "nftsmc";
    case ControllerKind::kPd: return "pd";
    case ControllerKind::kFeedForward: return "ff";
  }
  return "unknown";
}

bool parse_controller_name(std::string_view name, ControllerKind& out) noexcept {
  for (ControllerKind k : kAllControllers) {
    if (controller_name(k) == name) {
      out = k;
      return true;
    }
  }
  return false;
}

std::unique_ptr<Controller> make_controller(ControllerKind kind, const RigModel& model, const ControllerGains& gains) {
  switch (kind) {
    case ControllerKind::kDoNftsmc: return std::make_unique<NftsmcController>(model, gains.do_nftsmc, true);
    case ControllerKind::kNftsmc: return std::make_unique<NftsmcController>(model, gains.nftsmc, false);
    case ControllerKind::kPaper: return std::make_unique<PaperController>(model, gains.paper);
    case ControllerKind::kFtsmc: return std::make_unique<FtsmcController>(model, gains.ftsmc);
    case ControllerKind::kPd: return std::make_unique<PdController>(model, gains.pd);
    case ControllerKind::kFeedForward: return std::make_unique<FeedForwardController>(model);
  }
  return nullptr;
}

}  // namespace cdpr
