#include "sim/energies/yarn_contact.hpp"

#include <cmath>

namespace knitcal::energies {

namespace {

// Squared length below which a segment counts as a point, relative to
// |u|² + |v|² + |a0 − b0|² (a length ratio of 1e-12).
constexpr double kDegenerate = 1e-24;
// The 2×2 system is singular (parallel segments) when |u × v|² ≤ this · |u|²|v|².
constexpr double kParallel = 1e-12;
// Below d = kTouch · D the derivatives are returned as zero (see yarn_contact).
constexpr double kTouch = 1e-12;

double clamp01(double x) { return x < 0 ? 0.0 : (x > 1 ? 1.0 : x); }

struct Closest {
  double s = 0, t = 0;
  bool s_active = false, t_active = false;  // strictly inside (0, 1), solved for
};

// Given s, the minimising t = (b s + f)/e; if it leaves [0, 1], t is clamped
// and s re-solved for that t (a = u·u, b = u·v, c = u·r, e = v·v, f = v·r).
void clamp_t_then_s(Closest& z, double a, double b, double c, double e, double f) {
  z.t = (b * z.s + f) / e;
  if (z.t < 0) {
    z.t = 0;
    z.s = clamp01(-c / a);
  } else if (z.t > 1) {
    z.t = 1;
    z.s = clamp01((b - c) / a);
  }
}

// Clamped closest points between p(s) = a0 + s u and q(t) = b0 + t v, with
// r = a0 − b0 (Ericson, Real-Time Collision Detection §5.1.9). The unclamped
// solution uses the cross-product forms |u × v|² = |u|²|v|² − (u·v)² and
// (u × v)·(v × r) = (u·v)(v·r) − (u·r)(v·v), which keep their accuracy as the
// segments approach parallel.
Closest closest_parameters(const Vec3& u, const Vec3& v, const Vec3& r) {
  Closest z;
  const double a = u.squaredNorm(), e = v.squaredNorm(), f = v.dot(r);
  const double scale2 = a + e + r.squaredNorm();
  const bool a_point = !(a > kDegenerate * scale2);
  const bool b_point = !(e > kDegenerate * scale2);
  if (a_point && b_point) return z;  // s = t = 0, both clamped
  if (a_point) {
    z.t = clamp01(f / e);
  } else {
    const double c = u.dot(r);
    if (b_point) {
      z.s = clamp01(-c / a);
    } else {
      const double b = u.dot(v);
      const Vec3 n = u.cross(v);
      const double det = n.squaredNorm();
      const bool parallel = !(det > kParallel * a * e);
      if (!parallel) {
        z.s = clamp01(n.dot(v.cross(r)) / det);
        clamp_t_then_s(z, a, b, c, e, f);
      } else {
        // Parallel: s is fixed (clamped) at 0 or at 1, whichever gives the
        // smaller distance after t is solved (and, if t clamps, s re-solved
        // with t fixed); at most one of s, t ends up active. Trying both ends
        // (Ericson tries s = 0 only) finds the overlap end nearer to contact,
        // so below the threshold angle θ ≲ 1e-6 the distance stays exact
        // unless the segments cross inside both, where it is off by ≲ θ·L.
        Closest z1;
        z1.s = 1;
        clamp_t_then_s(z, a, b, c, e, f);
        clamp_t_then_s(z1, a, b, c, e, f);
        if ((r + z1.s * u - z1.t * v).squaredNorm() < (r + z.s * u - z.t * v).squaredNorm()) z = z1;
      }
    }
  }
  z.s_active = !a_point && z.s > 0 && z.s < 1;
  z.t_active = !b_point && z.t > 0 && z.t < 1;
  return z;
}

}  // namespace

double segment_distance(const Vec3& a0, const Vec3& a1, const Vec3& b0, const Vec3& b1) {
  const Vec3 u = a1 - a0, v = b1 - b0, r = a0 - b0;
  const Closest z = closest_parameters(u, v, r);
  return (r + z.s * u - z.t * v).norm();
}

// V = φ(d), φ(d) = ½ k (D − d)²/D for d < D, else 0; d the closest distance
// between segments A and B. Derivatives go through f = d² = min_z g(x, z),
// g = |w|², w = (1−s) a0 + s a1 − (1−t) b0 − t b1, z = (s, t), z* found by
// closest_parameters. With J = ∂w/∂x = α ⊗ I₃, α = (1−s, s, −(1−t), −t):
//   ∇f = 2 Jᵀw,  ∇²f = 2 (JᵀJ − C_A M_A⁻¹ C_Aᵀ)
// where A is the set of active parameters (strictly inside (0, 1)), and for
// u = a1 − a0, v = b1 − b0 (½ of g_xz and g_zz):
//   c_s = [−w; w; 0; 0] + α ⊗ u,  c_t = [0; 0; w; −w] − α ⊗ v,
//   M = [[|u|², −u·v], [−u·v, |v|²]]
// (the Schur complement over A only; A empty leaves JᵀJ). The chain rule
// through V = φ(√f), V_f = φ'/(2d), V_ff = (φ'' − φ'/d)/(4d²) = k/(4d³), with
// n = w/d, g = Jᵀn, gives
//   ∇V = φ'(d) α ⊗ n,
//   ∇²V = ααᵀ ⊗ [φ'' nnᵀ + (φ'/d)(I − nnᵀ)] − (φ'/d) C_A M_A⁻¹ C_Aᵀ,
// which is V_ff ∇f∇fᵀ + V_f ∇²f with the O(1/d) parts along n cancelled
// analytically (k/d + φ'/d = k/D = φ''). φ' = −k (D − d)/D. The Hessian is
// symmetric bit for bit (the Schur term is added as rank-one y yᵀ updates).
//
// Edge cases (documented choices):
//  * d ≥ D (including d = D exactly): value, gradient and Hessian 0. Value
//    and gradient vanish as d → D from below (C¹); the Hessian jumps.
//  * Regime changes (a parameter reaching 0 or 1, i.e. the active set
//    changing): f is C¹ there and the Hessian jumps; at the boundary itself the
//    parameter counts as clamped.
//  * Parallel segments (|u × v|² ≤ 1e-12 |u|²|v|²): the minimiser is not
//    unique when the segments overlap. s is fixed at the value the algorithm
//    picks (0 or 1, whichever is nearer, or the clamped re-solve once t
//    clamps; see closest_parameters), so at most one parameter is active.
//    Value and gradient are finite; f is not differentiable there in
//    directions that rotate a segment out of parallel (the minimiser jumps), so
//    the returned gradient is one element of the generalised gradient — exact
//    for motions that keep the segments parallel (e.g. translating one
//    segment). The Hessian is discontinuous across the threshold.
//  * Zero-length segment (|u|² ≤ 1e-24 (|u|² + |v|² + |a0 − b0|²)): treated as
//    the point a0 (s = 0, clamped); likewise for B. f is not differentiable
//    there with respect to the segment's own end points.
//  * d → 0 (the centrelines intersect): V_f ~ 1/d and the Hessian's (φ'/d)
//    terms blow up although ∇V stays finite, and the Schur complement cancels
//    O(k/d) terms, so Hessian round-off grows like ε·L/d. Below d = 1e-12 D
//    the value is returned with zero gradient and Hessian (a regularisation;
//    far outside any physical state, since the penalty grows as d falls).
// Precondition: D > 0 and finite input.
LocalEnergy<12> yarn_contact(const Vec<12>& q, const YarnContactParams& p, Need need) {
  LocalEnergy<12> out;
  const double D = p.distance;
  const Vec3 a0 = q.segment<3>(0), a1 = q.segment<3>(3), b0 = q.segment<3>(6), b1 = q.segment<3>(9);
  const Vec3 u = a1 - a0, v = b1 - b0;
  const Closest z = closest_parameters(u, v, a0 - b0);
  const Vec3 w = (a0 + z.s * u) - (b0 + z.t * v);
  const double f = w.squaredNorm();
  if (!(f < D * D)) return out;

  const double k = p.k;
  const double d = std::sqrt(f);
  const double gap = D - d;
  out.value = 0.5 * k * gap * gap / D;
  if (need == Need::Value || !(d >= kTouch * D)) return out;

  const double dphi = -k * gap / D;  // φ'(d)
  const Vec3 n = w / d;
  const double alpha[4] = {1 - z.s, z.s, -(1 - z.t), -z.t};
  for (int i = 0; i < 4; ++i) out.gradient.segment<3>(3 * i) = (dphi * alpha[i]) * n;
  if (need == Need::Gradient) return out;

  const double c0 = dphi / d;  // φ'/d < 0
  const Mat3 nnT = n * n.transpose();
  const Mat3 P = (k / D) * nnT + c0 * (Mat3::Identity() - nnT);
  Mat<12>& H = out.hessian;
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) H.block<3, 3>(3 * i, 3 * j) = (alpha[i] * alpha[j]) * P;

