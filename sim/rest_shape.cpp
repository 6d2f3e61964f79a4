#include "sim/rest_shape.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <sstream>

#include <Eigen/Dense>

#include "sim/configuration.hpp"
#include "sim/energies/wrapping.hpp"
#include "sim/errors.hpp"
#include "sim/model.hpp"
#include "sim/scenes.hpp"
#include "sim/simulator.hpp"
#include "sim/swatch.hpp"

namespace knitcal {

namespace {

// +1 when the stitch pulled through loop (r, c) is a knit (or, on the
// bind-off row, its own stitch is), −1 for purl: the mirror of its z-offsets.
double mirror_of(const Topology& t, int r, int c) {
  const Stitch above =
      r + 1 < t.courses ? t.loops[t.loop_index(r + 1, c)].stitch : t.loops[t.loop_index(r, c)].stitch;
  return above == Stitch::Knit ? 1.0 : -1.0;
}

// Mean material length of one interior loop: arc coordinate from L_b of
// column c to L_b of column c + 1 on its own course (8 segments).
double interior_yarn_per_stitch(const Topology& t, const Eigen::VectorXd& config, int border) {
  double sum = 0;
  int n = 0;
  for (int r = border; r < t.courses - border; ++r) {
    const auto& visits = t.passes[r].visits;
    for (int c = border; c < t.wales - border; ++c) {
      const Visit& a = visits[8 * c];
      const Visit& b = visits[8 * (c + 1)];
      sum += arc_coordinate(config, b.node, b.slot) - arc_coordinate(config, a.node, a.slot);
      ++n;
    }
  }
  return n > 0 ? sum / n : 0.0;
}

}  // namespace

std::string RestShapeOptions::validate() const {
  std::ostringstream s;
  if (border < 2) s << "border: must be ≥ 2 (a 5 × 5 neighbourhood is fitted) (got " << border << ")";
  else if (patch_courses < 2 * border + 2)
    s << "patch_courses: must be ≥ 2·border + 2 (got " << patch_courses << ")";
  else if (patch_wales < 2 * border + 2)
    s << "patch_wales: must be ≥ 2·border + 2 (got " << patch_wales << ")";
  else if (!(tolerance > 0)) s << "tolerance: must be positive (got " << tolerance << ")";
  else if (max_iterations < 1) s << "max_iterations: must be ≥ 1 (got " << max_iterations << ")";
  else if (passes < 1) s << "passes: must be ≥ 1 (got " << passes << ")";
  return s.str();
}

std::vector<Vec3> loop_centroids(const Topology& t, const Eigen::VectorXd& config) {
  std::vector<Vec3> out;
  out.reserve(t.loops.size());
  for (const Loop& l : t.loops) {
    Vec3 c = Vec3::Zero();
    for (int k : l.head) c += node_position(config, k);
    out.push_back(c / 4);
  }
  return out;
}

RestShapeResult measure_rest_shape(const SwatchSpec& spec, const Topology& t,
                                   const Eigen::VectorXd& config, int border) {
  const int C = t.courses, Wn = t.wales;
  if (border < 2 || C < 2 * border + 2 || Wn < 2 * border + 2) {
    std::ostringstream msg;
    msg << "rest shape: a " << C << " × " << Wn << " swatch with a border of " << border
        << " has no 2 × 2 interior with full 5 × 5 neighbourhoods";
    throw InputError(msg.str());
  }
  const std::vector<Vec3> cent = loop_centroids(t, config);
  auto at = [&](int r, int c) -> const Vec3& { return cent[t.loop_index(r, c)]; };
  const int r0 = border, r1 = C - border, c0 = border, c1 = Wn - border;  // [r0, r1) × [c0, c1)

  RestShapeResult res;
  res.patch_spec = spec;
  res.layout_loop_width_m = spec.loop_width_m;
  res.layout_loop_height_m = spec.loop_height_m;

  // Spacings between interior neighbours (3-D chords).
  double wsum = 0, hsum = 0;
  int wn = 0, hn = 0;
  for (int r = r0; r < r1; ++r)
    for (int c = c0; c < c1; ++c) {
      if (c + 1 < c1) { wsum += (at(r, c + 1) - at(r, c)).norm(); ++wn; }
      if (r + 1 < r1) { hsum += (at(r + 1, c) - at(r, c)).norm(); ++hn; }
    }
  const double W = wsum / wn, H = hsum / hn, R = spec.yarn_radius_m;
  res.loop_width_m = W;
  res.loop_height_m = H;
  res.width_shrinkage = 1 - W / spec.loop_width_m;
  res.height_shrinkage = 1 - H / spec.loop_height_m;

  Vec3 mean_in = Vec3::Zero();  // the input shape's mean (its in-plane gauge)
  for (const Vec3& h : spec.loop_shape.head) mean_in += h / 4;

  std::array<Vec3, 4> sum_rel = {Vec3::Zero(), Vec3::Zero(), Vec3::Zero(), Vec3::Zero()};
  std::vector<std::array<Vec3, 4>> per_loop;
  std::vector<double> per_loop_mirror;
  double shear_sum = 0, offset_sum = 0;
  int n = 0;
  for (int r = r0; r < r1; ++r)
    for (int c = c0; c < c1; ++c) {
      const Vec3& ci = at(r, c);
      const Vec3 ex = (at(r, c + 1) - at(r, c - 1)).normalized();
      const Vec3 wale = at(r + 1, c) - at(r - 1, c);
      const Vec3 nz = ex.cross(wale).normalized();
      const Vec3 ey = nz.cross(ex);
      shear_sum += std::abs(std::acos(std::clamp(ex.dot(wale.normalized()), -1.0, 1.0)) - M_PI / 2);

      // Mid-surface under the loop: quadratic in (a/W, b/H) plus z0·m_j.
      bool contrast = false;
      const double mi = mirror_of(t, r, c);
      for (int dr = -2; dr <= 2; ++dr)
        for (int dc = -2; dc <= 2; ++dc)
          if (mirror_of(t, r + dr, c + dc) != mi) contrast = true;
      const int cols = contrast ? 7 : 6;
      Eigen::MatrixXd A(25, cols);
      Eigen::VectorXd h(25);
      int row = 0;
      for (int dr = -2; dr <= 2; ++dr)
        for (int dc = -2; dc <= 2; ++dc, ++row) {
          const Vec3 d = at(r + dr, c + dc) - ci;
          const double a = ex.dot(d) / W, b = ey.dot(d) / H;
          A(row, 0) = 1;
          A(row, 1) = a;
          A(row, 2) = b;
          A(row, 3) = a * a;
          A(row, 4) = a * b;
          A(row, 5) = b * b;
          if (contrast) A(row, 6) = mirror_of(t, r + dr, c + dc);
          h[row] = nz.dot(d);
        }
      // Centroid height above the mid-surface; without a mirror contrast the
      // loops themselves define the surface (a 5 × 5 quadratic would also
      // misfit a patch rolled tighter than its neighbourhood).
      double offset = 0;
      if (contrast) offset = -A.colPivHouseholderQr().solve(h)[0];
      offset_sum += mi * offset;

      const Loop& loop = t.loops[t.loop_index(r, c)];
      std::array<Vec3, 4> rel;
      for (int k = 0; k < 4; ++k) {
        const Vec3 d = node_position(config, loop.head[k]) - ci;
        rel[k] = Vec3(ex.dot(d) / W + mean_in.x(), ey.dot(d) / H + mean_in.y(), mi * (nz.dot(d) + offset) / R);
        sum_rel[k] += rel[k];
      }
      per_loop.push_back(rel);
      per_loop_mirror.push_back(mi);
      ++n;
    }
  for (int k = 0; k < 4; ++k) res.shape.head[k] = sum_rel[k] / n;
  // How well one shape describes the interior: RMS deviation of the loops'
  // node positions from the mean, and between the means of the two mirror
  // classes (a pattern whose knit-above and purl-above loops differ by more
  // than a z-mirror, e.g. garter's alternate rows).
  std::array<std::array<Vec3, 4>, 2> class_sum{};
  std::array<int, 2> class_n = {0, 0};
  for (auto& cs : class_sum) cs.fill(Vec3::Zero());
  double spread = 0;
  for (size_t i = 0; i < per_loop.size(); ++i) {
    const int cls = per_loop_mirror[i] > 0 ? 0 : 1;
    ++class_n[cls];
    for (int k = 0; k < 4; ++k) {
      spread += (per_loop[i][k] - res.shape.head[k]).squaredNorm();
      class_sum[cls][k] += per_loop[i][k];
    }
  }
  res.shape_spread = std::sqrt(spread / (4.0 * n));
  if (class_n[0] > 0 && class_n[1] > 0) {
    double diff = 0;
    for (int k = 0; k < 4; ++k)
      diff += (class_sum[0][k] / class_n[0] - class_sum[1][k] / class_n[1]).squaredNorm();
    res.mirror_class_difference = std::sqrt(diff / 4);
  }
  res.interior_loops = n;
  res.mean_shear_rad = shear_sum / n;
  res.mirror_offset_m = offset_sum / n;

  res.yarn_length_per_stitch_m = interior_yarn_per_stitch(t, config, border);
  {
    SwatchSpec rebuilt = spec;
    rebuilt.loop_width_m = W;
    rebuilt.loop_height_m = H;
    rebuilt.loop_shape = res.shape;
    rebuilt.yarn_length_per_stitch_m.reset();
    try {
      const Swatch sw = build_swatch(rebuilt);
      res.shape_yarn_length_per_stitch_m = interior_yarn_per_stitch(sw.topology, sw.config, border);
    } catch (const InputError&) {
      res.shape_yarn_length_per_stitch_m = std::numeric_limits<double>::quiet_NaN();
    }
  }
  const Swatch layout = build_swatch(spec);
  res.layout_yarn_length_per_stitch_m = interior_yarn_per_stitch(layout.topology, layout.config, border);

  // Stretch of interior segments (chord against material length).
  for (const Segment& s : t.segments) {
    const int r = s.pass;
    if (r < r0 || r >= r1 || s.visit < 8 * c0 || s.visit >= 8 * c1) continue;
    const double chord = (node_position(config, s.b.node) - node_position(config, s.a.node)).norm();
    const double mat = arc_coordinate(config, s.b.node, s.b.slot) - arc_coordinate(config, s.a.node, s.a.slot);
    if (mat > 0) res.max_stretch_strain = std::max(res.max_stretch_strain, std::abs(chord / mat - 1));
  }
  for (const WrappingPair& w : wrapping_pairs(layout)) {
    const double psi = energies::wrapping_angle(node_position(config, w.q0), node_position(config, w.q1),
                                                node_position(config, w.arm_u),
                                                node_position(config, w.arm_v));
    if ((psi >= 0 ? 1 : -1) != w.sign) ++res.wrapping_sign_flips;
  }
  res.relaxed_config = config;
  return res;
}

RestShapeResult compensate_rest_shape(const SwatchSpec& spec, const Material& material,
                                      const RestShapeOptions& options) {
  if (const std::string why = options.validate(); !why.empty())
    throw ConfigError("rest shape", why.substr(0, why.find(':')), "", why);
  SwatchSpec patch = spec;
  patch.courses = options.patch_courses;
  patch.wales = options.patch_wales;
  RestShapeResult res;
  int iterations = 0;
  double wall = 0;
  double layout_w = spec.loop_width_m, layout_h = spec.loop_height_m, layout_yarn = 0;
  for (int pass = 0; pass < options.passes; ++pass) {
    Model model = build_model(build_swatch(patch), material, scene_effects(Scene::Relax));
    SimulatorOptions opt;
    opt.newton.tolerance = options.tolerance;
    opt.newton.force_scale = characteristic_force(model);
    opt.static_max_iterations = options.max_iterations;
    Simulator sim(model, opt);
    sim.layout_changed();
    const StepStats st = sim.solve_static();
    iterations += st.newton_iterations;
    wall += st.wall_s;
    if (!st.converged) {
      std::ostringstream msg;
      msg << "rest shape: the " << patch.courses << " × " << patch.wales << " " << patch.pattern.name()
          << " patch did not relax (residual " << st.residual << " after " << st.newton_iterations
          << " Newton iterations, pass " << pass + 1 << ")";
      throw NumericalError(msg.str());
    }
    res = measure_rest_shape(patch, model.topology(), sim.config, options.border);
    res.residual = st.residual;
    if (pass == 0) layout_yarn = res.layout_yarn_length_per_stitch_m;
    if (pass + 1 < options.passes) patch = compensated_spec(patch, res, options.keep_yarn_length);
  }
  res.relax_iterations = iterations;
  res.relax_wall_s = wall;
  res.converged = true;
  res.layout_loop_width_m = layout_w;
  res.layout_loop_height_m = layout_h;
  res.layout_yarn_length_per_stitch_m = layout_yarn;
  res.width_shrinkage = 1 - res.loop_width_m / layout_w;
  res.height_shrinkage = 1 - res.loop_height_m / layout_h;
  return res;
}

SwatchSpec compensated_spec(const SwatchSpec& spec, const RestShapeResult& r, bool keep_yarn_length) {
  SwatchSpec out = spec;
  out.loop_width_m = r.loop_width_m;
  out.loop_height_m = r.loop_height_m;
  out.loop_shape = r.shape;
  if (keep_yarn_length) out.yarn_length_per_stitch_m = r.yarn_length_per_stitch_m;
  else out.yarn_length_per_stitch_m.reset();
  return out;
}

}  // namespace knitcal
