// Control laws behind one interface. Every law computes the generalised force
// tau (N, in W) that the tension distribution then turns into cable tensions.
// All gains are "per unit mass" (accelerations), multiplied by M0 inside, so
// a gain set does not change meaning when the grab mass changes.
//
// Error convention (the paper's): e = q - q_d, e' = v - v_d.
// The derivations are in docs/derivation.md; each law's gains are documented
// there and at its struct below.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string_view>

#include "control/observer.hpp"
#include "control/rig_model.hpp"
#include "control/trajectory.hpp"
#include "control/types.hpp"

namespace cdpr {

enum class ControllerKind : std::uint8_t {
  kDoNftsmc = 0,
  kPaper = 1,
  kFtsmc = 2,
  kNftsmc = 3,
  kPd = 4,
  kFeedForward = 5,  // "ff": the drive-loop baseline, no feedback of its own
};

[[nodiscard]] std::string_view controller_name(ControllerKind k) noexcept;
// Returns false for an unknown name.
[[nodiscard]] bool parse_controller_name(std::string_view name, ControllerKind& out) noexcept;
// Every law, in enum order (the command lines' choices).
inline constexpr std::array<ControllerKind, 6> kAllControllers{ControllerKind::kDoNftsmc, ControllerKind::kPaper,
                                                               ControllerKind::kFtsmc,    ControllerKind::kNftsmc,
                                                               ControllerKind::kPd,       ControllerKind::kFeedForward};
// False for ff: the law closes no loop on the position, so it runs only
// where the drives' own loops follow the setpoints (a drive-loop command
// mode), never with torque commands alone.
[[nodiscard]] constexpr bool law_has_position_feedback(ControllerKind k) noexcept {
  return k != ControllerKind::kFeedForward;
}

// do-nftsmc / nftsmc:  s = e + (1/alpha) sig^(1+gamma)(e) + (1/beta) sig^(p/q)(e')
// tau = G0 - d_hat + M0 [ a_d - (beta q / p) sig_v^(2-p/q)(e') (1 + ((1+gamma)/alpha)|e|^gamma)
//                          - k_switch sat(s / boundary_layer) - k_linear s ]
// sig_v^a: sig^a with its slope bounded below |e'| = velocity_linear_mps
// (control/sig.hpp sig_linear_below; 0: the plain power, docs/derivation.md 5.1).
struct NftsmcGains {
  double alpha = 3.0;              // > 0
  double beta = 10.0;              // > 0
  double gamma = 0.5;              // > 0, 1 + gamma > p/q
  double p = 7.0;                  // odd, 1 < p/q < 2
  double q = 5.0;                  // odd
  double k_switch_mps2 = 2.0;      // switching gain (acceleration)
  double boundary_layer = 1e-3;    // phi: sat(s/phi), in units of s (m)
  double k_linear_per_s2 = 100.0;  // extra proportional reaching term on s
  double rho_kg_per_s = 20.0;      // observer gain (do-nftsmc only)
  // Below this |e'| (m/s, per axis) the equivalent control's sig^(2-p/q)(e')
  // is the chord through (v, v^(2-p/q)): its gain on a noisy velocity is at
  // most (beta q/p) v^(1-p/q) instead of infinite. 0: the plain power.
  double velocity_linear_mps = 0.0;
};

// paper: Eq. (9)-(10) as literally as can be implemented (docs/derivation.md):
//   xi = e' - int M0^-1 d_hat dt   (the paper's e' + int M^-1 d_hat with d on the left)
//   s  = e + (1/alpha) sig^(1+gamma)(e) + (1/beta) sig^(p/q)(xi)
//   tau = G0 + M0 [ a_d - (beta q/p) sig^(2-p/q)(xi)
//                   - (beta q/p) sig^(1-p/q)(xi) .* ((1+gamma)/alpha)|e|^gamma e'
//                   - k_switch sat(s/boundary_layer) ]
// The unknown (d - d_hat) of Eq. (10) is dropped; sig^(1-p/q) (negative
// exponent) is evaluated with |xi| floored at xi_floor.
struct PaperGains {
  double alpha = 3.0, beta = 1000.0, gamma = 0.5, p = 7.0, q = 5.0;  // the paper's Section 4
  double k_switch_mps2 = 1000.0;  // "L" of Eq. (10): not given by the paper (docs/derivation.md)
  double boundary_layer = 1e-2;
  double xi_floor_mps = 1e-3;  // guard of the singular power
  double rho_kg_per_s = 0.5;   // the paper's rho
};

// ftsmc (comparison law): s = e' + a e + b sig^(q/p)(e)
// tau = G0 + M0 [ a_d - a e' - b (q/p) |e|^(q/p - 1) e' - k_switch sat(s/phi) - k_linear s ]
// |e|^(q/p-1) (negative exponent) is evaluated with |e| floored at e_floor.
struct FtsmcGains {
  double a_per_s = 5.0;
  double b = 5.0;
  double p = 7.0, q = 5.0;  // q/p < 1
  double k_switch_mps2 = 1.0;
  double boundary_layer = 1e-2;  // phi, in units of s (m/s)
  double k_linear_per_s = 10.0;
  double e_floor_m = 1e-4;
};

// pd: tau = G0 + M0 [ a_d - kp e - kd e' ]  (PD + gravity compensation + acceleration feedforward)
struct PdGains {
  double kp_per_s2 = 400.0;
  double kd_per_s = 40.0;
};

// ff (issue 11's baseline): tau = G0 + M0 a_d, the reference's m (a + g)
// and nothing else; with a drive-loop command mode the drives follow the
// inverse-kinematics setpoints on their own loops. It shows what a law's
// feedback adds on top of the drives'. No gains.

struct ControllerGains {
  NftsmcGains do_nftsmc{};
  NftsmcGains nftsmc{};  // rho unused
  PaperGains paper{};
  FtsmcGains ftsmc{};
  PdGains pd{};
};

struct ControlInput {
  Vec3 p_WG_m = Vec3::Zero();    // estimated grab position (forward kinematics)
  Vec3 v_WG_mps = Vec3::Zero();  // estimated grab velocity
  TrajectorySample reference{};
  double dt_s = 1e-3;  // control period (the observer's discretisation)
};

struct ControlOutput {
  Vec3 force_N = Vec3::Zero();  // wanted generalised force tau
  Vec3 d_hat_N = Vec3::Zero();  // observer estimate (zero for laws without one)
  Vec3 surface = Vec3::Zero();  // sliding variable s (PD: e)
};

class Controller {
 public:
  virtual ~Controller() = default;
  [[nodiscard]] virtual ControllerKind kind() const noexcept = 0;
  // Called once before the first update, with the first estimate.
  virtual void reset(const ControlInput& first) noexcept = 0;
  // Compute the wanted force for this period.
  [[nodiscard]] virtual ControlOutput compute(const ControlInput& in) noexcept = 0;
  // After tension distribution: the force actually applied during the period
  // just computed (W T), so observer states integrate what really acts.
  virtual void commit(const ControlInput& in, const Vec3& applied_force_N, double dt_s) noexcept = 0;
};

// Start-up only (allocates once).
[[nodiscard]] std::unique_ptr<Controller> make_controller(ControllerKind kind, const RigModel& model,
                                                          const ControllerGains& gains);

}  // namespace cdpr
