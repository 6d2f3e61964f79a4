// Initial layout: non-degenerate segments and wrapping triangles, knit/purl
// mirror, arc coordinates, yarn length per stitch.
#include "sim/swatch.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "sim/configuration.hpp"
#include "sim/presets.hpp"

namespace knitcal {
namespace {

SwatchSpec spec_for(const std::string& pattern, const std::string& preset_name = "sweater") {
  return preset_swatch(preset_name, pattern, 6, 8);
}

TEST(Swatch, LayoutIsNonDegenerateForEveryPatternAndPreset) {
  for (const char* preset_name : {"sweater", "shirt", "pullover"})
    for (const char* pattern : {"stockinette", "garter", "rib1x1", "rib2x2", "seed"}) {
      const Swatch sw = build_swatch(spec_for(pattern, preset_name));
      const LayoutQuality q = layout_quality(sw, sw.config);
      const double R = sw.spec.yarn_radius_m;
      EXPECT_GT(q.min_segment_length, 0.3 * R) << pattern << " " << preset_name;
      // Every wrapping arm makes at least ~17° with its contact axis.
      EXPECT_GT(q.min_wrapping_sin2, 0.09) << pattern << " " << preset_name;
      EXPECT_GT(q.wrapping_pairs, 0);
    }
}

TEST(Swatch, ArcCoordinatesAreCumulativeLengthsAlongEachPass) {
  const Swatch sw = build_swatch(spec_for("garter"));
  for (const YarnPass& p : sw.topology.passes) {
    EXPECT_EQ(arc_coordinate(sw.config, p.visits[0].node, p.visits[0].slot), 0.0);
    for (size_t i = 1; i < p.visits.size(); ++i) {
      const Visit &a = p.visits[i - 1], &b = p.visits[i];
      const double L = arc_coordinate(sw.config, b.node, b.slot) - arc_coordinate(sw.config, a.node, a.slot);
      const double l = (node_position(sw.config, b.node) - node_position(sw.config, a.node)).norm();
      EXPECT_NEAR(L, l, 1e-15);
    }
  }
  for (double L : sw.contact_rest_length_u) EXPECT_GT(L, 0);
  for (double L : sw.contact_rest_length_v) EXPECT_GT(L, 0);
}

TEST(Swatch, YarnLengthPerStitchScalesMaterialLengths) {
  SwatchSpec s = spec_for("stockinette");
  // An interior loop of course 1: 8 segments starting at its L_b.
  auto loop_length = [&](const Swatch& sw) {
    const auto& v = sw.topology.passes[1].visits;
    const int start = 8 * (s.wales / 2 - 1);
    double total = 0;
    for (int i = start; i < start + 8; ++i)
      total += arc_coordinate(sw.config, v[i + 1].node, v[i + 1].slot) -
               arc_coordinate(sw.config, v[i].node, v[i].slot);
    return total;
  };
  const double layout = loop_length(build_swatch(s));
  s.yarn_length_per_stitch_m = 1.25 * layout;
  const Swatch sw = build_swatch(s);
  EXPECT_NEAR(loop_length(sw), 1.25 * layout, 1e-12 * layout);
  EXPECT_NEAR(sw.material_scale, 1.25, 1e-12);
}

TEST(Swatch, PurlIsTheMirrorOfKnit) {
  SwatchSpec knit = spec_for("stockinette");
  const Swatch a = build_swatch(knit);
  // Reverse stockinette: every stitch purl. No named pattern gives it, so
  // compare head positions directly.
  for (const Loop& l : a.topology.loops)
    for (int k = 0; k < 4; ++k) {
      const Vec3 pk = head_position(knit, l.course, l.wale, k, Stitch::Knit);
      const Vec3 pp = head_position(knit, l.course, l.wale, k, Stitch::Purl);
      EXPECT_EQ(pk.x(), pp.x());
      EXPECT_EQ(pk.y(), pp.y());
      EXPECT_EQ(pk.z(), -pp.z());
    }
}

TEST(Swatch, WrappingAnglesOfTheLayout) {
  // The layout starts every wrapping pair more wrapped than the rest angle
  // π/2 (so stitches tend to unwrap, paper §4.2), away from 0 and π, and a
  // purl stitch wraps in the opposite sense of a knit one.
  for (const char* pattern : {"stockinette", "garter", "rib2x2", "seed"}) {
    const Swatch sw = build_swatch(spec_for(pattern));
    const auto pairs = wrapping_pairs(sw);
    ASSERT_FALSE(pairs.empty());
    double lo = 10, hi = 0;
    // sense[left][end]: sign(ψ)·stitch for each kind of pair, which must not
    // depend on whether the stitch is knit or purl.
    int sense[2][2] = {{0, 0}, {0, 0}};
    for (const WrappingPair& w : pairs) {
      const StitchContact& sc = sw.topology.stitch_contacts[w.contact];
      const double a = std::abs(w.layout_angle);
      lo = std::min(lo, a);
      hi = std::max(hi, a);
      const int end = w.arm_u == sc.x4 ? 0 : 1;
      const int s = (w.layout_angle > 0 ? 1 : -1) * static_cast<int>(sc.stitch);
      int& expected = sense[sc.left ? 1 : 0][end];
      if (expected == 0) expected = s;
      EXPECT_EQ(s, expected) << pattern;
      EXPECT_EQ(w.sign, w.layout_angle > 0 ? 1 : -1);
    }
    std::printf("%s: layout |ψ| in [%.1f°, %.1f°] over %zu pairs\n", pattern, lo * 180 / M_PI,
                hi * 180 / M_PI, pairs.size());
    EXPECT_GT(lo, 0.55 * M_PI) << pattern;
    EXPECT_LT(hi, 0.9 * M_PI) << pattern;
  }
}

TEST(Swatch, DegenerateLoopShapeIsRejected) {
  SwatchSpec s = spec_for("garter");
  // H2 on the axis through H1 and the leg below: zero-length contact.
  s.loop_shape.head[1] = s.loop_shape.head[0];
  EXPECT_THROW(build_swatch(s), std::exception);
}

}  // namespace
}  // namespace knitcal
