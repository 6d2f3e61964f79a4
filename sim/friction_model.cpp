#include "sim/friction_model.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>

#include "sim/configuration.hpp"

namespace knitcal {

namespace {

// Contact normal at a node: the normal of the plane best fitting the unit
// directions of its incident segments (smallest principal direction).
Vec3 contact_normal(const Topology& t, const Eigen::VectorXd& c, int node) {
  Mat3 cov = Mat3::Zero();
  const Vec3 x = node_position(c, node);
  for (int slot = 0; slot < 2; ++slot) {
    const int pass = t.nodes[node].pass[slot];
    if (pass < 0) continue;
    const auto& visits = t.passes[pass].visits;
    const int i = t.nodes[node].visit[slot];
    for (int j : {i - 1, i + 1}) {
      if (j < 0 || j >= static_cast<int>(visits.size())) continue;
      Vec3 d = node_position(c, visits[j].node) - x;
      const double n = d.norm();
      if (n > 0) cov += (d / n) * (d / n).transpose();
    }
  }
  Eigen::SelfAdjointEigenSolver<Mat3> eig(cov);
  return eig.eigenvectors().col(0);
}

// μN at the node of the arc coordinate `idx`: the largest force its anchor holds.
double coulomb_limit(const Model& model, int idx, const std::vector<double>& normal_force) {
  return model.material.friction_coefficient * normal_force[node_of_index(idx)];
}

}  // namespace

std::vector<double> normal_compression(const Model& model, const Eigen::VectorXd& config) {
  const Topology& t = model.topology();
  const int n = static_cast<int>(t.nodes.size());
  // Per-node force from each family, computed on the full configuration
  // (every position treated as free) so that clamped nodes get a value too.
  Eigen::VectorXd force_u = Eigen::VectorXd::Zero(3 * n);
  // Per pass-u stencil forces: evaluate the pure functions directly.
  const Material& m = model.material;
  const double R = model.swatch.spec.yarn_radius_m;
  const double k_s = m.youngs_modulus_Pa * M_PI * R * R;
  auto add = [&](int node, const Vec3& f) { force_u.segment<3>(3 * node) += f; };
  for (const YarnPass& pass : t.passes) {
    const auto& v = pass.visits;
    for (size_t i = 0; i < v.size(); ++i) {
      // Only forces of this pass on nodes where it is the u (head) pass.
      auto on_u = [&](size_t k) { return v[k].slot == kSlotU; };
      if (model.effects.bending && i > 0 && i + 1 < v.size() && on_u(i)) {
        Vec<11> q;
        q << node_position(config, v[i - 1].node),
            arc_coordinate(config, v[i - 1].node, v[i - 1].slot), node_position(config, v[i].node),
            node_position(config, v[i + 1].node),
            arc_coordinate(config, v[i + 1].node, v[i + 1].slot);
        const energies::BendingParams p{m.bending_stiffness_N_m2, model.effects.jamming,
                                        m.jamming_angle_rad, m.jamming_factor};
        const auto e = energies::bending(q, p, Need::Gradient);
        add(v[i].node, -e.gradient.segment<3>(4));
      }
    }
  }
  if (model.effects.wrapping) {
    for (const WrappingPair& w : model.wrapping) {
      energies::WrappingParams p;
      p.k_w = m.wrapping_stiffness_N;
      p.rest_length = w.rest_length;
      p.rest_angle = w.sign * m.wrapping_rest_angle_rad;
      p.degenerate_floor_fraction = m.wrapping_degenerate_floor;
      Vec<12> q;
      q << node_position(config, w.q0), node_position(config, w.q1),
          node_position(config, w.arm_u), node_position(config, w.arm_v);
      const auto e = energies::wrapping(q, p, Need::Gradient);
      add(w.q0, -e.gradient.segment<3>(0));
      add(w.q1, -e.gradient.segment<3>(3));
    }
  }
  std::vector<double> N(n, 0.0);
  for (int node = 0; node < n; ++node) {
    if (!t.nodes[node].two_pass()) continue;
    const Vec3 normal = contact_normal(t, config, node);
    N[node] = std::abs(force_u.segment<3>(3 * node).dot(normal));
    if (!model.effects.stretch) continue;
    // Stretch (paper §4.3): each yarn passes the contact offset by R along the
    // normal, so a segment under tension T pulls it onto the other yarn with
    // T·R/√(l² + R²). Both yarns press equally at equilibrium: take the mean.
    const Vec3 x = node_position(config, node);
    double pressing = 0;
    for (int slot = 0; slot < 2; ++slot) {
      const auto& visits = t.passes[t.nodes[node].pass[slot]].visits;
      const int i = t.nodes[node].visit[slot];
      for (int j : {i - 1, i + 1}) {
        if (j < 0 || j >= static_cast<int>(visits.size())) continue;
        const Visit& nb = visits[j];
        const double l = (node_position(config, nb.node) - x).norm();
        const double L = std::abs(arc_coordinate(config, nb.node, nb.slot) -
                                  arc_coordinate(config, node, slot));
        if (!(L > 0)) continue;
        const double tension = std::max(0.0, k_s * (l / L - 1));
        pressing += tension * R / std::sqrt(l * l + R * R);
      }
    }
    N[node] += 0.5 * pressing;
  }
  return N;
}

void set_slip_radii(Model& model, const std::vector<double>& normal_force) {
  if (!model.friction) return;
  auto& params = model.friction->params();
  const auto& stencils = model.friction->stencils();
  for (size_t i = 0; i < params.size(); ++i)
    params[i].slip_radius = coulomb_limit(model, stencils[i][0], normal_force) / params[i].k_f;
}

void hold_anchors(Model& model) {
  if (!model.friction) return;
  for (auto& p : model.friction->params()) p.slip_radius = std::numeric_limits<double>::infinity();
}

AnchorUpdate project_anchors(Model& model, const Eigen::VectorXd& config,
                             const std::vector<double>& normal_force) {
  AnchorUpdate u;
  if (!model.friction) return u;
  auto& params = model.friction->params();
  const auto& stencils = model.friction->stencils();
  for (size_t i = 0; i < params.size(); ++i) {
    const int idx = stencils[i][0];
    const double s = config[idx];
    const double limit = coulomb_limit(model, idx, normal_force);
    const double force = params[i].k_f * (s - params[i].anchor);
    if (std::abs(force) <= limit) continue;
    const double new_anchor = s - std::copysign(limit / params[i].k_f, force);
    u.max_change = std::max(u.max_change, std::abs(new_anchor - params[i].anchor));
    params[i].anchor = new_anchor;
    ++u.moved;
  }
  return u;
}

}  // namespace knitcal
