#include "sim/energies/mass.hpp"

namespace knitcal::energies {

// MODEL.md §4. A material point σ ∈ [s_a, s_b] sits at
//   x(σ) = x_a + t (x_b − x_a),  t = (σ − s_a)/L,
// so at fixed σ its velocity is
//   ẋ = (1 − t)(ẋ_a − w ṡ_a) + t (ẋ_b − w ṡ_b) = (1 − t) P q̇_a + t P q̇_b,
// with P = [I, −w] (3×4), w = (x_b − x_a)/L, q̇_a = (ẋ_a, ṡ_a). Integrating
// ½ρ|ẋ|² over σ (∫(1−t)² = ∫t² = 1/3, ∫t(1−t) = 1/6, dσ = L dt) gives
//   T = ½ q̇ᵀ M q̇,  M = (ρL/6)·[[2, 1], [1, 2]] ⊗ A,  A = PᵀP.
// A has rank 3 with null vector (w, 1): a node that moves along the segment
// by w ṡ while its arc coordinate follows by ṡ only relabels material. So M
// has rank 6 and a two-dimensional null space spanned by (w, 1, 0, 0) and
// (0, 0, w, 1), independently for each end node; uniform sliding
// (w, 1, w, 1) is their sum. The nonzero eigenvalues are
// (ρL/6)·{1, 3} × {1, 1, 1 + |w|²}.
//
// L ≤ 0 has no material: we return the zero matrix rather than a negative
// or non-finite one. (States with L ≤ 0 are rejected by stretch's +inf.)
Mat<8> segment_mass(const Vec<8>& q, double linear_density) {
  Mat<8> M = Mat<8>::Zero();
  const double L = q[7] - q[3];
  if (!(L > 0)) return M;
  const Vec3 w = (q.segment<3>(4) - q.segment<3>(0)) / L;

  Mat<4> A;
  A.topLeftCorner<3, 3>().setIdentity();
  A.topRightCorner<3, 1>() = -w;
  A.bottomLeftCorner<1, 3>() = -w.transpose();
  A(3, 3) = w.squaredNorm();

  const double c = linear_density * L / 6.0;
  M.topLeftCorner<4, 4>() = (2.0 * c) * A;
  M.bottomRightCorner<4, 4>() = (2.0 * c) * A;
  M.topRightCorner<4, 4>() = c * A;
  M.bottomLeftCorner<4, 4>() = c * A;
  return M;
}

}  // namespace knitcal::energies
