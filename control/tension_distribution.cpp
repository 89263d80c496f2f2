// Tension distribution for the 4-cable, 3-DOF CDPR. See
// tension_distribution.hpp for the specification.
//
// Real-time rules: pure functions, fixed-size Eigen, no allocation, no
// exceptions, never NaN out, bounds never violated.
#include "control/tension_distribution.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

namespace cdpr {
namespace {

// |n_i| below this: the null direction does not move cable i (n is unit).
constexpr double kNullComponentTiny = 1e-12;

[[nodiscard]] double clamp_box(double x, double lo, double hi) noexcept {
  return std::min(std::max(x, lo), hi);  // well defined even if lo > hi (unlike std::clamp)
}

template <typename Derived>
[[nodiscard]] bool all_finite(const Eigen::MatrixBase<Derived>& m) noexcept {
  for (Eigen::Index j = 0; j < m.cols(); ++j) {
    for (Eigen::Index i = 0; i < m.rows(); ++i) {
      if (!std::isfinite(m(i, j))) return false;
    }
  }
  return true;
}

// Solves A x = b for symmetric positive (semi-)definite fixed-size A by
// LDL^T without pivoting. Pivots <= tiny are treated as zero (that component
// of the transformed solution is set to 0): never divides by ~0.
template <int N>
[[nodiscard]] Eigen::Matrix<double, N, 1> solve_spd(const Eigen::Matrix<double, N, N>& A,
                                                    const Eigen::Matrix<double, N, 1>& b, double tiny) noexcept {
  Eigen::Matrix<double, N, N> L = Eigen::Matrix<double, N, N>::Identity();
  Eigen::Matrix<double, N, 1> d, dinv;
  for (int j = 0; j < N; ++j) {
    double djj = A(j, j);
    for (int k = 0; k < j; ++k) djj -= L(j, k) * L(j, k) * d(k);
    d(j) = djj;
    dinv(j) = (djj > tiny) ? 1.0 / djj : 0.0;
    for (int i = j + 1; i < N; ++i) {
      double lij = A(i, j);
      for (int k = 0; k < j; ++k) lij -= L(i, k) * L(j, k) * d(k);
      L(i, j) = lij * dinv(j);
    }
  }
  Eigen::Matrix<double, N, 1> y;
  for (int i = 0; i < N; ++i) {
    double s = b(i);
    for (int k = 0; k < i; ++k) s -= L(i, k) * y(k);
    y(i) = s;
  }
  for (int i = 0; i < N; ++i) y(i) *= dinv(i);
  Eigen::Matrix<double, N, 1> x;
  for (int i = N - 1; i >= 0; --i) {
    double s = y(i);
    for (int k = i + 1; k < N; ++k) s -= L(k, i) * x(k);
    x(i) = s;
  }
  return x;
}

[[nodiscard]] double triple(const Vec3& a, const Vec3& b, const Vec3& c) noexcept { return a.dot(b.cross(c)); }

// Unnormalised null vector by cofactors: n_j = (-1)^j det(W without column j).
// W n = 0 is the Laplace expansion of a 4x4 determinant with a repeated row.
[[nodiscard]] Vec4 cofactor_null_vector(const Mat34& W) noexcept {
  const Vec3 w0 = W.col(0), w1 = W.col(1), w2 = W.col(2), w3 = W.col(3);
  return {triple(w1, w2, w3), -triple(w0, w2, w3), triple(w0, w1, w3), -triple(w0, w1, w2)};
}

struct NullSpace {
  Vec4 n;          // unit, n(0) >= 0
  Vec4 cofactors;  // unnormalised
  bool rank_full;  // false: W rank < 3, cofactors unusable
};

[[nodiscard]] Vec4 fix_sign(Vec4 n) noexcept {
  if (n(0) < 0.0) n = -n;
  if (n(0) == 0.0) {  // sign of the first non-zero component instead
    for (int i = 1; i < kNumCables; ++i) {
      if (n(i) != 0.0) {
        if (n(i) < 0.0) n = -n;
        break;
      }
    }
  }
  return n;
}

[[nodiscard]] NullSpace null_space(const Mat34& W) noexcept {
  NullSpace out;
  out.cofactors = cofactor_null_vector(W);
  // Rank test on squared norms: |cofactors| > 1e-12 max_j |w_j|^3.
  const double scale2 = W.colwise().squaredNorm().maxCoeff();
  const double nrm2 = out.cofactors.squaredNorm();
  if (nrm2 > 1e-24 * scale2 * scale2 * scale2 && nrm2 > 0.0 && std::isfinite(nrm2)) {
    out.n = fix_sign(out.cofactors / std::sqrt(nrm2));
    out.rank_full = true;
    return out;
  }
  out.rank_full = false;
  if (!all_finite(W) || !(scale2 > 0.0)) {
    out.n = Vec4::Constant(0.5);  // W unusable: a unit vector, nothing more
    return out;
  }
  // Rank-deficient W: null space has dimension >= 2; take the eigenvector of
  // W^T W with the smallest eigenvalue (fixed-size, no allocation).
  const Mat4 WtW = W.transpose() * W;
  const Eigen::SelfAdjointEigenSolver<Mat4> es(WtW);
  Vec4 n = es.eigenvectors().col(0);
  const double nn = n.norm();
  out.n = (nn > 0.0 && std::isfinite(nn)) ? fix_sign(n / nn) : Vec4::Constant(0.5);
  return out;
}

// Minimum-norm particular solution T_p = W^T (W W^T)^-1 f.
// Full rank: solve the best-conditioned 3x3 sub-system (drop the cable j
// with the largest cofactor |n_j|, Cramer's rule with determinant +-n_j),
// then remove the null-space component: exact in exact arithmetic and better
// conditioned than forming W W^T. Rank-deficient: pseudo-solve of the normal
// equations (least squares).
[[nodiscard]] Vec4 particular_solution(const Mat34& W, const Vec3& f, const NullSpace& ns) noexcept {
  if (ns.rank_full) {
    int j = 0;
    ns.cofactors.cwiseAbs().maxCoeff(&j);
    int idx[3];
    for (int k = 0, m = 0; k < kNumCables; ++k) {
      if (k != j) idx[m++] = k;
    }
    const Vec3 a = W.col(idx[0]), b = W.col(idx[1]), c = W.col(idx[2]);
    const double D = triple(a, b, c);
    Vec4 T = Vec4::Zero();
    T(idx[0]) = triple(f, b, c) / D;
    T(idx[1]) = triple(a, f, c) / D;
    T(idx[2]) = triple(a, b, f) / D;
    return T - ns.n.dot(T) * ns.n;
  }
  const Mat3 WWt = W * W.transpose();
  const Vec3 y = solve_spd<3>(WWt, f, 1e-12 * (WWt.trace() + 1e-300));
  return W.transpose() * y;
}

enum class Bound : unsigned char { kFree, kLower, kUpper };

struct QpResult {
  Vec4 T;
  int iterations;
};

// min 0.5 T^T H T - c^T T over the box lo <= T <= hi (the header's objective
// divided by 2).
struct BoxQp {
  Mat4 H;
  Vec4 c;
  double lo, hi;
  double pivot_tiny;  // solve_spd: pivots at or below this count as zero
};

// H = W^T Q W + eps I, c = W^T Q f + eps T_ref, Q = diag(1, 1, vertical_weight).
[[nodiscard]] BoxQp make_box_qp(const Mat34& W, const Vec3& f, const Vec4& T_ref, const TensionSettings& s) noexcept {
  BoxQp qp;
  qp.lo = s.tension_min_N;
  qp.hi = s.tension_max_N;
  const double vw = (s.vertical_weight > 0.0 && std::isfinite(s.vertical_weight)) ? s.vertical_weight : 0.0;
  const double eps = (s.regularisation > 1e-14 && std::isfinite(s.regularisation)) ? s.regularisation : 1e-14;
  const Vec3 qdiag(1.0, 1.0, vw);
  const Mat34 QW = qdiag.asDiagonal() * W;
  qp.H = W.transpose() * QW + eps * Mat4::Identity();
  qp.c = QW.transpose() * f + eps * T_ref;
  qp.pivot_tiny = 1e-13 * qp.H.diagonal().maxCoeff();
  return qp;
}

// The iterate and its working set: the bound each component is held at.
struct ActiveSet {
  Vec4 T;
  std::array<Bound, kNumCables> status;
};

// Start: the clamp of the unconstrained minimiser, clamped components in
// the working set.
[[nodiscard]] ActiveSet clamped_start(const BoxQp& qp, const Vec4& T_unc, const Vec4& T_ref) noexcept {
  ActiveSet w;
  for (int i = 0; i < kNumCables; ++i) {
    const double v = all_finite(T_unc) ? T_unc(i) : T_ref(i);
    if (v <= qp.lo) {
      w.T(i) = qp.lo;
      w.status[i] = Bound::kLower;
    } else if (v >= qp.hi) {
      w.T(i) = qp.hi;
      w.status[i] = Bound::kUpper;
    } else {
      w.T(i) = v;
      w.status[i] = Bound::kFree;
    }
  }
  return w;
}

// Minimiser over the free components, fixed ones held at their bounds, into
// T_sub. False if that solve came out non-finite (cannot happen with finite
// inputs).
[[nodiscard]] bool free_minimiser(const BoxQp& qp, const ActiveSet& w, const Vec4& T_unc, Vec4& T_sub) noexcept {
  int nfree = 0;
  for (int i = 0; i < kNumCables; ++i) nfree += (w.status[i] == Bound::kFree) ? 1 : 0;
  T_sub = w.T;
  if (nfree == kNumCables) {
    T_sub = T_unc;
  } else if (nfree > 0) {
    Mat4 M = qp.H;
    Vec4 rhs = qp.c;
    for (int j = 0; j < kNumCables; ++j) {
      if (w.status[j] == Bound::kFree) continue;
      rhs -= qp.H.col(j) * w.T(j);
    }
    for (int j = 0; j < kNumCables; ++j) {
      if (w.status[j] == Bound::kFree) continue;
      M.row(j).setZero();
      M.col(j).setZero();
      M(j, j) = 1.0;
      rhs(j) = w.T(j);
    }
    T_sub = solve_spd<4>(M, rhs, qp.pivot_tiny);
    if (!all_finite(T_sub)) return false;
  }
  return true;
}

// Longest step from w.T towards T_sub that stays in the box. If a free
// component hits a bound first: take that step, add the bound to the working
// set and return true. Otherwise return false, w unchanged.
[[nodiscard]] bool step_to_blocking_bound(const BoxQp& qp, const Vec4& T_sub, ActiveSet& w) noexcept {
  const double lo = qp.lo, hi = qp.hi;
  const Vec4 p = T_sub - w.T;
  double alpha = 1.0;
  int block = -1;
  Bound block_bound = Bound::kFree;
  for (int i = 0; i < kNumCables; ++i) {
    if (w.status[i] != Bound::kFree) continue;
    if (p(i) < 0.0 && T_sub(i) < lo) {
      const double a = (lo - w.T(i)) / p(i);
      if (a < alpha) {
        alpha = a;
        block = i;
        block_bound = Bound::kLower;
      }
    } else if (p(i) > 0.0 && T_sub(i) > hi) {
      const double a = (hi - w.T(i)) / p(i);
      if (a < alpha) {
        alpha = a;
        block = i;
        block_bound = Bound::kUpper;
      }
    }
  }
  if (block < 0) return false;
  alpha = std::max(alpha, 0.0);
  for (int i = 0; i < kNumCables; ++i) {
    if (w.status[i] == Bound::kFree) w.T(i) = clamp_box(w.T(i) + alpha * p(i), lo, hi);
  }
  w.T(block) = (block_bound == Bound::kLower) ? lo : hi;
  w.status[block] = block_bound;
  return true;
}

// KKT: multipliers of the working set are the gradient components. The
// component whose multiplier is most violated (by more than grad_tol), or -1
// if none is: T is optimal.
[[nodiscard]] int bound_to_release(const BoxQp& qp, const ActiveSet& w, double grad_tol) noexcept {
  const Vec4 g = qp.H * w.T - qp.c;
  int release = -1;
  double worst = grad_tol;
  for (int i = 0; i < kNumCables; ++i) {
    double violation = 0.0;
    if (w.status[i] == Bound::kLower)
      violation = -g(i);  // would decrease by raising T_i
    else if (w.status[i] == Bound::kUpper)
      violation = g(i);  // would decrease by lowering T_i
    if (violation > worst) {
      worst = violation;
      release = i;
    }
  }
  return release;
}

// Primal active-set method (Nocedal & Wright, Alg. 16.3) specialised to
// bound constraints, on the QP of make_box_qp.
[[nodiscard]] QpResult solve_box_qp(const Mat34& W, const Vec3& f, const Vec4& T_ref, const Vec4& T_p,
                                    const NullSpace& ns, const TensionSettings& s) noexcept {
  const BoxQp qp = make_box_qp(W, f, T_ref, s);

  // Unconstrained minimiser. Full rank W: W T = f is reachable, the eps term
  // then picks T_p + (n^T T_ref) n (up to O(eps)); solving with H directly
  // would resolve the null direction only through eps (condition ~1/eps).
  const bool analytic_free = ns.rank_full && all_finite(T_p);
  const Vec4 T_unc = analytic_free ? Vec4(T_p + ns.n.dot(T_ref - T_p) * ns.n) : solve_spd<4>(qp.H, qp.c, qp.pivot_tiny);

  ActiveSet w = clamped_start(qp, T_unc, T_ref);
  const double grad_scale =
      qp.H.cwiseAbs().maxCoeff() * std::max(std::fabs(qp.lo), std::fabs(qp.hi)) + qp.c.cwiseAbs().maxCoeff();
  const double grad_tol = 1e-14 * grad_scale;

  int it = 0;
  while (it < s.max_active_set_iterations) {
    ++it;
    Vec4 T_sub;
    if (!free_minimiser(qp, w, T_unc, T_sub)) break;  // keep T
    if (step_to_blocking_bound(qp, T_sub, w)) continue;
    for (int i = 0; i < kNumCables; ++i) w.T(i) = clamp_box(T_sub(i), qp.lo, qp.hi);
    const int release = bound_to_release(qp, w, grad_tol);
    if (release < 0) break;  // optimal
    w.status[release] = Bound::kFree;
  }
  return {w.T, it};
}

}  // namespace

Vec4 null_space_direction(const Mat34& W) noexcept { return null_space(W).n; }

TensionResult distribute_tensions(const Mat34& W, const Vec3& wanted_force_N,
                                  const TensionSettings& settings) noexcept {
  TensionResult out;
  const double lo = settings.tension_min_N, hi = settings.tension_max_N;
  if (!(std::isfinite(lo) && std::isfinite(hi) && lo <= hi)) {
    // Invalid settings (the loader rejects them): nothing is well defined.
    out.tension_N.setZero();
    out.force_N.setZero();
    out.feasible = false;
    return out;
  }
  if (!all_finite(W) || !all_finite(wanted_force_N)) {
    out.tension_N.setConstant(lo);
    out.force_N = all_finite(W) ? Vec3(W * out.tension_N) : Vec3::Zero();
    out.feasible = false;
    return out;
  }
  const double ref = std::isfinite(settings.tension_reference_N) ? settings.tension_reference_N : lo;
  const Vec4 T_ref = Vec4::Constant(ref);

  const NullSpace ns = null_space(W);
  const Vec4& n = ns.n;
  const Vec4 T_p = particular_solution(W, wanted_force_N, ns);

  if (all_finite(T_p)) {
    // lambda interval from lo <= T_p + lambda n <= hi.
    double lam_lo = -std::numeric_limits<double>::infinity();
    double lam_hi = std::numeric_limits<double>::infinity();
    const double box_tol = 1e-12 * std::max({1.0, std::fabs(lo), std::fabs(hi)});
    bool empty = false;
    for (int i = 0; i < kNumCables; ++i) {
      if (std::fabs(n(i)) < kNullComponentTiny) {
        if (T_p(i) < lo - box_tol || T_p(i) > hi + box_tol) empty = true;
        continue;
      }
      const double a = (lo - T_p(i)) / n(i), b = (hi - T_p(i)) / n(i);
      lam_lo = std::max(lam_lo, std::min(a, b));
      lam_hi = std::min(lam_hi, std::max(a, b));
    }
    if (!empty && lam_lo <= lam_hi) {
      const double lam_star = n.dot(T_ref - T_p) / n.squaredNorm();
      const double lam = clamp_box(lam_star, lam_lo, lam_hi);
      Vec4 T = T_p + lam * n;
      for (int i = 0; i < kNumCables; ++i) T(i) = clamp_box(T(i), lo, hi);
      const Vec3 force = W * T;
      // Guard (rank-deficient W, rounding at the boundary): only report
      // feasible if the force is actually produced.
      const double force_tol = 1e-9 * (1.0 + wanted_force_N.cwiseAbs().maxCoeff() + std::fabs(hi));
      if ((force - wanted_force_N).cwiseAbs().maxCoeff() <= force_tol) {
        out.tension_N = T;
        out.force_N = force;
        out.feasible = true;
        out.iterations = 0;
        return out;
      }
    }
  }

  const QpResult qp = solve_box_qp(W, wanted_force_N, T_ref, T_p, ns, settings);
  out.tension_N = qp.T;
  out.force_N = W * qp.T;
  out.feasible = false;
  out.iterations = qp.iterations;
  return out;
}

}  // namespace cdpr
