#include "sim/energies/loop_contact.hpp"

namespace knitcal::energies {

// V = ½ k_c (d − L)²/d for L < d, else 0; L = s_b − s_a (MODEL.md §3).
// Value and gradient vanish at L = d from both sides (C¹); the Hessian jumps
// from k_c/d to 0 there, and L = d itself takes the inactive branch, as the
// header's "L < d" says. Below d the quadratic continues through L = 0 and
// L < 0 (nodes that slid through each other), so it stays finite everywhere.
// Precondition: d > 0.
LocalEnergy<2> loop_contact(const Vec<2>& q, const LoopContactParams& p, Need need) {
  LocalEnergy<2> out;
  const double d = p.distance;
  const double gap = d - (q[1] - q[0]);  // d − L, the overlap
  if (!(gap > 0)) return out;

  const double dV_dgap = p.k_c * gap / d;
  out.value = 0.5 * dV_dgap * gap;
  if (need == Need::Value) return out;

  // ∂gap/∂s_a = +1, ∂gap/∂s_b = −1.
  out.gradient << dV_dgap, -dV_dgap;
  if (need == Need::Gradient) return out;

  const double d2V = p.k_c / d;
  out.hessian << d2V, -d2V, -d2V, d2V;
  return out;
}

}  // namespace knitcal::energies
