#include "sim/swatch.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "sim/configuration.hpp"
#include "sim/energies/wrapping.hpp"
#include "sim/errors.hpp"

namespace knitcal {

Vec3 head_position(const SwatchSpec& spec, int course, int wale, int k, Stitch above) {
  const Vec3& rel = spec.loop_shape.head[k];
  const double mirror = above == Stitch::Knit ? 1.0 : -1.0;
  return Vec3(spec.loop_width_m * (wale + rel.x()), spec.loop_height_m * (course + rel.y()),
              mirror * spec.yarn_radius_m * rel.z());
}

namespace {

double sin2_between(const Vec3& axis, const Vec3& arm) {
  const double den = axis.squaredNorm() * arm.squaredNorm();
  return den > 0 ? axis.cross(arm).squaredNorm() / den : 0.0;
}

}  // namespace

std::vector<WrappingPair> wrapping_pairs(const Swatch& sw) {
  const Topology& t = sw.topology;
  std::vector<WrappingPair> out;
  for (size_t k = 0; k < t.stitch_contacts.size(); ++k) {
    const StitchContact& sc = t.stitch_contacts[k];
    const std::pair<int, int> arms[2] = {{sc.x4, sc.x2}, {sc.x5, sc.x3}};
    for (const auto& [u, v] : arms) {
      // Where both passes leave through the same node (the cast-on course's
      // sinker and the next course's) there is no wrapping between them.
      if (u < 0 || v < 0 || u == v) continue;
      WrappingPair p;
      p.contact = static_cast<int>(k);
      p.q0 = sc.q0;
      p.q1 = sc.q1;
      p.arm_u = u;
      p.arm_v = v;
      p.rest_length = 0.5 * (sw.contact_rest_length_u[k] + sw.contact_rest_length_v[k]);
      p.layout_angle = energies::wrapping_angle(node_position(sw.config, sc.q0),
                                                node_position(sw.config, sc.q1),
                                                node_position(sw.config, u),
                                                node_position(sw.config, v));
      p.sign = p.layout_angle >= 0 ? 1 : -1;
      out.push_back(p);
    }
  }
  return out;
}

LayoutQuality layout_quality(const Swatch& swatch, const Eigen::VectorXd& config) {
  const Topology& t = swatch.topology;
  LayoutQuality q;
  q.min_segment_length = std::numeric_limits<double>::infinity();
  for (const Segment& s : t.segments)
    q.min_segment_length = std::min(
        q.min_segment_length,
        (node_position(config, s.b.node) - node_position(config, s.a.node)).norm());
  q.min_wrapping_sin2 = 1.0;
  q.min_wrapping_angle = M_PI;
  q.max_wrapping_angle = 0;
  for (const WrappingPair& p : wrapping_pairs(swatch)) {
    ++q.wrapping_pairs;
    const double psi = std::abs(energies::wrapping_angle(
        node_position(config, p.q0), node_position(config, p.q1), node_position(config, p.arm_u),
        node_position(config, p.arm_v)));
    q.min_wrapping_angle = std::min(q.min_wrapping_angle, psi);
    q.max_wrapping_angle = std::max(q.max_wrapping_angle, psi);
  }
  for (const StitchContact& sc : t.stitch_contacts) {
    const Vec3 x0 = node_position(config, sc.q0), x1 = node_position(config, sc.q1);
    const Vec3 axis = x1 - x0;
    for (int arm : {sc.x2, sc.x3, sc.x4, sc.x5}) {
      if (arm < 0) continue;
      q.min_wrapping_sin2 =
          std::min(q.min_wrapping_sin2, sin2_between(axis, node_position(config, arm) - x0));
    }
  }
  return q;
}

Swatch build_swatch(const SwatchSpec& spec) {
  if (const std::string why = spec.validate(); !why.empty())
    throw ConfigError("swatch", why.substr(0, why.find(':')), "", why);
  Swatch sw;
  sw.spec = spec;
  sw.topology = build_topology(spec.pattern, spec.courses, spec.wales);
  const Topology& t = sw.topology;
  sw.config = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(kNodeStride * t.nodes.size()));

  for (const Loop& loop : t.loops) {
    // The head's z-offsets belong to the stitch pulled through it; the bind-off
    // row has none above and keeps its own orientation.
    const Stitch above = loop.course + 1 < t.courses
                             ? t.loops[t.loop_index(loop.course + 1, loop.wale)].stitch
                             : loop.stitch;
    for (int k = 0; k < 4; ++k)
      sw.config.segment<3>(x_index(loop.head[k])) =
          head_position(spec, loop.course, loop.wale, k, above);
  }

  // Material scale from an interior loop's yarn length (8 segments: L_b→…→R_b
  // plus the sinker to the next column), measured on course 1.
  if (spec.yarn_length_per_stitch_m) {
    const auto& visits = t.passes[std::min(1, t.courses - 1)].visits;
    const int per_loop = 8;
    const int start = per_loop * (t.wales / 2 > 0 ? t.wales / 2 - 1 : 0);
    double layout_length = 0;
    for (int i = start; i < start + per_loop && i + 1 < static_cast<int>(visits.size()); ++i)
      layout_length += (node_position(sw.config, visits[i + 1].node) -
                        node_position(sw.config, visits[i].node))
                           .norm();
    sw.material_scale = *spec.yarn_length_per_stitch_m / layout_length;
  }

  // Arc coordinates: cumulative material length along each pass from 0.
  for (const YarnPass& pass : t.passes) {
    double s = 0;
    for (size_t i = 0; i < pass.visits.size(); ++i) {
      if (i > 0)
        s += sw.material_scale * (node_position(sw.config, pass.visits[i].node) -
                                  node_position(sw.config, pass.visits[i - 1].node))
                                     .norm();
      sw.config[arc_index(pass.visits[i].node, pass.visits[i].slot)] = s;
    }
  }

  for (const StitchContact& sc : t.stitch_contacts) {
    sw.contact_rest_length_u.push_back(arc_coordinate(sw.config, sc.q1, kSlotU) -
                                       arc_coordinate(sw.config, sc.q0, kSlotU));
    sw.contact_rest_length_v.push_back(arc_coordinate(sw.config, sc.q1, kSlotV) -
                                       arc_coordinate(sw.config, sc.q0, kSlotV));
  }

  const LayoutQuality q = layout_quality(sw, sw.config);
  const double min_length = 1e-3 * std::min(spec.loop_width_m, spec.loop_height_m);
  if (!(q.min_segment_length > min_length)) {
    std::ostringstream msg;
    msg << "swatch: the loop shape gives a degenerate segment (shortest "
        << q.min_segment_length << " m); check swatch.loop_shape";
    throw InputError(msg.str());
  }
  if (!(q.min_wrapping_sin2 > 1e-4)) {
    std::ostringstream msg;
    msg << "swatch: the loop shape gives a degenerate wrapping triangle (min sin² "
        << q.min_wrapping_sin2 << "); check swatch.loop_shape";
    throw InputError(msg.str());
  }
  return sw;
}

}  // namespace knitcal
