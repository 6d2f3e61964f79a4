#pragma once
// Rest-shape compensation (paper §4.1, MODEL.md §2, PROTOCOLS.md
// "Relaxation"): relax a small free patch of the pattern, record the mean
// loop width, loop height and loop shape of its interior, and rebuild the
// layout with them, so that a swatch built that way starts near its relaxed
// size instead of shrinking or growing when relaxed.
//
// Choices (where the paper and the notes are silent):
//  * The patch is the swatch's pattern at `patch_courses` × `patch_wales`
//    (default 8 × 8) with the swatch's geometry and material, relaxed with
//    the relax scene's effects (scene_effects(Scene::Relax): no gravity,
//    inertia, damping or friction) by one Simulator::solve_static from the
//    layout, Newton residual scaled by characteristic_force().
//  * Only interior loops are measured: a border of `border` loops (default 2)
//    on every side is dropped (cast-on, bind-off, side edges and the row or
//    column next to them, which curl or flare).
//  * Loop width = mean 3-D distance between the centroids (mean of H1..H4) of
//    course neighbours that are both interior; loop height the same along a
//    wale. 3-D chord distances, so a curled patch is measured along its
//    surface, not in projection.
//  * Frame: a LOCAL frame per loop, fitted from its neighbours, not the
//    patch's mean plane — stockinette rolls up (its relaxed 8 × 8 is about as
//    thick as it is wide), so a global plane would mix in-plane and
//    out-of-plane components. e_x is the direction from the left to the right
//    course neighbour's centroid, the normal n = e_x × (above − below
//    neighbour), normalised, and e_y = n × e_x (the wale direction made
//    orthogonal to the course; the rectangular layout cannot hold a shear,
//    whose mean is reported as `mean_shear_rad`).
//  * Out-of-plane reference: the fabric's mid-surface under the loop. When
//    the 5 × 5 neighbourhood holds loops of both mirrors (garter's rows,
//    rib's columns), a least-squares fit of the neighbourhood's centroids
//    (in the loop's frame) by a quadratic surface in (a/W, b/H) plus z0·m_j,
//    m_j = ±1 the mirror of loop j (+1 when the stitch above it is knit),
//    gives the surface under the loop: the quadratic absorbs curl, z0 the
//    front/back offset of knit- against purl-mirrored loops. With a single
//    mirror (stockinette) the loops themselves are the surface: offset 0.
//  * Head node k of loop i then has (e_x·d/W + x̄, e_y·d/H + ȳ, m_i·(n·d + o)/R),
//    d = H_k − centroid, o = the centroid's height above the mid-surface; z
//    is un-mirrored by m_i so the shape is that of a knit stitch above. x̄, ȳ
//    are the input shape's mean x and y: the in-plane offset of a loop's
//    heads from its lattice base is a gauge (shifting every loop's heads is a
//    shift of the whole swatch), so it is kept as it was.
//  * The shape is the mean over interior loops of those relative positions.
//    `shape_spread` and `mirror_class_difference` say how well one shape
//    describes them (LoopShape holds one shape; garter's knit-above and
//    purl-above rows differ by more than a z-mirror).
//  * Yarn: by default the rebuilt spec has no yarn_length_per_stitch_m, so
//    the rest (material) lengths are the compensated layout's own segment
//    lengths and the layout is free of stretch. The mean of slightly
//    different loops is a slightly shorter path than the loops themselves
//    (measured ≈ 1 % on an 8 × 8 garter), so keeping the relaxed material
//    instead (keep_yarn_length) starts the layout with yarn ≈ 1 % longer than
//    its chords; with the stiff yarn stretch that prestress measured larger
//    size drifts on relaxing (garter 8 × 8: −9 % against −4 % in width).
//    Both lengths are reported.
//  * `passes` > 1 repeats the compensation on the compensated patch; default
//    1, as in the paper. (With the current model the relaxed width is not a
//    fixed point: see the phenomena tests.)
#include <string>
#include <vector>

#include <Eigen/Core>

#include "sim/material.hpp"
#include "sim/swatch_spec.hpp"
#include "sim/topology.hpp"

namespace knitcal {

struct RestShapeOptions {
  int patch_courses = 8;
  int patch_wales = 8;
  int border = 2;              // loops dropped on every side
  double tolerance = 1e-6;     // Newton tolerance (force-scaled residual)
  int max_iterations = 2000;   // Newton iterations of the static solve
  int passes = 1;              // compensation passes (see above)
  bool keep_yarn_length = false;  // between passes: see compensated_spec
  std::string validate() const;
};

struct RestShapeResult {
  LoopShape shape;                 // the measured mean loop shape (knit above)
  double loop_width_m = 0;         // measured (relaxed) loop width
  double loop_height_m = 0;        // measured (relaxed) loop height
  double layout_loop_width_m = 0;  // the patch layout's (input spec) values
  double layout_loop_height_m = 0;
  // Shrinkage = 1 − relaxed / layout (negative when the patch grows).
  double width_shrinkage = 0, height_shrinkage = 0;
  double yarn_length_per_stitch_m = 0;         // relaxed interior, material
  double layout_yarn_length_per_stitch_m = 0;  // the input layout's, material
  // The compensated layout's own (chords); NaN when the mean shape gives no
  // valid layout (a degenerate wrapping triangle), which only building a
  // swatch from it reports as an error.
  double shape_yarn_length_per_stitch_m = 0;
  int relax_iterations = 0;   // Newton iterations (all passes)
  double residual = 0;        // final force-scaled residual (last pass)
  bool converged = false;     // every pass's static solve converged
  double relax_wall_s = 0;
  int interior_loops = 0;
  // Diagnostics of the measurement.
  double mirror_offset_m = 0;  // mean front/back offset o·m of the interior loops
  double mean_shear_rad = 0;   // mean |angle(course, wale) − π/2|
  double max_stretch_strain = 0;  // max |chord/material − 1| of interior segments
  int wrapping_sign_flips = 0;    // wrapping pairs whose sense flipped in the relax
  // RMS deviation of the interior loops' relative node positions from the
  // mean shape, and RMS difference between the mean shapes of knit-above and
  // purl-above loops (0 with one class), both in LoopShape units.
  double shape_spread = 0, mirror_class_difference = 0;
  Eigen::VectorXd relaxed_config;  // of the (last) patch relaxed
  SwatchSpec patch_spec;            // of the (last) patch relaxed
};

// Centroid (mean of H1..H4) of every loop, index course·wales + wale.
std::vector<Vec3> loop_centroids(const Topology& topology, const Eigen::VectorXd& config);

// Measures a relaxed configuration of a swatch built from `spec` (loop shape
// units from the measured width and height, as described above). Fills every
// field but the relax statistics. Throws InputError when the swatch has no
// 2 × 2 interior whose loops have full 5 × 5 neighbourhoods (courses or
// wales < 2·border + 2, or border < 2).
RestShapeResult measure_rest_shape(const SwatchSpec& spec, const Topology& topology,
                                   const Eigen::VectorXd& config, int border = 2);

// Relaxes the patch and measures it. Throws NumericalError when the static
// solve does not converge.
RestShapeResult compensate_rest_shape(const SwatchSpec& spec, const Material& material,
                                      const RestShapeOptions& options = {});

// `spec` with the measured loop shape, loop width and height (its pattern,
// size and yarn radius unchanged). Its yarn length per stitch is unset (rest
// lengths = the new layout's lengths), or with keep_yarn_length the relaxed
// interior's material length per loop.
SwatchSpec compensated_spec(const SwatchSpec& spec, const RestShapeResult& result,
                            bool keep_yarn_length = false);

}  // namespace knitcal
