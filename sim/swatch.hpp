#pragma once
// A built swatch: the topology and its initial layout (positions and arc
// coordinates) from a SwatchSpec (MODEL.md §2), plus the rest quantities the
// energy terms need.
#include <vector>

#include <Eigen/Core>

#include "sim/swatch_spec.hpp"
#include "sim/topology.hpp"

namespace knitcal {

struct Swatch {
  SwatchSpec spec;
  Topology topology;
  Eigen::VectorXd config;  // initial full configuration (configuration.hpp)
  // Rest material length of each stitch contact's q0→q1 on pass u and v.
  std::vector<double> contact_rest_length_u, contact_rest_length_v;
  // Material scale: material length / layout length (1 unless the spec gives
  // a yarn length per stitch).
  double material_scale = 1.0;
};

// Builds the topology and the layout. Throws ConfigError when the spec is
// invalid and InputError when the layout degenerates (a zero-length segment
// or a degenerate wrapping triangle).
Swatch build_swatch(const SwatchSpec& spec);

// Layout position of head node k (0..3) of loop (course, wale); `above` is the
// stitch of the loop pulled through it (its z-offsets mirror for purl).
Vec3 head_position(const SwatchSpec& spec, int course, int wale, int k, Stitch above);

// One wrapping term: the dihedral about q0→q1 between the arm of the head
// pass and the arm of the leg pass at the same end of the contact (paper
// Fig. 6; see wrapping_pairs()). Passed to the wrapping term as
// [x0 = q0, x1 = q1, x4 = arm_u, x3 = arm_v].
struct WrappingPair {
  int contact = -1;
  int q0 = -1, q1 = -1, arm_u = -1, arm_v = -1;
  double rest_length = 0;  // L_c, mean of both passes' rest material lengths
  int sign = 1;            // sign of the rest angle: the layout's wrapping sense
  double layout_angle = 0; // ψ in the layout, rad
};

// The wrapping pairs of every stitch contact: (x4, x2), the two passes' arms
// at q0, and (x5, x3), their arms at q1 — wherever both exist. The paper
// pairs each yarn's segment with the other yarn's opposite segment with its
// second yarn running q1 → q0; with both passes running q0 → q1 (MODEL.md)
// the same physical arms are the two arms at one node. (Pairing x4 with x3
// instead pairs the leg below a head with the leg above it, which are
// translates of each other in any row-periodic layout: ψ ≡ 0 there.) The
// rest angle's sign is the layout's sense of wrapping at that pair; for a
// mirrored (purl) stitch it flips.
std::vector<WrappingPair> wrapping_pairs(const Swatch& swatch);

// Diagnostics of a layout used by tests and the swatch summary.
struct LayoutQuality {
  double min_segment_length = 0;      // m
  double min_wrapping_sin2 = 0;       // min over arms of sin² of the arm/axis angle
  double min_wrapping_angle = 0, max_wrapping_angle = 0;  // |ψ| over pairs, rad
  int wrapping_pairs = 0;
};
LayoutQuality layout_quality(const Swatch& swatch, const Eigen::VectorXd& config);

}  // namespace knitcal
