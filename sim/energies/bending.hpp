#pragma once
// Yarn bending with jamming over two consecutive segments a→b→c of one pass
// (MODEL.md §3, paper eq. (1)):
//   V = k_b θ² / Δu  [+ k_b (c_j − 1)(θ − θ_j)² / Δu  for θ > θ_j],
// θ = atan2(|e1×e2|, e1·e2) the turning angle, e1 = x_b − x_a, e2 = x_c − x_b,
// Δu = s_c − s_a the summed material length of both segments (s_b cancels).
// Local DoFs: [x_a(3), s_a, x_b(3), x_c(3), s_c] (11).
// Exact at θ = 0 (straight yarn) and finite as θ → π.
#include "sim/types.hpp"

namespace knitcal::energies {

struct BendingParams {
  double k_b = 0;              // bending rigidity EI, N·m²
  bool jamming = true;         // the jamming effect
  double theta_jam = 1.5707963267948966;  // θ_j, rad
  double jam_factor = 10.0;    // c_j ≥ 1
};

LocalEnergy<11> bending(const Vec<11>& q, const BendingParams& p, Need need);

// The turning angle θ ∈ [0, π] between e1 and e2 (atan2 form, robust at 0 and π).
double turning_angle(const Vec3& e1, const Vec3& e2);

}  // namespace knitcal::energies
