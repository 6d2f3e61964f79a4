#include "sim/energies/friction.hpp"

#include <cmath>

namespace knitcal::energies {

// V = ½ k_f (s − s̄)² within the slip radius, linear (the Coulomb force
// k_f r = μN) beyond it (MODEL.md §3; friction.hpp). C¹, convex; the Hessian
// is k_f inside and 0 outside. The anchor update happens elsewhere.
LocalEnergy<1> friction(const Vec<1>& q, const FrictionParams& p, Need need) {
  LocalEnergy<1> out;
  const double slip = q[0] - p.anchor;
  const double r = p.slip_radius;
  const bool sticks = std::abs(slip) <= r;
  out.value = sticks ? 0.5 * p.k_f * slip * slip : p.k_f * r * (std::abs(slip) - 0.5 * r);
  if (need == Need::Value) return out;
  out.gradient[0] = sticks ? p.k_f * slip : std::copysign(p.k_f * r, slip);
  if (need == Need::Gradient) return out;
  out.hessian(0, 0) = sticks ? p.k_f : 0.0;
  return out;
}

}  // namespace knitcal::energies
