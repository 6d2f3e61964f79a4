#include "sim/model.hpp"
#include "sim/yarn_contact.hpp"

#include <algorithm>
#include <cmath>

#include "sim/configuration.hpp"
#include "sim/errors.hpp"

namespace knitcal {

namespace {

std::array<int, 8> segment_stencil(const Segment& s) {
  const int a = x_index(s.a.node), b = x_index(s.b.node);
  return {a, a + 1, a + 2, arc_index(s.a.node, s.a.slot),
          b, b + 1, b + 2, arc_index(s.b.node, s.b.slot)};
}

}  // namespace

// The reductions of energy_term.hpp: stretch sees (x_b − x_a, s_b − s_a);
// bending (x_b − x_a, x_c − x_b, s_c − s_a); wrapping (x1 − x0, x4 − x0, x1 − x3);
// yarn contact (a1 − a0, b0 − a0, b1 − a0).
Eigen::Matrix<double, 4, 8> stretch_reduction() {
  Eigen::Matrix<double, 4, 8> j = Eigen::Matrix<double, 4, 8>::Zero();
  for (int k = 0; k < 3; ++k) {
    j(k, k) = -1;
    j(k, 4 + k) = 1;
  }
  j(3, 3) = -1;
  j(3, 7) = 1;
  return j;
}

Eigen::Matrix<double, 7, 11> bending_reduction() {
  Eigen::Matrix<double, 7, 11> j = Eigen::Matrix<double, 7, 11>::Zero();
  for (int k = 0; k < 3; ++k) {
    j(k, k) = -1;      // e1 = x_b − x_a
    j(k, 4 + k) = 1;
    j(3 + k, 4 + k) = -1;  // e2 = x_c − x_b
    j(3 + k, 7 + k) = 1;
  }
  j(6, 3) = -1;  // Δu = s_c − s_a
  j(6, 10) = 1;
  return j;
}

Eigen::Matrix<double, 9, 12> yarn_contact_reduction() {
  Eigen::Matrix<double, 9, 12> j = Eigen::Matrix<double, 9, 12>::Zero();
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 3; ++k) {
      j(3 * r + k, k) = -1;
      j(3 * r + k, 3 * (r + 1) + k) = 1;
    }
  return j;
}

Eigen::Matrix<double, 9, 12> wrapping_reduction() {
  Eigen::Matrix<double, 9, 12> j = Eigen::Matrix<double, 9, 12>::Zero();
  for (int k = 0; k < 3; ++k) {
    j(k, k) = -1;  // E = x1 − x0
    j(k, 3 + k) = 1;
    j(3 + k, k) = -1;  // a = x4 − x0
    j(3 + k, 6 + k) = 1;
    j(6 + k, 3 + k) = 1;  // c = x1 − x3
    j(6 + k, 9 + k) = -1;
  }
  return j;
}


