// Stitch wrapping (MODEL.md §3, paper eq. (2)); see wrapping.hpp for the model.
//
// Everything is computed in the 9 edge variables z = (E, a, c),
//   E = x1 − x0,  a = x4 − x0,  c = x1 − x3,
// and pulled back to the 12 local DoFs [x0, x1, x4, x3] by the constant map
// z = J·dofs (g = Jᵀ g_z, H = Jᵀ H_z J).
//
// ψ = atan2(y, x) with
//   x = (E×a)·(E×c) = v_a·v_b,  y = |E| E·(a×c) = (v_a×v_b)·e,
// so x + i·y = r·e^{iψ}, r = |v_a||v_b|. With ζ = x + i y,
//   ψ_i  = Im(ζ_i/ζ)  = (x y_i − y x_i)/r²,
//   ρ_i  = Re(ζ_i/ζ)  = (x x_i + y y_i)/r²           (ρ = ln r),
//   ψ_ij = (x y_ij − y x_ij)/r² − ρ_i ψ_j − ψ_i ρ_j.
// x and y are divided by S = |E|²|a||c| (ψ is unchanged), so that the only
// quantity that goes to zero at a degenerate triangle is the dimensionless
//   q = r²/S² = sin²∠(E,a)·sin²∠(E,c) ∈ [0, 1],
// which is also what the guard ramps on.
#include "sim/energies/wrapping.hpp"

#include <cmath>

#include <Eigen/Geometry>  // cross products

