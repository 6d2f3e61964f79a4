#pragma once
// Loop contact between consecutive nodes of a pass (MODEL.md §3):
//   V = ½ k_c (d − L)² / d  for L < d, else 0;  L = s_b − s_a.
// C¹ at L = d. Local DoFs: [s_a, s_b].
#include "sim/types.hpp"

namespace knitcal::energies {

struct LoopContactParams {
  double k_c = 0;       // N
  double distance = 0;  // d, m
};

LocalEnergy<2> loop_contact(const Vec<2>& q, const LoopContactParams& p, Need need);

}  // namespace knitcal::energies
