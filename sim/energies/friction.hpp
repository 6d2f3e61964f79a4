#pragma once
// Friction anchor spring on one arc coordinate (MODEL.md §3):
//   V = ½ k_f (s − s̄)², anchor s̄ held during a solve.
// Local DoFs: [s].
#include "sim/types.hpp"

namespace knitcal::energies {

struct FrictionParams {
  double k_f = 0;     // N/m
  double anchor = 0;  // s̄, m
};

LocalEnergy<1> friction(const Vec<1>& q, const FrictionParams& p, Need need);

}  // namespace knitcal::energies
