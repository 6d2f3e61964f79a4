// Bending with jamming (MODEL.md §3, paper eq. (1)).
//
// Formulation. Write F(θ) = k_b θ² [+ k_b (c_j − 1)(θ − θ_j)² for θ > θ_j], so
// V = F(θ)/Δu. F is differentiated not through θ but through u = cos θ = t1·t2
// (t = e/|e|), which is a smooth function of e1, e2 everywhere, also at θ = 0
// and θ = π: with Φ(u) = F(arccos u),
//   ∇Φ = −A ∇u,   ∇²Φ = C ∇u∇uᵀ − A ∇²u,
//   A = F'(θ)/sin θ,   C = (F''(θ) − F'(θ) cot θ)/sin²θ.
// For the k_b θ² part, A = 2k_b θ/sin θ and C = 2k_b (1 − θ cot θ)/sin²θ are
// even analytic functions of θ (A → 2k_b, C → 2k_b/3 as θ → 0), evaluated by
// their Taylor series below θ = 1e-2, so the term is exact at and near θ = 0
// without ever forming the undefined bending normal.
//
// Near θ = π the energy has a genuine cone (θ ≈ π − |e⊥|/|e|): A ~ 1/sin θ,
// C ~ 1/sin³θ, while ∇u ~ sin θ, so the gradient stays bounded and the Hessian
// grows like 1/sin θ. sin θ is clamped from below at kSinFloor = 1e-8, the
// level at which its own round-off (a few ulp, absolute) reaches ~1e-7
// relative. Above π − 1e-8 the result is therefore a finite regularisation,
// continuous in the configuration but no longer an exact derivative: the
// gradient goes continuously to 0 at the exact fold (where its direction is
// undefined) and the Hessian is bounded by ~2π c_j k_b/(sin_floor |e|² Δu).
// The jamming coefficients divide by the same clamped sin θ; this assumes
// θ_j well inside (0, π), as in every preset (θ_j = π/2).
//
// Degenerate input (the header leaves it open; this is what happens):
//  - Δu ≤ 0 (or NaN): value +inf (an infeasible state a line search must
//    reject), gradient and Hessian zero.
//  - a segment shorter than kMinSegmentLength: θ is undefined; treated as
//    straight, i.e. value, gradient and Hessian all zero.
#include "sim/energies/bending.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>

