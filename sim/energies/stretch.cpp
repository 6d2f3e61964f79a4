#include "sim/energies/stretch.hpp"

#include <cmath>
#include <limits>

namespace knitcal::energies {

// V = ½ k_s (l − L)²/L = ½ k_s (l²/L − 2l + L)  (MODEL.md §3).
// With u = l/L and the strain ε = u − 1, the scalar derivatives are
//   V_l  = k ε,            V_L  = ½ k (1 − u²) = −½ k ε (ε + 2),
//   V_ll = k / L,          V_lL = −k u / L,     V_LL = k u² / L,
// and through l = |x_b − x_a|, e = (x_b − x_a)/l, ∂l/∂x_b = e,
// ∂²l/∂x_b² = (I − eeᵀ)/l; through L = s_b − s_a, ∂L/∂s_b = 1 = −∂L/∂s_a.
// ε and V_l/l = k ε / l are formed from (l − L) directly so that near rest
// they carry no cancellation error.
//
// Edge cases (documented choices):
//  * L ≤ 0 (or NaN): value +inf, zero derivatives: no material, and a line
//    search must reject the step.
//  * L so small that a second-derivative coefficient overflows a double
//    (e.g. L ≲ 1e-100 m at l ~ 1 mm, where V_LL = k l²/L³): treated like
//    L ≤ 0. The rule does not depend on `need`, so a value-only evaluation in
//    a line search agrees with the Newton evaluation on what is admissible.
//  * l = 0 (coincident nodes, or |x_b − x_a|² below the smallest normal
//    double, where sqrt has lost precision): V = ½ k (l²/L + L) − k l is the
//    sum of a smooth part and the cone −k l, whose gradient −k e has no
//    direction at l = 0 and whose Hessian −k (I − eeᵀ)/l is unbounded as
//    l → 0 from any direction. We return the derivatives of the smooth part
//    only: the cone's gradient is taken as 0, the symmetric limit
//    ½[g(+δe) + g(−δe)] as δ → 0, and its (negative semi-definite) Hessian
//    is dropped, which is also what a PSD projection would keep.
LocalEnergy<8> stretch(const Vec<8>& q, const StretchParams& p, Need need) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  LocalEnergy<8> out;

  const double L = q[7] - q[3];
  if (!(L > 0)) {
    out.value = kInf;
    return out;
  }
  const double k = p.k_s;
  const Vec3 dx = q.segment<3>(4) - q.segment<3>(0);
  const double l2 = dx.squaredNorm();
  const bool coincident = !(l2 >= std::numeric_limits<double>::min());
  const double l = coincident ? 0.0 : std::sqrt(l2);

  const double r = l - L;
  const double strain = r / L;  // ε = l/L − 1
  const double u = l / L;

  const double V = 0.5 * k * r * strain;
  const double V_l = k * strain;
  const double V_L = -0.5 * k * strain * (strain + 2.0);
  const double V_ll = k / L;
  const double V_lL = -k * u / L;
  const double V_LL = k * u * u / L;
  const double V_l_over_l = coincident ? 0.0 : k * strain / l;
  if (!std::isfinite(V) || !std::isfinite(V_l) || !std::isfinite(V_L) || !std::isfinite(V_ll) ||
      !std::isfinite(V_lL) || !std::isfinite(V_LL) || !std::isfinite(V_l_over_l)) {
    out.value = kInf;
    return out;
  }

  out.value = V;
  if (need == Need::Value) return out;

  // Smooth-part derivatives at coincidence (see above): ∂/∂x_b of ½k|dx|²/L
  // is k dx/L, and of its L-derivative ½k(1 − |dx|²/L²) is −k dx/L².
  const Vec3 e = coincident ? Vec3::Zero() : Vec3(dx / l);
  const Vec3 g_x = coincident ? Vec3(V_ll * dx) : Vec3(V_l * e);
  out.gradient.segment<3>(0) = -g_x;
  out.gradient[3] = -V_L;
  out.gradient.segment<3>(4) = g_x;
  out.gradient[7] = V_L;
  if (need == Need::Gradient) return out;

  // B = ∂²V/∂x_b² = V_ll eeᵀ + (V_l/l)(I − eeᵀ); at coincidence k/L · I.
  const Mat3 eeT = e * e.transpose();
  const Mat3 B = coincident ? Mat3(V_ll * Mat3::Identity())
                            : Mat3(V_ll * eeT + V_l_over_l * (Mat3::Identity() - eeT));
  // c = ∂²V/∂x_b∂L = V_lL e = −k dx/L² (the same expression at coincidence).
  const Vec3 c = coincident ? Vec3(-(k / (L * L)) * dx) : Vec3(V_lL * e);
  // At coincidence V_LL = k l²/L³ is evaluated with l = 0; the smooth part's
  // exact value k|dx|²/L³ is below k·DBL_MIN/L³ there.

  Mat<8>& H = out.hessian;
  H.block<3, 3>(0, 0) = B;
  H.block<3, 3>(4, 4) = B;
  H.block<3, 3>(0, 4) = -B;
  H.block<3, 3>(4, 0) = -B;
  H.block<3, 1>(4, 7) = c;
  H.block<3, 1>(4, 3) = -c;
  H.block<3, 1>(0, 7) = -c;
  H.block<3, 1>(0, 3) = c;
  H.block<1, 3>(7, 4) = c.transpose();
  H.block<1, 3>(3, 4) = -c.transpose();
  H.block<1, 3>(7, 0) = -c.transpose();
  H.block<1, 3>(3, 0) = c.transpose();
  H(3, 3) = V_LL;
  H(7, 7) = V_LL;
  H(3, 7) = -V_LL;
  H(7, 3) = -V_LL;
  return out;
}

}  // namespace knitcal::energies