  if (!z.s_active && !z.t_active) return out;
  // −(φ'/d) C_A M_A⁻¹ C_Aᵀ = Σ y yᵀ: with σ² = −φ'/d > 0 and M⁻¹ = L Lᵀ
  // (L lower triangular, L₂₂ = 1/|v|, L₁₁ = √(|v|²/det), L₂₁ = (u·v)/√(|v|² det)),
  // y₂ = σ c_t/|v| and y₁ = σ (|v|² c_s + (u·v) c_t)/√(|v|² det). Rank-one
  // updates y yᵀ keep the Hessian symmetric bit for bit.
  const double sigma = std::sqrt(-c0);
  Vec<12> c_s, c_t;
  if (z.s_active) {
    for (int i = 0; i < 4; ++i) c_s.segment<3>(3 * i) = alpha[i] * u;
    c_s.segment<3>(0) -= w;
    c_s.segment<3>(3) += w;
  }
  if (z.t_active) {
    for (int i = 0; i < 4; ++i) c_t.segment<3>(3 * i) = -alpha[i] * v;
    c_t.segment<3>(6) += w;
    c_t.segment<3>(9) -= w;
  }
  if (z.t_active) {
    const Vec<12> y = (sigma / v.norm()) * c_t;
    H.noalias() += y * y.transpose();
  }
  if (z.s_active && z.t_active) {
    const double e = v.squaredNorm();
    const double det = u.cross(v).squaredNorm();  // |u|²|v|² − (u·v)²
    const Vec<12> y = (sigma / std::sqrt(e * det)) * (e * c_s + u.dot(v) * c_t);
    H.noalias() += y * y.transpose();
  } else if (z.s_active) {
    const Vec<12> y = (sigma / u.norm()) * c_s;
    H.noalias() += y * y.transpose();
  }
  return out;
}

}  // namespace knitcal::energies
