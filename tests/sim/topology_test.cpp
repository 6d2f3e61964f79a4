// Topology counts and structure for every pattern at three sizes (MODEL.md §2).
#include "sim/topology.hpp"

#include <gtest/gtest.h>

#include <map>
#include <set>

#include "sim/dof_layout.hpp"
#include "sim/pattern.hpp"

namespace knitcal {
namespace {

struct Size {
  int courses, wales;
};

const char* kPatterns[] = {"stockinette", "garter", "rib1x1", "rib2x2", "seed"};
const Size kSizes[] = {{3, 4}, {8, 6}, {20, 20}};

class TopologyCounts : public ::testing::TestWithParam<std::tuple<const char*, Size>> {};

TEST_P(TopologyCounts, NodesDofsAndBoundariesAreExact) {
  const auto [name, size] = GetParam();
  const Topology t = build_topology(parse_pattern(name), size.courses, size.wales);
  const long long N = static_cast<long long>(size.courses) * size.wales;
  const int C = size.courses, W = size.wales;

  // Exactly 4 nodes per loop: each loop owns its head's 4 nodes.
  EXPECT_EQ(static_cast<long long>(t.nodes.size()), 4 * N);
  // Every node below the bind-off row is on two passes; bind-off heads on one.
  EXPECT_EQ(t.num_two_pass_nodes(), 4 * W * (C - 1));
  // Segments: 8 per loop per pass (7 inside the loop + sinker), the last
  // column has no sinker; the cast-on course visits only its heads (4 per loop).
  EXPECT_EQ(static_cast<long long>(t.segments.size()), (8LL * W - 1) * (C - 1) + (4LL * W - 1));
  EXPECT_EQ(static_cast<long long>(t.stitch_contacts.size()), 2LL * W * (C - 1));

  // DoFs with sliding: 20 per loop, minus 2 per bind-off node (3 instead of 5)
  // and 1 per tied yarn end (2 per course).
  const DofLayout with_sliding(t, Effects::all());
  EXPECT_EQ(with_sliding.num_dofs(), 20 * N - 8 * W - 2 * C);
  Effects no_sliding = Effects::all();
  no_sliding.set("sliding", false);
  const DofLayout without(t, no_sliding);
  EXPECT_EQ(without.num_dofs(), 12 * N);
  std::printf("%s %dx%d: %lld loops, %zu nodes (%.3f/loop), %d DoFs (%.3f/loop)\n", name, C, W, N,
              t.nodes.size(), t.nodes.size() / double(N), with_sliding.num_dofs(),
              with_sliding.num_dofs() / double(N));
}

TEST_P(TopologyCounts, PassesAndStitchContactsAreConsistent) {
  const auto [name, size] = GetParam();
  const Topology t = build_topology(parse_pattern(name), size.courses, size.wales);

  // Each node's recorded (pass, visit) points back at it, once per slot.
  std::map<std::pair<int, int>, int> visits_of;  // (node, slot) → count
  for (const YarnPass& p : t.passes)
    for (size_t i = 0; i < p.visits.size(); ++i) {
      const Visit& v = p.visits[i];
      ++visits_of[{v.node, v.slot}];
      EXPECT_EQ(t.nodes[v.node].pass[v.slot], p.course);
      EXPECT_EQ(t.nodes[v.node].visit[v.slot], static_cast<int>(i));
    }
  for (size_t n = 0; n < t.nodes.size(); ++n) {
    const Loop& loop = t.loops[t.nodes[n].loop];
    const bool interior = loop.course + 1 < t.courses;
    EXPECT_EQ(visits_of[std::make_pair(static_cast<int>(n), int(kSlotU))], 1);
    EXPECT_EQ(visits_of[std::make_pair(static_cast<int>(n), int(kSlotV))], interior ? 1 : 0) << "node " << n;
    EXPECT_EQ(t.nodes[n].two_pass(), interior);
  }

  // Every stitch contact's two nodes are adjacent, in the same order, on both passes.
  for (const StitchContact& sc : t.stitch_contacts) {
    for (int slot : {kSlotU, kSlotV}) {
      const ContactNode& a = t.nodes[sc.q0];
      const ContactNode& b = t.nodes[sc.q1];
      ASSERT_EQ(a.pass[slot], b.pass[slot]);
      EXPECT_EQ(b.visit[slot], a.visit[slot] + 1);
    }
    EXPECT_EQ(t.nodes[sc.q0].pass[kSlotU], sc.pass_u);
    EXPECT_EQ(t.nodes[sc.q0].pass[kSlotV], sc.pass_v);
    EXPECT_EQ(sc.pass_v, sc.pass_u + 1);
    EXPECT_EQ(sc.stitch, t.loops[sc.loop].stitch);
  }

  // Exactly the stitch-contact segments are marked, once per pass.
  int marked = 0;
  for (const Segment& s : t.segments)
    if (s.stitch_contact >= 0) {
      ++marked;
      EXPECT_EQ(t.stitch_contacts[s.stitch_contact].q0, s.a.node);
      EXPECT_EQ(t.stitch_contacts[s.stitch_contact].q1, s.b.node);
    }
  EXPECT_EQ(marked, 2 * static_cast<int>(t.stitch_contacts.size()));

  // Both ends of every course are tied.
  EXPECT_EQ(static_cast<int>(t.tied.size()), 2 * t.courses);
  for (const YarnPass& p : t.passes) {
    EXPECT_TRUE(t.is_tied(p.visits.front().node, p.visits.front().slot));
    EXPECT_TRUE(t.is_tied(p.visits.back().node, p.visits.back().slot));
  }
}

INSTANTIATE_TEST_SUITE_P(AllPatterns, TopologyCounts,
                         ::testing::Combine(::testing::ValuesIn(kPatterns),
                                            ::testing::ValuesIn(kSizes)));

TEST(Topology, StitchesFollowThePattern) {
  const Topology garter = build_topology(parse_pattern("garter"), 4, 3);
  for (const StitchContact& sc : garter.stitch_contacts)
    EXPECT_EQ(sc.stitch, garter.loops[sc.loop].course % 2 == 0 ? Stitch::Knit : Stitch::Purl);
  const Topology rib = build_topology(parse_pattern("rib2x2"), 3, 8);
  for (const Loop& l : rib.loops) EXPECT_EQ(l.stitch, (l.wale / 2) % 2 == 0 ? Stitch::Knit : Stitch::Purl);
}

TEST(Topology, RejectsTooSmallSwatches) {
  EXPECT_THROW(build_topology(parse_pattern("garter"), 1, 5), std::exception);
  EXPECT_THROW(build_topology(parse_pattern("garter"), 5, 1), std::exception);
}

}  // namespace
}  // namespace knitcal
