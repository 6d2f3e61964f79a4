// Initial layout: non-degenerate segments and wrapping triangles, knit/purl
// mirror, arc coordinates, yarn length per stitch.
#include "sim/swatch.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "sim/configuration.hpp"
#include "sim/energies/wrapping.hpp"
#include "sim/presets.hpp"

namespace knitcal {
namespace {

SwatchSpec spec_for(const std::string& pattern, const std::string& preset_name = "sweater") {
  const Preset p = preset(preset_name);
  SwatchSpec s;
  s.pattern = parse_pattern(pattern);
  s.courses = 6;
  s.wales = 8;
  s.loop_width_m = p.loop_width_m;
  s.loop_height_m = p.loop_height_m;
  s.yarn_radius_m = p.yarn_radius_m;
  return s;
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
  s.yarn_length_per_stitch_m = 0.0125;
  const Swatch sw = build_swatch(s);
  const auto& v = sw.topology.passes[1].visits;
  // An interior loop of course 1: 8 segments starting at its L_b.
  const int start = 8 * (s.wales / 2 - 1);
  double total = 0;
  for (int i = start; i < start + 8; ++i)
    total += arc_coordinate(sw.config, v[i + 1].node, v[i + 1].slot) -
             arc_coordinate(sw.config, v[i].node, v[i].slot);
  EXPECT_NEAR(total, 0.0125, 1e-12);
  EXPECT_GT(sw.material_scale, 1.0);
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
  // In a row-periodic flat layout the leg/leg pair of a stitch contact (the
  // leg of loop r below q0 and the leg of loop r+1 above q1) are translates
  // of each other, so that pair starts exactly unwrapped (ψ = 0) in
  // stockinette. The rest angle's sign is the stitch's (knit +, purl −), so
  // ψ = 0 is not ambiguous. Print the layout's angles for the record.
  for (const char* pattern : {"stockinette", "garter"}) {
    const Swatch sw = build_swatch(spec_for(pattern));
    double lo = 10, hi = -10;
    for (const StitchContact& sc : sw.topology.stitch_contacts) {
      if (sc.x4 < 0 || sc.x3 < 0) continue;
      const double psi = energies::wrapping_angle(
          node_position(sw.config, sc.q0), node_position(sw.config, sc.q1),
          node_position(sw.config, sc.x4), node_position(sw.config, sc.x3));
      EXPECT_TRUE(std::isfinite(psi));
      lo = std::min(lo, psi);
      hi = std::max(hi, psi);
    }
    std::printf("%s: layout wrapping angles (x4, x3 pairs) in [%.3f, %.3f] rad\n", pattern, lo, hi);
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
