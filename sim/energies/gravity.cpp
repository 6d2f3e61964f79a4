#include "sim/energies/gravity.hpp"

namespace knitcal::energies {

// V = −ρ L gᵀ(x_a + x_b)/2 (MODEL.md §3): the exact potential of the linearly
// interpolated segment, ∫ −ρ gᵀx(σ) dσ over its material length L = s_b − s_a.
// Bilinear in (L, x): the only second derivatives are the x–s cross terms
//   ∂²V/∂x_{a,b}∂s_b = −ρg/2,  ∂²V/∂x_{a,b}∂s_a = +ρg/2.
// Gravity does not police L ≤ 0 (stretch does); it stays finite there.
LocalEnergy<8> gravity(const Vec<8>& q, const GravityParams& p, Need need) {
  LocalEnergy<8> out;
  const double L = q[7] - q[3];
  const double rho = p.linear_density;
  const Vec3& g = p.gravity;
  const double height = 0.5 * g.dot(q.segment<3>(0) + q.segment<3>(4));  // gᵀ(x_a + x_b)/2
  out.value = -rho * L * height;
  if (need == Need::Value) return out;

  const Vec3 g_x = -0.5 * rho * L * g;  // the weight, shared equally by both nodes
  out.gradient.segment<3>(0) = g_x;
  out.gradient[3] = rho * height;
  out.gradient.segment<3>(4) = g_x;
  out.gradient[7] = -rho * height;
  if (need == Need::Gradient) return out;

  const Vec3 c = -0.5 * rho * g;  // ∂²V/∂x∂s_b, for either node
  Mat<8>& H = out.hessian;
  H.block<3, 1>(0, 7) = c;
  H.block<3, 1>(4, 7) = c;
  H.block<3, 1>(0, 3) = -c;
  H.block<3, 1>(4, 3) = -c;
  H.block<1, 3>(7, 0) = c.transpose();
  H.block<1, 3>(7, 4) = c.transpose();
  H.block<1, 3>(3, 0) = -c.transpose();
  H.block<1, 3>(3, 4) = -c.transpose();
  return out;
}

}  // namespace knitcal::energies
