#pragma once
// Stitch length of one pass through a stitch contact (paper eq. (3)):
//   V = ½ k_l L_c (l_c/L_c − 1)²,  l_c = s1 − s0.
// Local DoFs: [s0, s1].
#include "sim/types.hpp"

namespace knitcal::energies {

struct StitchLengthParams {
  double k_l = 0;          // N
  double rest_length = 0;  // L_c, m
};

LocalEnergy<2> stitch_length(const Vec<2>& q, const StitchLengthParams& p, Need need);

}  // namespace knitcal::energies
