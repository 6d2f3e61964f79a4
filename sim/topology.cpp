#include "sim/topology.hpp"

#include <algorithm>
#include <string>

#include "sim/errors.hpp"

namespace knitcal {

int Topology::num_two_pass_nodes() const {
  return static_cast<int>(
      std::count_if(nodes.begin(), nodes.end(), [](const ContactNode& n) { return n.two_pass(); }));
}

bool Topology::is_tied(int node, int slot) const {
  return std::any_of(tied.begin(), tied.end(),
                     [&](const Visit& v) { return v.node == node && v.slot == slot; });
}

Topology build_topology(const Pattern& pattern, int courses, int wales) {
  if (courses < 2 || wales < 2)
    throw InputError("swatch: need at least 2 courses and 2 wales (got " +
                     std::to_string(courses) + " × " + std::to_string(wales) + ")");
  Topology t;
  t.courses = courses;
  t.wales = wales;
  t.pattern = pattern;
  t.loops.resize(static_cast<size_t>(courses) * wales);
  t.nodes.reserve(t.loops.size() * 4);
  for (int r = 0; r < courses; ++r)
    for (int c = 0; c < wales; ++c) {
      Loop& loop = t.loops[t.loop_index(r, c)];
      loop.course = r;
      loop.wale = c;
      loop.stitch = pattern.stitch(r, c);
      for (int k = 0; k < 4; ++k) {
        loop.head[k] = static_cast<int>(t.nodes.size());
        ContactNode n;
        n.loop = t.loop_index(r, c);
        n.role = static_cast<HeadRole>(k);
        t.nodes.push_back(n);
      }
    }

  // Yarn passes, in the visiting order of MODEL.md §2.
  t.passes.resize(courses);
  for (int r = 0; r < courses; ++r) {
    YarnPass& pass = t.passes[r];
    pass.course = r;
    auto visit = [&](int node, int slot) {
      ContactNode& n = t.nodes[node];
      n.pass[slot] = r;
      n.visit[slot] = static_cast<int>(pass.visits.size());
      pass.visits.push_back({node, slot});
    };
    for (int c = 0; c < wales; ++c) {
      const Loop& own = t.loops[t.loop_index(r, c)];
      if (r > 0) {
        const Loop& below = t.loops[t.loop_index(r - 1, c)];
        visit(below.head[0], kSlotV);  // L_b
        visit(below.head[1], kSlotV);  // L_t
      }
      for (int k = 0; k < 4; ++k) visit(own.head[k], kSlotU);
      if (r > 0) {
        const Loop& below = t.loops[t.loop_index(r - 1, c)];
        visit(below.head[2], kSlotV);  // R_t
        visit(below.head[3], kSlotV);  // R_b
      }
    }
    t.tied.push_back(pass.visits.front());
    t.tied.push_back(pass.visits.back());
  }

  // Stitch contacts: head of (r, c) around the legs of (r+1, c).
  std::vector<int> contact_of_node(t.nodes.size(), -1);
  for (int r = 0; r + 1 < courses; ++r)
    for (int c = 0; c < wales; ++c) {
      const Loop& head = t.loops[t.loop_index(r, c)];
      const int above = t.loop_index(r + 1, c);
      for (int side = 0; side < 2; ++side) {
        StitchContact sc;
        sc.q0 = head.head[2 * side];
        sc.q1 = head.head[2 * side + 1];
        sc.pass_u = r;
        sc.pass_v = r + 1;
        sc.loop = above;
        sc.stitch = t.loops[above].stitch;
        sc.left = side == 0;
        const ContactNode& n0 = t.nodes[sc.q0];
        const ContactNode& n1 = t.nodes[sc.q1];
        const auto& pu = t.passes[r].visits;
        const auto& pv = t.passes[r + 1].visits;
        auto before = [](const std::vector<Visit>& v, int i) { return i > 0 ? v[i - 1].node : -1; };
        auto after = [](const std::vector<Visit>& v, int i) {
          return i + 1 < static_cast<int>(v.size()) ? v[i + 1].node : -1;
        };
        sc.x4 = before(pu, n0.visit[kSlotU]);
        sc.x5 = after(pu, n1.visit[kSlotU]);
        sc.x2 = before(pv, n0.visit[kSlotV]);
        sc.x3 = after(pv, n1.visit[kSlotV]);
        contact_of_node[sc.q0] = static_cast<int>(t.stitch_contacts.size());
        t.stitch_contacts.push_back(sc);
      }
    }

  for (const YarnPass& pass : t.passes)
    for (int i = 0; i + 1 < static_cast<int>(pass.visits.size()); ++i) {
      Segment s;
      s.pass = pass.course;
      s.visit = i;
      s.a = pass.visits[i];
      s.b = pass.visits[i + 1];
      const int sc = contact_of_node[s.a.node];
      if (sc >= 0 && t.stitch_contacts[sc].q1 == s.b.node) s.stitch_contact = sc;
      t.segments.push_back(s);
    }
  return t;
}

}  // namespace knitcal
