#pragma once
// Gravity of one pass segment (MODEL.md §3): V = −ρ L gᵀ(x_a + x_b)/2,
// L = s_b − s_a. Local DoFs: [x_a(3), s_a, x_b(3), s_b].
#include "sim/types.hpp"

namespace knitcal::energies {

struct GravityParams {
  double linear_density = 0;       // ρ, kg/m
  Vec3 gravity = Vec3(0, -9.81, 0);  // g, m/s²
};

LocalEnergy<8> gravity(const Vec<8>& q, const GravityParams& p, Need need);

}  // namespace knitcal::energies
