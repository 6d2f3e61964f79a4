#pragma once
// Yarn–yarn contact between two yarn segments A = [a0, a1] and B = [b0, b1]:
//   V = ½ k (D − d)² / D  for d < D, else 0,
// d = min over s, t ∈ [0, 1] of |(1−s) a0 + s a1 − (1−t) b0 − t b1|, the
// closest distance between the two centreline segments. The same penalty form
// as loop contact: C¹ at d = D, the Hessian jumps there.
// Local DoFs: [a0(3), a1(3), b0(3), b1(3)]. Precondition: D > 0, finite input.
#include "sim/types.hpp"

namespace knitcal::energies {

struct YarnContactParams {
  double k = 0;         // N (stiffness)
  double distance = 0;  // D, m: contact distance between the two centrelines (2R, or less)
};

// Closest distance between segments [a0, a1] and [b0, b1] (the d above).
double segment_distance(const Vec3& a0, const Vec3& a1, const Vec3& b0, const Vec3& b1);

LocalEnergy<12> yarn_contact(const Vec<12>& q, const YarnContactParams& p, Need need);

}  // namespace knitcal::energies
