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

// Diagnostics of a layout used by tests and the swatch summary.
struct LayoutQuality {
  double min_segment_length = 0;      // m
  double min_wrapping_sin2 = 0;       // min over arms of sin² of the arm/axis angle
  int wrapping_pairs = 0;
};
LayoutQuality layout_quality(const Swatch& swatch, const Eigen::VectorXd& config);

}  // namespace knitcal
