#include "sim/swatch_io.hpp"

#include <cmath>
#include <limits>
#include <sstream>

#include "sim/configuration.hpp"

namespace knitcal {

SwatchSummary summarize(const Model& model, const Assembler& assembler) {
  const Topology& t = model.topology();
  SwatchSummary s;
  s.loops = static_cast<long long>(t.loops.size());
  s.nodes = static_cast<long long>(t.nodes.size());
  s.two_pass_nodes = t.num_two_pass_nodes();
  s.dofs = model.layout.num_dofs();
  s.free_dofs = model.layout.num_free();
  s.segments = static_cast<long long>(t.segments.size());
  s.stitch_contacts = static_cast<long long>(t.stitch_contacts.size());
  for (const auto& term : model.terms)
    if (term->name() == "wrapping") s.wrapping_pairs = static_cast<long long>(term->size());
  s.hessian_nonzero_blocks = assembler.nonzero_blocks();
  s.max_blocks_per_row = assembler.max_blocks_per_row();
  s.hessian_nonzeros = 2 * assembler.nonzeros_lower() - model.layout.num_free();
  return s;
}

std::string SwatchSummary::to_json() const {
  std::ostringstream o;
  o << "{\"loops\": " << loops << ", \"nodes\": " << nodes << ", \"two_pass_nodes\": "
    << two_pass_nodes << ", \"dofs\": " << dofs << ", \"free_dofs\": " << free_dofs
    << ", \"segments\": " << segments << ", \"stitch_contacts\": " << stitch_contacts
    << ", \"wrapping_pairs\": " << wrapping_pairs
    << ", \"hessian_nonzero_blocks\": " << hessian_nonzero_blocks
    << ", \"max_blocks_per_row\": " << max_blocks_per_row
    << ", \"hessian_nonzeros\": " << hessian_nonzeros << "}";
  return o.str();
}

std::string SwatchSummary::to_text() const {
  std::ostringstream o;
  o << "loops                   " << loops << "\n"
    << "contact nodes           " << nodes << " (" << two_pass_nodes << " on two passes)\n"
    << "DoFs                    " << dofs << " (" << free_dofs << " free)\n"
    << "segments (per pass)     " << segments << "\n"
    << "stitch contacts         " << stitch_contacts << " (" << wrapping_pairs
    << " wrapping pairs)\n"
    << "Hessian non-zero blocks " << hessian_nonzero_blocks << " (node blocks, both triangles)\n"
    << "max blocks per row      " << max_blocks_per_row << "\n"
    << "Hessian non-zeros       " << hessian_nonzeros << "\n";
  return o.str();
}

std::string effective_config_toml(const Model& model) {
  std::ostringstream o;
  o << model.swatch.spec.to_toml() << "\n" << model.material.to_toml() << "\n"
    << "[effects]\nactive = \"" << model.effects.to_string() << "\"\n";
  return o.str();
}

void write_model(h5::File& f, const Model& model, const Eigen::VectorXd& config,
                 const std::string& effective_config) {
  using u64 = std::uint64_t;
  const Topology& t = model.topology();
  const u64 n = t.nodes.size();
  f.attr("/", "format", std::string("knitcal"));
  f.attr("/", "config", effective_config);

  f.create_group("/topology");
  f.attr("/topology", "pattern", t.pattern.name());
  f.attr("/topology", "courses", static_cast<std::int64_t>(t.courses));
  f.attr("/topology", "wales", static_cast<std::int64_t>(t.wales));
  f.attr("/topology", "config_layout",
         std::string("per node [x y z u v]; u = slot 0 (head pass), v = slot 1 (leg pass)"));
  {
    std::vector<std::int32_t> course, wale, stitch, head;
    for (const Loop& l : t.loops) {
      course.push_back(l.course);
      wale.push_back(l.wale);
      stitch.push_back(static_cast<int>(l.stitch));
      for (int h : l.head) head.push_back(h);
    }
    const u64 nl = t.loops.size();
    f.write("/topology/loop_course", course, {nl});
    f.write("/topology/loop_wale", wale, {nl});
    f.write("/topology/loop_stitch", stitch, {nl});
    f.attr("/topology/loop_stitch", "meaning", std::string("1 knit, -1 purl"));
    f.write("/topology/loop_head_nodes", head, {nl, 4});
  }
  {
    std::vector<std::int32_t> loop, role, pass, visit;
    for (const ContactNode& nd : t.nodes) {
      loop.push_back(nd.loop);
      role.push_back(static_cast<int>(nd.role));
      pass.push_back(nd.pass[0]);
      pass.push_back(nd.pass[1]);
      visit.push_back(nd.visit[0]);
      visit.push_back(nd.visit[1]);
    }
    f.write("/topology/node_loop", loop, {n});
    f.write("/topology/node_role", role, {n});
    f.attr("/topology/node_role", "meaning", std::string("0..3 = H1..H4"));
    f.write("/topology/node_pass", pass, {n, 2});
    f.write("/topology/node_visit", visit, {n, 2});
  }
  {
    std::vector<std::int32_t> offsets{0}, nodes, slots;
    for (const YarnPass& p : t.passes) {
      for (const Visit& v : p.visits) {
        nodes.push_back(v.node);
        slots.push_back(v.slot);
      }
      offsets.push_back(static_cast<std::int32_t>(nodes.size()));
    }
    f.write("/topology/pass_offsets", offsets, {offsets.size()});
    f.write("/topology/pass_visit_node", nodes, {nodes.size()});
    f.write("/topology/pass_visit_slot", slots, {slots.size()});
  }
  {
    std::vector<std::int32_t> seg, sc_of;
    for (const Segment& s : t.segments) {
      seg.insert(seg.end(), {s.a.node, s.a.slot, s.b.node, s.b.slot, s.pass});
      sc_of.push_back(s.stitch_contact);
    }
    f.write("/topology/segments", seg, {t.segments.size(), 5});
    f.attr("/topology/segments", "columns",
           std::string("node_a, slot_a, node_b, slot_b, pass"));
    f.write("/topology/segment_stitch_contact", sc_of, {t.segments.size()});
  }
  {
    std::vector<std::int32_t> sc;
    for (const StitchContact& c : t.stitch_contacts)
      sc.insert(sc.end(), {c.q0, c.q1, c.pass_u, c.pass_v, c.x2, c.x3, c.x4, c.x5, c.loop,
                           static_cast<int>(c.stitch)});
    f.write("/topology/stitch_contacts", sc, {t.stitch_contacts.size(), 10});
    f.attr("/topology/stitch_contacts", "columns",
           std::string("q0, q1, pass_u, pass_v, x2, x3, x4, x5, loop, stitch"));
  }
  {
    std::vector<std::int32_t> tied;
    for (const Visit& v : t.tied) tied.insert(tied.end(), {v.node, v.slot});
    f.write("/topology/tied_arc_coordinates", tied, {t.tied.size(), 2});
  }

  f.create_group("/state");
  {
    std::vector<double> x(3 * n), s(2 * n);
    for (u64 i = 0; i < n; ++i) {
      for (int k = 0; k < 3; ++k) x[3 * i + k] = config[x_index(static_cast<int>(i)) + k];
      for (int slot = 0; slot < 2; ++slot)
        s[2 * i + slot] = t.nodes[i].pass[slot] >= 0
                              ? config[arc_index(static_cast<int>(i), slot)]
                              : std::numeric_limits<double>::quiet_NaN();
    }
    f.write("/state/x", x, {n, 3}, "m");
    f.write("/state/s", s, {n, 2}, "m");
    f.attr("/state/s", "meaning", std::string("arc coordinates u, v; NaN where the node has no such pass"));
  }

  f.create_group("/parameters");
  const Material& m = model.material;
  const SwatchSpec& sp = model.swatch.spec;
  f.attr("/parameters", "material", m.name);
  f.attr("/parameters", "linear_density", m.linear_density_kg_per_m, "kg/m");
  f.attr("/parameters", "youngs_modulus", m.youngs_modulus_Pa, "Pa");
  f.attr("/parameters", "bending_stiffness", m.bending_stiffness_N_m2, "N m^2");
  f.attr("/parameters", "jamming_angle", m.jamming_angle_rad, "rad");
  f.attr("/parameters", "jamming_factor", m.jamming_factor, "1");
  f.attr("/parameters", "wrapping_stiffness", m.wrapping_stiffness_N, "N");
  f.attr("/parameters", "wrapping_rest_angle", m.wrapping_rest_angle_rad, "rad");
  f.attr("/parameters", "stitch_length_stiffness", m.stitch_length_stiffness_N, "N");
  f.attr("/parameters", "loop_contact_stiffness", m.loop_contact_stiffness_N, "N");
  f.attr("/parameters", "wrapping_degenerate_floor", m.wrapping_degenerate_floor, "1");
  f.attr("/parameters", "yarn_contact_stiffness", m.yarn_contact_stiffness_N, "N");
  f.attr("/parameters", "friction_stiffness", m.friction_stiffness_N_per_m, "N/m");
  f.attr("/parameters", "friction_coefficient", m.friction_coefficient, "1");
  f.attr("/parameters", "rayleigh_alpha", m.rayleigh_alpha_per_s, "1/s");
  f.attr("/parameters", "rayleigh_beta", m.rayleigh_beta_s, "s");
  f.write("/parameters/gravity",
          std::vector<double>{m.gravity_m_per_s2.x(), m.gravity_m_per_s2.y(), m.gravity_m_per_s2.z()},
          {3}, "m/s^2");
  f.attr("/parameters", "pattern", sp.pattern.name());
  f.attr("/parameters", "loop_width", sp.loop_width_m, "m");
  f.attr("/parameters", "loop_height", sp.loop_height_m, "m");
  f.attr("/parameters", "yarn_radius", sp.yarn_radius_m, "m");
  f.attr("/parameters", "material_scale", model.swatch.material_scale, "1");

  f.create_group("/effects");
  for (const auto& name : Effects::names())
    f.attr("/effects", name, static_cast<std::int64_t>(model.effects.get(name) ? 1 : 0));
  f.attr("/effects", "active", model.effects.to_string());

  f.create_group("/dofs");
  {
    const auto& layout = model.layout;
    std::vector<std::uint8_t> kind(layout.full_size());
    for (int i = 0; i < layout.full_size(); ++i) kind[i] = static_cast<std::uint8_t>(layout.kind(i));
    f.write("/dofs/kind", kind, {n, 5});
    f.attr("/dofs/kind", "meaning", std::string("0 absent, 1 fixed (tied or sliding off), 2 prescribed, 3 free"));
    f.attr("/dofs", "dofs", static_cast<std::int64_t>(layout.num_dofs()));
    f.attr("/dofs", "free", static_cast<std::int64_t>(layout.num_free()));
  }
}

}  // namespace knitcal
