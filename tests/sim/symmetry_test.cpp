// The model has the mirror symmetry of a knit: a plain knit stitch is its
// own mirror image across the wale axis once its course is traversed the
// other way, and which way a course is traversed carries no energy.
// Mirroring a swatch across its wale axis (x → 2x₀ − x, column c →
// wales−1−c, head role k → 3−k, every pass traversed the other way:
// s → S − s) maps the swatch onto itself, so it must map every configuration
// to one with the same energy in every term and a mirrored gradient. A
// relaxed garter that twists (README, open findings) is therefore a broken
// symmetry, not a handedness built into the terms.
#include <gtest/gtest.h>

#include <cstdio>
#include <random>

#include "sim/assembler.hpp"
#include "sim/configuration.hpp"
#include "sim/presets.hpp"

namespace knitcal {
namespace {

struct Mirror {
  std::vector<int> node;    // image node of each node
  std::vector<double> arc;  // S of each pass: s ↦ S − s
  double x0 = 0;            // mirror plane x = x0
};

Mirror mirror_of(const Model& m) {
  const Topology& t = m.topology();
  Mirror mr;
  mr.node.assign(t.nodes.size(), -1);
  for (const Loop& loop : t.loops) {
    const Loop& image = t.loops[t.loop_index(loop.course, t.wales - 1 - loop.wale)];
    for (int k = 0; k < 4; ++k) mr.node[loop.head[k]] = image.head[3 - k];
  }
  for (const YarnPass& pass : t.passes) {
    const Visit& first = pass.visits.front();
    const Visit& last = pass.visits.back();
    mr.arc.push_back(arc_coordinate(m.swatch.config, first.node, first.slot) +
                     arc_coordinate(m.swatch.config, last.node, last.slot));
  }
  for (size_t n = 0; n < t.nodes.size(); ++n) mr.x0 += node_position(m.swatch.config, n).x() / t.nodes.size();
  return mr;
}

// The image of a configuration (affine = true) or of a vector of changes or
// forces (affine = false: no offsets).
Eigen::VectorXd apply(const Model& m, const Mirror& mr, const Eigen::VectorXd& c, bool affine) {
  const Topology& t = m.topology();
  Eigen::VectorXd out = c;
  for (size_t n = 0; n < t.nodes.size(); ++n) {
    const int image = mr.node[n];
    Vec3 x = c.segment<3>(x_index(n));
    x.x() = (affine ? 2 * mr.x0 : 0.0) - x.x();
    out.segment<3>(x_index(image)) = x;
    for (int slot = 0; slot < 2; ++slot) {
      const int pass = t.nodes[n].pass[slot];
      if (pass < 0) continue;
      out[arc_index(image, slot)] = (affine ? mr.arc[pass] : 0.0) - c[arc_index(n, slot)];
    }
  }
  return out;
}

TEST(Symmetry, MirroringAcrossTheWaleAxisKeepsEveryTermsEnergy) {
  struct Case {
    const char* pattern;
    int courses, wales;
  };
  // Sizes whose pattern is itself mirror-symmetric (2×2 rib: K K P P K K).
  for (const Case& cs : {Case{"stockinette", 4, 5}, Case{"garter", 5, 4}, Case{"rib2x2", 4, 6}}) {
    Model m = build_model(build_swatch(preset_swatch("sweater", cs.pattern, cs.courses, cs.wales)),
                          preset("sweater").material, Effects::all());
    const Topology& t = m.topology();
    for (int r = 0; r < t.courses; ++r)
      for (int c = 0; c < t.wales; ++c)
        ASSERT_EQ(t.pattern.stitch(r, c), t.pattern.stitch(r, t.wales - 1 - c)) << cs.pattern;
    const Mirror mr = mirror_of(m);
    // The layout is its own image.
    const Eigen::VectorXd layout_image = apply(m, mr, m.swatch.config, true);
    const double layout_gap = (layout_image - m.swatch.config).cwiseAbs().maxCoeff();
    EXPECT_LT(layout_gap, 1e-12) << cs.pattern << ": the layout is not mirror-symmetric";

    Assembler a(m);
    std::mt19937_64 rng(3);
    std::normal_distribution<double> nd(0.0, 1.0);
    const double radius = m.swatch.spec.yarn_radius_m;
    // Compressed across the wales, and the yarn slid so that every second
    // pass segment is short of its contact distance (loop contact engages),
    // then perturbed.
    Eigen::VectorXd c = m.swatch.config;
    for (size_t n = 0; n < t.nodes.size(); ++n) c[x_index(n)] = mr.x0 + 0.5 * (c[x_index(n)] - mr.x0);
    for (const YarnPass& pass : t.passes)
      for (size_t i = 1; i + 1 < pass.visits.size(); i += 2) {
        const Visit& v = pass.visits[i];
        const Visit& before = pass.visits[i - 1];
        const double s0 = arc_coordinate(c, before.node, before.slot);
        c[arc_index(v.node, v.slot)] = s0 + 0.7 * (arc_coordinate(c, v.node, v.slot) - s0);
      }
    for (int i = 0; i < m.layout.full_size(); ++i)
      if (m.layout.is_dof(i)) c[i] += (i % kNodeStride < 3 ? 0.2 : 0.05) * radius * nd(rng);
    const Eigen::VectorXd image = apply(m, mr, c, true);
    const AssemblyResult e0 = a.assemble(c, Need::Value, nullptr);
    const AssemblyResult e1 = a.assemble(image, Need::Value, nullptr);
    std::printf("%s %d×%d: layout gap %.1e m; energy of a perturbed state %.12e J, of its mirror image %.12e J\n",
                cs.pattern, cs.courses, cs.wales, layout_gap, e0.energy, e1.energy);
    ASSERT_EQ(e0.term_energy.size(), e1.term_energy.size());
    for (size_t i = 0; i < e0.term_energy.size(); ++i) {
      const double v0 = e0.term_energy[i].second, v1 = e1.term_energy[i].second;
      if (v0 == 0) ADD_FAILURE() << cs.pattern << ": " << e0.term_energy[i].first << " is inactive";
      std::printf("  %-14s %.12e %.12e\n", e0.term_energy[i].first.c_str(), v0, v1);
      EXPECT_NEAR(v1, v0, 1e-10 * std::abs(v0) + 1e-20) << cs.pattern << " " << e0.term_energy[i].first;
    }
    // Forces mirror too: ∂V/∂q at the image is the image of ∂V/∂q.
    const Eigen::VectorXd g0 = a.full_gradient(c), g1 = a.full_gradient(image);
    const Eigen::VectorXd g0_image = apply(m, mr, g0, false);
    const double gap = (g1 - g0_image).cwiseAbs().maxCoeff(), scale = g0.cwiseAbs().maxCoeff();
    std::printf("  largest force mismatch %.2e of the largest force %.2e\n", gap, scale);
    EXPECT_LT(gap, 1e-9 * scale) << cs.pattern;
  }
}

}  // namespace
}  // namespace knitcal
