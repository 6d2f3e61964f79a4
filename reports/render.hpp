#pragma once
// Pictures of a swatch state: the yarn centrelines smoothed for rendering
// the way the paper does it. In the model both yarns of a stitch contact run
// through the same two contact nodes q0 → q1; drawn as is, the head and the
// leg would coincide there. For the picture every two-pass node is split:
// the pass in front is offset by +R·n and the pass behind by −R·n, n the unit
// normal of the local fabric surface (from the neighbouring loops' centroids
// in the frame shown), so the two yarns touch with their centrelines 2R
// apart. Which pass is in front is decided once per stitch contact from the
// rest state: the two passes' chords across the contact (the u pass from its
// arm before q0 to its arm after q1, the v pass likewise) are skew lines, and
// the vector between their closest points, projected on the rest normal,
// says which one lies in front. The offset points of every pass are then
// interpolated with centripetal Catmull–Rom splines (samples_per_segment
// points per segment), which pass through every point without overshooting
// at the sharp turns of a loop.
#include <string>
#include <vector>

#include "reports/result_file.hpp"
#include "sim/types.hpp"

namespace knitcal {

// One smoothed centreline per yarn pass.
using Centrelines = std::vector<std::vector<Vec3>>;

struct SmoothingOptions {
  int samples_per_segment = 6;
  bool offset_contacts = true;  // false: the raw node polylines, interpolated
};

// The rendering offsets of each pass visit (same shape as the topology's
// pass_nodes): +R·n, −R·n or zero for single-pass nodes.
std::vector<std::vector<Vec3>> contact_offsets(const ResultTopology& topology,
                                               const std::vector<Vec3>& rest,
                                               const std::vector<Vec3>& x, double radius);

Centrelines smooth_centrelines(const ResultTopology& topology, const std::vector<Vec3>& rest,
                               const std::vector<Vec3>& x, double radius,
                               const SmoothingOptions& options = {});

// Centripetal Catmull–Rom through `points` (ends extrapolated), `samples`
// points per segment; the result passes through every input point.
std::vector<Vec3> catmull_rom(const std::vector<Vec3>& points, int samples);

struct SwatchPicture {
  std::string title;
  int width = 1000;
  int height = 0;  // 0: from the swatch's aspect ratio (x–y view), 800 (3-D view)
  // Colour range of z, m (both NaN: the range of this picture). Give the same
  // range to the pictures of one run to compare them.
  double z_min = std::numeric_limits<double>::quiet_NaN();
  double z_max = std::numeric_limits<double>::quiet_NaN();
};

// Both views draw every yarn as a tube of radius R around its centreline
// (gnuplot splot with pm3d: quadrilaterals sorted by depth, lit), coloured
// by the centreline's z. Throws GnuplotError.
// Orthographic x–y view: looking down −z, x to the right, y up.
void render_swatch_xy(const Centrelines& lines, double radius, const std::string& png_path,
                      const SwatchPicture& picture);
// An oblique 3-D view.
void render_swatch_3d(const Centrelines& lines, double radius, const std::string& png_path,
                      const SwatchPicture& picture);

// Bounding box of the centrelines, m.
void bounds(const Centrelines& lines, Vec3& lo, Vec3& hi);

}  // namespace knitcal
