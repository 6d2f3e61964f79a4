#pragma once
// Friction anchor spring on one arc coordinate (MODEL.md §3):
//   V = ½ k_f (s − s̄)², anchor s̄ held during a solve.
// With a finite slip radius r = μN/k_f (the consistent scheme, simulator.hpp)
// the spring is capped at the Coulomb force beyond r:
//   V = ½ k_f d² for |d| ≤ r,  k_f r (|d| − r/2) beyond,  d = s − s̄,
// the return-mapping potential of stick–slip: its minimiser is the fixed point
// of "solve with the anchor held, then project it", reached in one solve.
// Local DoFs: [s].
#include <limits>

#include "sim/types.hpp"

namespace knitcal::energies {

struct FrictionParams {
  double k_f = 0;     // N/m
  double anchor = 0;  // s̄, m
  double slip_radius = std::numeric_limits<double>::infinity();  // r, m (∞: held anchor)
};

LocalEnergy<1> friction(const Vec<1>& q, const FrictionParams& p, Need need);

}  // namespace knitcal::energies
