// Smoothing yarn centrelines for pictures (reports/render.hpp): the
// Catmull–Rom spline passes through its points, the two yarns of every stitch
// contact are pulled 2R apart along the fabric normal, consistently between
// frames, and the pictures render.
#include "reports/render.hpp"

#include <gtest/gtest.h>

#include <map>

#include "reports/gnuplot.hpp"
#include "sim/errors.hpp"
#include "tests/reports/fixtures.hpp"

namespace knitcal {
namespace {

namespace fs = std::filesystem;

using testing::file_size;
using testing::TempDir;

TEST(Render, CatmullRomInterpolates) {
  const std::vector<Vec3> p = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(1, 1, 0), Vec3(3, 1, 1), Vec3(3, 1, 1)};
  const std::vector<Vec3> c = catmull_rom(p, 6);
  ASSERT_EQ(c.size(), 3u * 6 + 1);  // the repeated last point is dropped
  for (int k = 0; k < 4; ++k) EXPECT_LT((c[6 * k] - p[k]).norm(), 1e-12) << k;
  // Centripetal: no overshoot beyond the hull of a sharp corner's neighbours.
  for (const Vec3& q : c) {
    EXPECT_GT(q.x(), -0.05);
    EXPECT_LT(q.x(), 3.05);
  }
  EXPECT_EQ(catmull_rom({Vec3(1, 2, 3)}, 6).size(), 1u);
}

struct Loaded {
  ResultTopology topo;
  FrameState rest, last;
  double radius;
};

Loaded load(const std::string& path) {
  const ResultFile rf = ResultFile::open(path);
  return {rf.topology(), rf.rest(), rf.frame(rf.frame_count() - 1), rf.yarn_radius()};
}

TEST(Render, ContactYarnsPulledApartByTwoRadii) {
  TempDir tmp;
  testing::write_simulation(tmp / "h.h5", 4, 4, 4, 2);
  const Loaded d = load(tmp / "h.h5");
  const double R = d.radius;
  for (const auto* state : {&d.rest, &d.last}) {
    const auto off = contact_offsets(d.topo, d.rest.x, state->x, R);
    // Per node: the offsets its visits got, by slot.
    std::map<int, std::map<int, Vec3>> by_node;
    for (size_t p = 0; p < d.topo.pass_nodes.size(); ++p)
      for (size_t k = 0; k < d.topo.pass_nodes[p].size(); ++k)
        by_node[d.topo.pass_nodes[p][k]][d.topo.pass_slots[p][k]] = off[p][k];
    int two_pass = 0;
    for (const auto& [node, slots] : by_node) {
      if (slots.size() == 1) {
        EXPECT_EQ(slots.begin()->second.norm(), 0.0) << "single-pass node " << node;
        continue;
      }
      ++two_pass;
      const Vec3 u = slots.at(0), v = slots.at(1);
      EXPECT_NEAR(u.norm(), R, 1e-12 * R);
      EXPECT_LT((u + v).norm(), 1e-12 * R) << "node " << node;  // opposite offsets
    }
    EXPECT_EQ(two_pass, 48);
  }
  // At rest the fabric is flat in x–y: offsets along z, the same contact
  // keeps its front yarn in every frame.
  const auto o0 = contact_offsets(d.topo, d.rest.x, d.rest.x, R);
  const auto o1 = contact_offsets(d.topo, d.rest.x, d.last.x, R);
  for (size_t p = 0; p < o0.size(); ++p)
    for (size_t k = 0; k < o0[p].size(); ++k) {
      if (o0[p][k].norm() == 0) continue;
      EXPECT_NEAR(std::abs(o0[p][k].z()), R, 1e-9 * R);
      EXPECT_GT(o0[p][k].dot(o1[p][k]), 0) << "pass " << p << " visit " << k << " changed sides";
    }
  // The smoothed yarns go through the offset nodes: 2R apart at each contact.
  const Centrelines lines = smooth_centrelines(d.topo, d.rest.x, d.rest.x, R);
  ASSERT_EQ(lines.size(), d.topo.pass_nodes.size());
  for (size_t p = 0; p < lines.size(); ++p)
    EXPECT_EQ(lines[p].size(), 6 * (d.topo.pass_nodes[p].size() - 1) + 1);
  const auto& c = d.topo.stitch_contacts.front();
  const int q0 = c[0], pu = c[2], pv = c[3];
  auto sample_at = [&](int pass, int node) {
    const auto& nodes = d.topo.pass_nodes[pass];
    const size_t k = std::find(nodes.begin(), nodes.end(), node) - nodes.begin();
    return lines[pass][6 * k];
  };
  EXPECT_NEAR((sample_at(pu, q0) - sample_at(pv, q0)).norm(), 2 * R, 1e-9 * R);
}

TEST(Render, PicturesRender) {
  TempDir tmp;
  testing::write_simulation(tmp / "h.h5", 3, 3, 2, 2);
  const Loaded d = load(tmp / "h.h5");
  const Centrelines lines = smooth_centrelines(d.topo, d.rest.x, d.last.x, d.radius);
  SwatchPicture pic;
  pic.title = "3 x 3 garter";
  pic.width = 600;
  pic.height = 500;
  render_swatch_xy(lines, d.radius, tmp / "xy.png", pic);
  render_swatch_3d(lines, d.radius, tmp / "3d.png", pic);
  EXPECT_GT(file_size(tmp / "xy.png"), kMinFigureBytes);
  EXPECT_GT(file_size(tmp / "3d.png"), kMinFigureBytes);
  Centrelines bad = lines;
  bad[0][0].x() = std::nan("");
  EXPECT_THROW(render_swatch_xy(bad, d.radius, tmp / "bad.png", pic), InputError);
  EXPECT_FALSE(fs::exists(tmp.path / "bad.png"));
}

}  // namespace
}  // namespace knitcal
