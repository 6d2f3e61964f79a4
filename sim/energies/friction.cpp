#include "sim/energies/friction.hpp"

namespace knitcal::energies {

// V = ½ k_f (s − s̄)² (MODEL.md §3): the anchored spring of Coulomb friction.
// The anchor s̄ is a parameter during a solve, so the term is an exact
// quadratic in s; the anchor update (|k_f (s − s̄)| ≤ μN) happens elsewhere.
LocalEnergy<1> friction(const Vec<1>& q, const FrictionParams& p, Need need) {
  LocalEnergy<1> out;
  const double slip = q[0] - p.anchor;
  out.value = 0.5 * p.k_f * slip * slip;
  if (need == Need::Value) return out;
  out.gradient[0] = p.k_f * slip;
  if (need == Need::Gradient) return out;
  out.hessian(0, 0) = p.k_f;
  return out;
}

}  // namespace knitcal::energies
