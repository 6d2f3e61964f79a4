#pragma once
// Yarn stretch of one pass segment (MODEL.md §3):
//   V = ½ k_s L (l/L − 1)² = ½ k_s (l − L)² / L,  k_s = Y π R²,
// with l = |x_b − x_a| and material length L = s_b − s_a (sliding changes L).
// Local DoFs: [x_a(3), s_a, x_b(3), s_b]. L ≤ 0 gives +inf (a line search
// must reject such a step): stretch is what keeps material length positive.
#include "sim/types.hpp"

namespace knitcal::energies {

struct StretchParams {
  double k_s = 0;  // N
};

LocalEnergy<8> stretch(const Vec<8>& q, const StretchParams& p, Need need);

}  // namespace knitcal::energies