void rebuild_terms(Model& m, const Eigen::VectorXd& config) {
  const Topology& t = m.swatch.topology;
  const Material& mat = m.material;
  const Effects& fx = m.effects;
  const double radius = m.swatch.spec.yarn_radius_m;
  m.terms.clear();
  m.friction = nullptr;
  m.yarn_contact = nullptr;
  m.yarn_contact_pairs.clear();
  m.segment_stencils.clear();
  for (const Segment& s : t.segments) m.segment_stencils.push_back(segment_stencil(s));

  if (fx.stretch) {
    auto term = std::make_unique<StretchTerm>("stretch", &energies::stretch, stretch_reduction());
    const energies::StretchParams p{mat.youngs_modulus_Pa * M_PI * radius * radius};
    for (const auto& st : m.segment_stencils) term->add(st, p);
    m.terms.push_back(std::move(term));
  }
  if (fx.gravity) {
    auto term = std::make_unique<GravityTerm>("gravity", &energies::gravity);
    const energies::GravityParams p{mat.linear_density_kg_per_m, mat.gravity_m_per_s2};
    for (const auto& st : m.segment_stencils) term->add(st, p);
    m.terms.push_back(std::move(term));
  }
  if (fx.bending) {
    auto term = std::make_unique<BendingTerm>("bending", &energies::bending, bending_reduction());
    const energies::BendingParams p{mat.bending_stiffness_N_m2, fx.jamming,
                                    mat.jamming_angle_rad, mat.jamming_factor};
    for (const YarnPass& pass : t.passes)
      for (size_t i = 1; i + 1 < pass.visits.size(); ++i) {
        const Visit &a = pass.visits[i - 1], &b = pass.visits[i], &c = pass.visits[i + 1];
        const int xa = x_index(a.node), xb = x_index(b.node), xc = x_index(c.node);
        term->add({xa, xa + 1, xa + 2, arc_index(a.node, a.slot), xb, xb + 1, xb + 2, xc, xc + 1,
                   xc + 2, arc_index(c.node, c.slot)},
                  p);
      }
    m.terms.push_back(std::move(term));
  }
  if (fx.wrapping) {
    auto term = std::make_unique<WrappingTerm>("wrapping", &energies::wrapping, wrapping_reduction());
    for (const WrappingPair& w : m.wrapping) {
      energies::WrappingParams p;
      p.k_w = mat.wrapping_stiffness_N;
      p.rest_length = w.rest_length;
      p.rest_angle = w.sign * mat.wrapping_rest_angle_rad;
      p.degenerate_floor_fraction = mat.wrapping_degenerate_floor;
      const int i0 = x_index(w.q0), i1 = x_index(w.q1), i4 = x_index(w.arm_u),
                i3 = x_index(w.arm_v);
      term->add({i0, i0 + 1, i0 + 2, i1, i1 + 1, i1 + 2, i4, i4 + 1, i4 + 2, i3, i3 + 1, i3 + 2},
                p);
    }
    m.terms.push_back(std::move(term));
  }
  if (fx.sliding) {
    auto length = std::make_unique<StitchLengthTerm>("stitch_length", &energies::stitch_length);
    for (size_t k = 0; k < t.stitch_contacts.size(); ++k) {
      const StitchContact& sc = t.stitch_contacts[k];
      length->add({arc_index(sc.q0, kSlotU), arc_index(sc.q1, kSlotU)},
                  {mat.stitch_length_stiffness_N, m.swatch.contact_rest_length_u[k]});
      length->add({arc_index(sc.q0, kSlotV), arc_index(sc.q1, kSlotV)},
                  {mat.stitch_length_stiffness_N, m.swatch.contact_rest_length_v[k]});
    }
    m.terms.push_back(std::move(length));

    auto contact = std::make_unique<LoopContactTerm>("loop_contact", &energies::loop_contact);
    for (const Segment& s : t.segments) {
      if (s.stitch_contact >= 0) continue;
      const double rest = arc_coordinate(m.swatch.config, s.b.node, s.b.slot) -
                          arc_coordinate(m.swatch.config, s.a.node, s.a.slot);
      contact->add({arc_index(s.a.node, s.a.slot), arc_index(s.b.node, s.b.slot)},
                   {mat.loop_contact_stiffness_N, std::min(2 * radius, rest)});
    }
    m.terms.push_back(std::move(contact));
  }
  if (fx.friction) {
    auto term = std::make_unique<FrictionTerm>("friction", &energies::friction);
    for (int node = 0; node < static_cast<int>(t.nodes.size()); ++node)
      for (int slot = 0; slot < 2; ++slot) {
        const int idx = arc_index(node, slot);
        if (!m.layout.is_dof(idx)) continue;
        term->add({idx}, {mat.friction_stiffness_N_per_m, config[idx]});
      }
    m.friction = term.get();
    m.terms.push_back(std::move(term));
  }
  if (mat.yarn_contact_stiffness_N > 0) {
    auto term = std::make_unique<YarnContactTerm>("yarn_contact", &energies::yarn_contact,
                                                  yarn_contact_reduction());
    m.yarn_contact = term.get();
    m.terms.push_back(std::move(term));
    if (m.yarn_contact_near.size() != t.segments.size()) m.yarn_contact_near = yarn_contact_neighbourhoods(t);
    update_yarn_contacts(m, config);
  }
}

Model build_model(const Swatch& swatch, const Material& material, const Effects& effects) {
  if (const std::string why = material.validate(); !why.empty())
    throw ConfigError("material", why.substr(0, why.find(':')), "", why);
  Model m;
  m.swatch = swatch;
  m.material = material;
  m.effects = effects;
  m.layout = DofLayout(swatch.topology, effects);
  m.wrapping = wrapping_pairs(m.swatch);
  rebuild_terms(m, swatch.config);
  return m;
}

}  // namespace knitcal
