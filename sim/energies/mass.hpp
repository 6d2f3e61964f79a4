#pragma once
// Segment mass matrix (MODEL.md §4): x(s) linear in arc length gives, over
// local DoFs [x_a(3), s_a, x_b(3), s_b],
//   M = (ρL/6)·[[2A, A], [A, 2A]],  A = [[I, −w], [−wᵀ, wᵀw]],  w = (x_b − x_a)/L.
// Symmetric and singular per segment (uniform sliding along a straight
// segment moves no material); regular once assembled. Evaluated at the start
// of a step; the velocity-quadratic inertial terms are dropped.
#include "sim/types.hpp"

namespace knitcal::energies {

Mat<8> segment_mass(const Vec<8>& q, double linear_density);

}  // namespace knitcal::energies
