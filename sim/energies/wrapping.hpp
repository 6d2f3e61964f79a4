#pragma once
// Stitch wrapping for one pair of opposite segments at a stitch contact
// (MODEL.md §3, paper §4.2 and appendix):
//   V = ½ k_w L_c (ψ − ψ0)²,
// ψ the signed dihedral angle about the contact axis e = unit(x1 − x0)
// between triangle (x0, x1, x4) and triangle (x0, x1, x3), measured as the
// angle from (x4 − x0)⊥ to (x1 − x3)⊥ (components normal to e), positive
// counter-clockwise about e:
//   ψ = atan2(|E| E·(a × c), (E × a)·(E × c)),  E = x1 − x0, a = x4 − x0, c = x1 − x3.
// Its magnitude equals the paper's angle(v_a, v_b); ψ0 carries the sign of the
// stitch (knit +, purl −), so a purl stitch is the exact mirror of a knit one.
// A degenerate triangle (a or c nearly parallel to e) has no defined angle:
// the energy blends to a constant floor (degenerate_floor_fraction below;
// 0 by default) by w(τ) = 6τ⁵ − 15τ⁴ + 10τ³, τ = q/threshold
// clamped to [0, 1], q = sin²∠(e,a)·sin²∠(e,c) (w = 1 for q ≥ threshold), so
// value, gradient and Hessian stay finite and C² there; below
// q = 1e-30·threshold (w < 1e-90) and at exact degeneracy (q = 0, or E, a or
// c zero) the term returns exactly the floor. threshold ≤ 0 disables the ramp: then
// only q ≤ 1e-150 is cut off and the derivatives grow like 1/distance².
// Branch cut: ψ ∈ (−π, π]; the energy uses ψ − ψ0 wrapped into [−π, π], so
// it is continuous where ψ passes ±π (a⊥ and c⊥ antiparallel) and smooth
// except at ψ = ψ0 ± π, where it has its maximum (½ k_w L_c π²) and a kink.
// Where the paper's arccos form is smooth (0 < |ψ| < π) this equals it for
// |ψ − ψ0| ≤ π.
// Local DoFs: [x0(3), x1(3), x4(3), x3(3)] (12).
#include "sim/types.hpp"

namespace knitcal::energies {

struct WrappingParams {
  double k_w = 0;          // N
  double rest_length = 0;  // L_c, rest material length of the stitch contact, m
  double rest_angle = 1.5707963267948966;  // signed ψ0, rad
  double degenerate_threshold = 1e-2;      // on sin²·sin², see above
  // The energy a degenerate triangle ramps to, as a fraction of the
  // maximum ½ k_w L_c π²: V = floor + w·(V_paper − floor). 0 (the default)
  // fades the term out; 1 makes an arm on the contact axis cost the most a
  // stitch contact can store, so arms are pushed off the axis and cannot
  // pass through it (where ψ jumps by π) without climbing that barrier.
  double degenerate_floor_fraction = 0;
};

LocalEnergy<12> wrapping(const Vec<12>& q, const WrappingParams& p, Need need);

// The signed wrapping angle ψ ∈ (−π, π] (0 if undefined: a triangle degenerate).
double wrapping_angle(const Vec3& x0, const Vec3& x1, const Vec3& x4, const Vec3& x3);

}  // namespace knitcal::energies
