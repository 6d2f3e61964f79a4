// Yarn–yarn contact between segments (sim/yarn_contact.hpp): the candidate
// search against all pairs, the term's absence when off and its inactivity
// in the layout, and what it does in a pull: centrelines that pass through
// each other without it stay apart with it.
#include "sim/yarn_contact.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <cstdio>
#include <random>

#include "protocols/protocol.hpp"
#include "sim/assembler.hpp"
#include "sim/configuration.hpp"
#include "sim/model.hpp"
#include "sim/presets.hpp"

namespace knitcal {
namespace {

using energies::segment_distance;

Material with_contact(double k) {
  Material m = preset("sweater").material;
  m.yarn_contact_stiffness_N = k;
  return m;
}

Model garter(int courses, int wales, const Material& material) {
  return build_model(build_swatch(preset_swatch("sweater", "garter", courses, wales)), material, Effects::all());
}

double distance(const Model& m, const Eigen::VectorXd& c, int i, int j) {
  const Segment &a = m.topology().segments[i], &b = m.topology().segments[j];
  return segment_distance(node_position(c, a.a.node), node_position(c, a.b.node), node_position(c, b.a.node),
                          node_position(c, b.b.node));
}

double energy_of(const AssemblyResult& r, const std::string& name) {
  for (const auto& [n, e] : r.term_energy)
    if (n == name) return e;
  ADD_FAILURE() << "no term " << name;
  return NAN;
}

bool share_node(const Segment& a, const Segment& b) {
  return a.a.node == b.a.node || a.a.node == b.b.node || a.b.node == b.a.node || a.b.node == b.b.node;
}

TEST(YarnContactPairs, SegmentDistanceOfKnownConfigurations) {
  const Vec3 o(0, 0, 0), x(1, 0, 0);
  // Crossing at right angles, 0.3 apart.
  EXPECT_NEAR(segment_distance(o, x, Vec3(0.5, -1, 0.3), Vec3(0.5, 1, 0.3)), 0.3, 1e-15);
  // Collinear, a gap of 0.5 between the ends.
  EXPECT_NEAR(segment_distance(o, x, Vec3(1.5, 0, 0), Vec3(3, 0, 0)), 0.5, 1e-15);
  // Parallel, overlapping: the perpendicular distance.
  EXPECT_NEAR(segment_distance(o, x, Vec3(0.2, 0.4, 0), Vec3(2, 0.4, 0)), 0.4, 1e-15);
  // An end against the other's interior, and a point segment.
  EXPECT_NEAR(segment_distance(o, x, Vec3(0.5, 0.2, 0), Vec3(0.5, 2, 0)), 0.2, 1e-15);
  EXPECT_NEAR(segment_distance(o, o, Vec3(0, 1, 0), Vec3(0, 1, 0)), 1.0, 1e-15);
}

// The grid search finds exactly the eligible pairs within reach that an
// all-pairs search finds, on a perturbed swatch.
TEST(YarnContactPairs, CandidatesMatchAllPairsSearch) {
  const Model m = garter(5, 5, with_contact(10));
  std::mt19937_64 rng(3);
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::VectorXd c = m.swatch.config;
  const double r = m.swatch.spec.yarn_radius_m;
  for (int i = 0; i < c.size(); ++i)
    if (i % kNodeStride < 3) c[i] += 0.5 * r * n(rng);
  const double reach = 3 * r;
  const auto found = yarn_contact_candidates(m, c, reach);
  const auto& segs = m.topology().segments;
  const int ns = static_cast<int>(segs.size());
  std::vector<std::array<int, 2>> expected;
  for (int i = 0; i < ns; ++i)
    for (int j = i + 1; j < ns; ++j) {
      if (share_node(segs[i], segs[j])) continue;
      bool joined = false;
      for (const Segment& k : segs) joined = joined || (share_node(k, segs[i]) && share_node(k, segs[j]));
      if (!joined && distance(m, c, i, j) < reach) expected.push_back({i, j});
    }
  std::printf("  %d segments: %zu eligible pairs within 3R (all-pairs search), %zu found\n", ns, expected.size(),
              found.size());
  EXPECT_GT(expected.size(), 20u);
  EXPECT_EQ(found, expected);
}

// Off (stiffness 0) there is no term at all; on, its energy is zero in the
// layout (each pair's distance is at most its layout distance).
TEST(YarnContactPairs, AbsentWhenOffAndInactiveInTheLayout) {
  const Model off = garter(4, 4, with_contact(0));
  EXPECT_EQ(off.yarn_contact, nullptr);
  for (const auto& t : off.terms) EXPECT_NE(t->name(), "yarn_contact");
  Model on = garter(4, 4, with_contact(10));
  ASSERT_NE(on.yarn_contact, nullptr);
  EXPECT_GT(on.yarn_contact->size(), 0u);
  Assembler a(on);
  const AssemblyResult e = a.assemble(on.swatch.config, Need::Value, nullptr);
  EXPECT_LT(energy_of(e, "yarn_contact"), 1e-25);  // round-off of d against D
  // Squeezing the swatch through its thickness makes contacts act.
  Eigen::VectorXd squeezed = on.swatch.config;
  for (int node = 0; node < static_cast<int>(on.topology().nodes.size()); ++node)
    squeezed[x_index(node) + 2] *= 0.2;
  EXPECT_FALSE(update_yarn_contacts(on, on.swatch.config));  // the same pairs
  update_yarn_contacts(on, squeezed);
  a.rebuild();
  EXPECT_GT(energy_of(a.assemble(squeezed, Need::Value, nullptr), "yarn_contact"), 0.0);
}

// A course pull of a tight 5 × 5 garter (friction off, to 40 % strain):
// without yarn contact centrelines pass far into each other; with it no
// pair closes to less than 90 % of its contact distance.
TEST(YarnContactPairs, KeepsYarnsApartInACoursePull) {
  SwatchSpec spec = preset_swatch("sweater", "garter", 5, 5);
  spec.loop_width_m = 2.4e-3;
  spec.loop_height_m = 2.0e-3;
  spec.yarn_radius_m = 0.54e-3;
  spec.yarn_length_per_stitch_m = 10.55e-3;
  double worst[2] = {0, 0};
  for (int on = 0; on < 2; ++on) {
    const Material mat = with_contact(on ? 10 : 0);
    ProtocolOptions o;
    for (const char* s : {"protocol=tensile", "direction=course", "max_force_N_per_m=400", "max_strain=0.4",
                          "unload=false", "load_steps=5"})
      set_protocol_option(o, s);
    Effects e = protocol_effects(o);
    e.apply("-friction");
    const ProtocolResult r = run_protocol(spec, mat, e, o);
    ASSERT_FALSE(r.frames.empty());
    const Model m = build_model(build_swatch(spec), with_contact(10), e);  // measures pairs; needs the term
    worst[on] = closest_contact(m, r.frames.back().config, 2 * spec.yarn_radius_m).ratio;
    std::printf("  yarn contact %s: force %.2f N/m at strain %.3f, %d load steps, %d Newton iterations, %.1f s; "
                "closest pair at %.3f of its contact distance\n",
                on ? "on " : "off", r.curve.y.back(), r.curve.x.back(), r.load_steps, r.newton_iterations, r.wall_s,
                worst[on]);
  }
  EXPECT_LT(worst[0], 0.5) << "without contact the yarns no longer overlap: the case shows nothing";
  EXPECT_GT(worst[1], 0.9);
}

}  // namespace
}  // namespace knitcal