namespace knitcal::energies {
namespace {

using Vec9 = Vec<9>;
using Mat9 = Mat<9>;

// [u]× v = u × v.
Mat3 cross_matrix(const Vec3& u) {
  Mat3 m;
  m << 0, -u.z(), u.y(),
       u.z(), 0, -u.x(),
       -u.y(), u.x(), 0;
  return m;
}

// u vᵀ, evaluated (a plain Mat3 keeps the block formulas below cheap to evaluate).
Mat3 outer(const Vec3& u, const Vec3& v) {
  Mat3 m;
  m.noalias() = u * v.transpose();
  return m;
}

// g = Jᵀ g_z for E = x1 − x0, a = x4 − x0, c = x1 − x3, DoFs [x0, x1, x4, x3].
Vec<12> pull_back(const Vec9& gz) {
  Vec<12> g;
  g.segment<3>(0) = -gz.segment<3>(0) - gz.segment<3>(3);
  g.segment<3>(3) = gz.segment<3>(0) + gz.segment<3>(6);
  g.segment<3>(6) = gz.segment<3>(3);
  g.segment<3>(9) = -gz.segment<3>(6);
  return g;
}

// H = Jᵀ H_z J, rows then columns.
Mat<12> pull_back(const Mat9& Hz) {
  Eigen::Matrix<double, 12, 9> R;
  R.middleRows<3>(0) = -Hz.middleRows<3>(0) - Hz.middleRows<3>(3);
  R.middleRows<3>(3) = Hz.middleRows<3>(0) + Hz.middleRows<3>(6);
  R.middleRows<3>(6) = Hz.middleRows<3>(3);
  R.middleRows<3>(9) = -Hz.middleRows<3>(6);
  Mat<12> H;
  H.middleCols<3>(0) = -R.middleCols<3>(0) - R.middleCols<3>(3);
  H.middleCols<3>(3) = R.middleCols<3>(0) + R.middleCols<3>(6);
  H.middleCols<3>(6) = R.middleCols<3>(3);
  H.middleCols<3>(9) = -R.middleCols<3>(6);
  return H;
}

// atan2 onto (−π, π] as wrapping.hpp documents: at y = ±0, x < 0 (a⊥ and c⊥
// antiparallel) a bare atan2 returns −π for y = −0, which would make the
// energy there depend on the sign of a zero.
double signed_angle(double y, double x) { return std::atan2(y == 0 ? 0.0 : y, x); }

}  // namespace

double wrapping_angle(const Vec3& x0, const Vec3& x1, const Vec3& x4, const Vec3& x3) {
  const Vec3 E = x1 - x0, a = x4 - x0, c = x1 - x3;
  const Vec3 va = E.cross(a), vb = E.cross(c);
  const double x = va.dot(vb);
  const double y = E.norm() * c.dot(va);  // |E| E·(a×c)
  if (!(x * x + y * y > 0)) return 0.0;   // a triangle is degenerate (or NaN input)
  return signed_angle(y, x);
}

LocalEnergy<12> wrapping(const Vec<12>& dofs, const WrappingParams& p, Need need) {
  LocalEnergy<12> out;
  const Vec3 x0 = dofs.segment<3>(0), x1 = dofs.segment<3>(3);
  const Vec3 x4 = dofs.segment<3>(6), x3 = dofs.segment<3>(9);
  const Vec3 E = x1 - x0, a = x4 - x0, c = x1 - x3;

  const double EE = E.squaredNorm(), aa = a.squaredNorm(), cc = c.squaredNorm();
  const double l = std::sqrt(EE);
  const double S = EE * std::sqrt(aa * cc);
  // At a degenerate triangle the energy is the floor (wrapping.hpp): a
  // constant, so gradient and Hessian stay zero there.
  const double floor = p.degenerate_floor_fraction * 0.5 * p.k_w * p.rest_length * M_PI * M_PI;
  out.value = floor;
  if (!(S > 0) || !std::isfinite(S)) return out;  // E, a or c is zero

  const Vec3 va = E.cross(a), vb = E.cross(c);
  const double s = c.dot(va);      // E·(a×c), via v_a: accurate when a ∥ E
  const double xs = va.dot(vb) / S;  // x̂ = x/S
  const double ys = l * s / S;       // ŷ = y/S
  const double q = xs * xs + ys * ys;

  // Below q_min the ramp has w < 1e-90 and the term is set to exactly zero;
  // this keeps 1/q and 1/q² finite. Without a ramp (threshold ≤ 0) only what
  // would overflow 1/q² is cut off.
  const double theta = p.degenerate_threshold;
  const bool guarded = theta > 0;
  const double q_min = guarded ? 1e-30 * theta : 1e-150;
  if (!(q > q_min)) return out;

  const double psi = signed_angle(ys, xs);

  // C² smoothstep w(τ) = 6τ⁵ − 15τ⁴ + 10τ³, τ = q/θ (w = 1 for q ≥ θ).
  const bool ramp = guarded && q < theta;
  double w = 1, w_t = 0, w_tt = 0;
  if (ramp) {
    const double t = q / theta;
    w = t * t * t * (10 + t * (-15 + 6 * t));
    w_t = 30 * t * t * (1 - t) * (1 - t);
    w_tt = 60 * t * (1 - t) * (1 - 2 * t);
  }

  const double kL = p.k_w * p.rest_length;
  // ψ − ψ0 wrapped into [−π, π]: the energy is continuous where ψ passes ±π
  // and its only kink sits at ψ = ψ0 ± π, the energy's maximum.
  const double d = std::remainder(psi - p.rest_angle, 2 * M_PI);
  const double f = 0.5 * kL * d * d;  // paper eq. (2)
  const double f_psi = kL * d;
  // V = floor + w·(f − floor): f where the angle is defined (w = 1), the
  // floor at a degenerate triangle (w = 0); every ramp derivative below
  // acts on fr = f − floor.
  const double fr = f - floor;
  out.value = floor + w * fr;
  if (need == Need::Value) return out;

  // First derivatives of x and y in (E, a, c), divided by S (X = x_z/S, Y = y_z/S).
  // x_E = a×v_b + c×v_a, x_a = v_b×E, x_c = v_a×E (cross-product forms stay
  // accurate as v_a, v_b → 0); y_E = e s + |E| a×c, y_a = −|E| v_b, y_c = |E| v_a.
  const Vec3 e = E / l;
  const Vec3 t_ac = a.cross(c);
  const double inv_S = 1.0 / S;
  Vec9 X, Y;
  X.segment<3>(0) = (a.cross(vb) + c.cross(va)) * inv_S;
  X.segment<3>(3) = vb.cross(E) * inv_S;
  X.segment<3>(6) = va.cross(E) * inv_S;
  Y.segment<3>(0) = (s * e + l * t_ac) * inv_S;
  Y.segment<3>(3) = (-l * inv_S) * vb;
  Y.segment<3>(6) = (l * inv_S) * va;

  const double inv_q = 1.0 / q;
  const Vec9 psi_z = (xs * Y - ys * X) * inv_q;
  const Vec9 rho_z = (xs * X + ys * Y) * inv_q;

  // ∇ln D, D = S² = |E|⁴|a|²|c|²: (ln D)_z = 2m.
  Vec9 m;
  Vec9 q_z;
  if (ramp) {
    m.segment<3>(0) = (2.0 / EE) * E;
    m.segment<3>(3) = a / aa;
    m.segment<3>(6) = c / cc;
    q_z = 2.0 * q * (rho_z - m);  // = 2(x̂X + ŷY) − 2q m
  }

  Vec9 g_z = (w * f_psi) * psi_z;
  if (ramp) g_z += (fr * w_t / theta) * q_z;
  out.gradient = pull_back(g_z);
  if (need == Need::Gradient) return out;

  // H_z collects, as symmetric rank-2 updates plus second derivatives of x, y:
  //   w·(kL ψ_z ψ_zᵀ + f' ψ_zz) + f'(ψ_z w_zᵀ + w_z ψ_zᵀ) + f w_zz,
  //   ψ_zz = (x y_zz − y x_zz)/r² − ρ_z ψ_zᵀ − ψ_z ρ_zᵀ,
  //   w_zz = (w''/θ²) q_z q_zᵀ + (w'/θ) q_zz,
  //   q_zz = 2(X Xᵀ + Y Yᵀ + (x x_zz + y y_zz)/S²) − 2(q_z mᵀ + m q_zᵀ) − q(2M + 4 m mᵀ),
  // M = ½∇²ln D (block diagonal). The x_zz, y_zz terms are gathered into
  // K = γx x_zz + γy y_zz, whose (a,a) and (c,c) blocks vanish.
  const double p1 = xs * inv_S, p2 = ys * inv_S;  // x/S², y/S²
  const double c_A = w * f_psi * inv_q;
  double gamma_x = -c_A * p2, gamma_y = c_A * p1;
  Vec9 u = (0.5 * w * kL) * psi_z - (w * f_psi) * rho_z;
  double beta = 0;
  if (ramp) {
    beta = fr * w_t / theta;
    gamma_x += 2 * beta * p1;
    gamma_y += 2 * beta * p2;
    u += (f_psi * w_t / theta) * q_z;
  }
  Mat9 H_z;  // noalias: outer products straight into H_z, no temporaries
  H_z.noalias() = psi_z * u.transpose();
  H_z.noalias() += u * psi_z.transpose();

  const Mat3 I = Mat3::Identity();
  const Mat3 K_EE = gamma_x * (2 * a.dot(c) * I - outer(a, c) - outer(c, a)) +
                    gamma_y * ((s / l) * (I - outer(e, e)) + outer(e, t_ac) + outer(t_ac, e));
  const Mat3 K_Ea = gamma_x * (2 * outer(E, c) - E.dot(c) * I - outer(c, E)) -
                    gamma_y * (outer(e, vb) + l * cross_matrix(c));
  const Mat3 K_Ec = gamma_x * (2 * outer(E, a) - outer(a, E) - E.dot(a) * I) +
                    gamma_y * (outer(e, va) + l * cross_matrix(a));
  const Mat3 K_ac = gamma_x * (EE * I - outer(E, E)) - (gamma_y * l) * cross_matrix(E);
  H_z.block<3, 3>(0, 0) += K_EE;
  H_z.block<3, 3>(0, 3) += K_Ea;
  H_z.block<3, 3>(3, 0) += K_Ea.transpose();
  H_z.block<3, 3>(0, 6) += K_Ec;
  H_z.block<3, 3>(6, 0) += K_Ec.transpose();
  H_z.block<3, 3>(3, 6) += K_ac;
  H_z.block<3, 3>(6, 3) += K_ac.transpose();

  if (ramp) {
    const Vec9 v = (0.5 * fr * w_tt / (theta * theta)) * q_z - (2 * beta) * m;
    const Vec9 X2 = (2 * beta) * X, Y2 = (2 * beta) * Y, m4 = (4 * beta * q) * m;
    H_z.noalias() += q_z * v.transpose();
    H_z.noalias() += v * q_z.transpose();
    H_z.noalias() += X2 * X.transpose();
    H_z.noalias() += Y2 * Y.transpose();
    H_z.noalias() -= m4 * m.transpose();
    // −2βq M, M = blockdiag(2(I − 2eeᵀ)/|E|², (I − 2ââᵀ)/|a|², (I − 2ĉĉᵀ)/|c|²).
    const double bq = 2 * beta * q;
    H_z.block<3, 3>(0, 0) -= (2 * bq / EE) * (I - 2.0 * outer(e, e));
    H_z.block<3, 3>(3, 3) -= (bq / aa) * (I - (2.0 / aa) * outer(a, a));
    H_z.block<3, 3>(6, 6) -= (bq / cc) * (I - (2.0 / cc) * outer(c, c));
  }
  out.hessian = pull_back(H_z);
  return out;
}

}  // namespace knitcal::energies