namespace knitcal::energies {
namespace {

// Far below any physical length; only keeps 1/|e|² finite.
constexpr double kMinSegmentLength = 1e-100;  // m
constexpr double kSinFloor = 1e-8;
// Below this θ the series of θ/sin θ and (1 − θ cot θ)/sin²θ through θ⁶ are
// exact to double precision (the next terms are ≤ 1e-3 θ⁸ ≤ 1e-19); above it
// the closed forms lose at most ~3ε/θ² ≤ 7e-12 relative to cancellation.
constexpr double kSeriesBelow = 1e-2;

constexpr int kXa = 0, kSa = 3, kXb = 4, kXc = 7, kSc = 10;

struct AngleTerms {
  double F;  // F(θ)
  double A;  // F'(θ)/sin θ
  double C;  // (F''(θ) − F'(θ) cot θ)/sin²θ
};

AngleTerms angle_terms(double theta, double sin_t, double cos_t, const BendingParams& p) {
  const double s = std::max(sin_t, kSinFloor);
  double r, q;  // θ/sin θ and (1 − θ cot θ)/sin²θ
  if (theta < kSeriesBelow) {
    const double t2 = theta * theta;
    r = 1.0 + t2 * (1.0 / 6 + t2 * (7.0 / 360 + t2 * (31.0 / 15120)));
    q = 1.0 / 3 + t2 * (2.0 / 15 + t2 * (2.0 / 63 + t2 * (4.0 / 675)));
  } else {
    r = theta / s;
    q = (1.0 - r * cos_t) / (s * s);
  }
  AngleTerms out{p.k_b * theta * theta, 2.0 * p.k_b * r, 2.0 * p.k_b * q};
  if (p.jamming && theta > p.theta_jam) {
    // Paper eq. (1) jamming; value and F' vanish at θ_j, so V is C¹ there.
    const double kj = p.k_b * (p.jam_factor - 1.0);
    const double dt = theta - p.theta_jam;
    out.F += kj * dt * dt;
    out.A += 2.0 * kj * dt / s;
    out.C += 2.0 * kj * (1.0 - dt * cos_t / s) / (s * s);
  }
  return out;
}

}  // namespace

double turning_angle(const Vec3& e1, const Vec3& e2) {
  return std::atan2(e1.cross(e2).norm(), e1.dot(e2));
}

LocalEnergy<11> bending(const Vec<11>& q, const BendingParams& p, Need need) {
  LocalEnergy<11> out;
  const double du = q[kSc] - q[kSa];
  if (!(du > 0.0)) {
    out.value = std::numeric_limits<double>::infinity();
    return out;
  }
  const Vec3 e1 = q.segment<3>(kXb) - q.segment<3>(kXa);
  const Vec3 e2 = q.segment<3>(kXc) - q.segment<3>(kXb);
  const double l1 = e1.norm(), l2 = e2.norm();
  if (!(l1 >= kMinSegmentLength && l2 >= kMinSegmentLength)) return out;

  const Vec3 t1 = e1 / l1, t2 = e2 / l2;
  // Unit vectors keep sin and cos consistent (s² + c² = 1 to rounding) and
  // scale-free, so tiny segments do not underflow |e1 × e2|².
  const double sin_t = t1.cross(t2).norm();
  const double cos_t = t1.dot(t2);
  const double theta = std::atan2(sin_t, cos_t);
  const AngleTerms at = angle_terms(theta, sin_t, cos_t, p);

  const double inv_du = 1.0 / du;
  out.value = at.F * inv_du;
  if (need == Need::Value) return out;

  // ∇u = (w1/l1, w2/l2); |w1| = |w2| = sin θ, so A·w stays bounded near π.
  // An exactly straight or exactly folded stencil has no bending direction;
  // zeroing w there removes the O(ε) residue of t1·t2 ≠ ±1 and makes the
  // force exactly 0 (at the fold this is the documented regularisation).
  const bool collinear = sin_t == 0.0;
  const Vec3 w1 = collinear ? Vec3::Zero() : Vec3(t2 - cos_t * t1);
  const Vec3 w2 = collinear ? Vec3::Zero() : Vec3(t1 - cos_t * t2);
  const Vec3 gu1 = w1 / l1, gu2 = w2 / l2;
  const Vec3 g1 = (-at.A * inv_du) * gu1;  // ∂V/∂e1
  const Vec3 g2 = (-at.A * inv_du) * gu2;  // ∂V/∂e2
  const double g_du = -out.value * inv_du;  // ∂V/∂Δu

  out.gradient.segment<3>(kXa) = -g1;
  out.gradient.segment<3>(kXb) = g1 - g2;
  out.gradient.segment<3>(kXc) = g2;
  out.gradient[kSa] = -g_du;
  out.gradient[kSc] = g_du;
  if (need == Need::Gradient) return out;

  // ∇²u: ∂²u/∂e1² = −(c P1 + t1w1ᵀ + w1t1ᵀ)/l1², ∂²u/∂e1∂e2 = P1P2/(l1 l2),
  // with P = I − t tᵀ, c = cos θ.
  const Mat3 I = Mat3::Identity();
  const Mat3 T1 = t1 * t1.transpose(), T2 = t2 * t2.transpose();
  const Mat3 P1 = I - T1, P2 = I - T2;
  const Mat3 P1P2 = (I - T1 - T2) + cos_t * (t1 * t2.transpose());
  const double A = at.A * inv_du, C = at.C * inv_du;
  const double inv_l11 = 1.0 / (l1 * l1), inv_l22 = 1.0 / (l2 * l2), inv_l12 = 1.0 / (l1 * l2);
  // Sums are grouped as symmetric parts (M + Mᵀ) so that the Hessian is
  // symmetric bit for bit, which assemblers reading one triangle rely on;
  // the outer products are formed before scaling because Eigen would fold
  // the scalar into one factor.
  const Mat3 S1 = t1 * w1.transpose(), S2 = t2 * w2.transpose();
  const Mat3 W11 = w1 * w1.transpose(), W22 = w2 * w2.transpose();
  const Mat3 H11 = (C * inv_l11) * W11 + (A * inv_l11) * (cos_t * P1 + (S1 + S1.transpose()));
  const Mat3 H22 = (C * inv_l22) * W22 + (A * inv_l22) * (cos_t * P2 + (S2 + S2.transpose()));
  const Mat3 H12 = (C * inv_l12) * (w1 * w2.transpose()) - (A * inv_l12) * P1P2;
  // Mixed e–Δu and Δu–Δu second derivatives of F/Δu.
  const Vec3 h1 = -g1 * inv_du, h2 = -g2 * inv_du;
  const double h_du = 2.0 * out.value * inv_du * inv_du;

  // Chain rule through e1 = x_b − x_a, e2 = x_c − x_b, Δu = s_c − s_a.
  auto& H = out.hessian;
  H.block<3, 3>(kXa, kXa) = H11;
  H.block<3, 3>(kXa, kXb) = H12 - H11;
  H.block<3, 3>(kXa, kXc) = -H12;
  H.block<3, 3>(kXb, kXb) = (H11 + H22) - (H12 + H12.transpose());
  H.block<3, 3>(kXb, kXc) = H12 - H22;
  H.block<3, 3>(kXc, kXc) = H22;
  H.block<3, 3>(kXb, kXa) = H.block<3, 3>(kXa, kXb).transpose();
  H.block<3, 3>(kXc, kXa) = H.block<3, 3>(kXa, kXc).transpose();
  H.block<3, 3>(kXc, kXb) = H.block<3, 3>(kXb, kXc).transpose();

  const Vec3 hb = h1 - h2;
  H.block<3, 1>(kXa, kSa) = h1;
  H.block<3, 1>(kXa, kSc) = -h1;
  H.block<3, 1>(kXb, kSa) = -hb;
  H.block<3, 1>(kXb, kSc) = hb;
  H.block<3, 1>(kXc, kSa) = -h2;
  H.block<3, 1>(kXc, kSc) = h2;
  for (int i : {kXa, kXb, kXc}) {
    H.block<1, 3>(kSa, i) = H.block<3, 1>(i, kSa).transpose();
    H.block<1, 3>(kSc, i) = H.block<3, 1>(i, kSc).transpose();
  }
  H(kSa, kSa) = h_du;
  H(kSc, kSc) = h_du;
  H(kSa, kSc) = -h_du;
  H(kSc, kSa) = -h_du;
  return out;
}

}  // namespace knitcal::energies
