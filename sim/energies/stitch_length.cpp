#include "sim/energies/stitch_length.hpp"

namespace knitcal::energies {

// V = ½ k_l L_c (l_c/L_c − 1)² = ½ k_l (l_c − L_c)²/L_c, l_c = s1 − s0
// (paper eq. (3)). Quadratic in l_c, so it is smooth for every l_c, including
// l_c ≤ 0; the strain is formed from (l_c − L_c) to avoid cancellation near
// rest. Precondition: L_c > 0 (a rest material length from the layout; the
// caller's parameter check enforces it).
LocalEnergy<2> stitch_length(const Vec<2>& q, const StitchLengthParams& p, Need need) {
  LocalEnergy<2> out;
  const double L_c = p.rest_length;
  const double r = (q[1] - q[0]) - L_c;
  const double strain = r / L_c;
  out.value = 0.5 * p.k_l * r * strain;
  if (need == Need::Value) return out;

  const double dV = p.k_l * strain;  // dV/dl_c
  out.gradient << -dV, dV;
  if (need == Need::Gradient) return out;

  const double d2V = p.k_l / L_c;
  out.hessian << d2V, -d2V, -d2V, d2V;
  return out;
}

}  // namespace knitcal::energies
