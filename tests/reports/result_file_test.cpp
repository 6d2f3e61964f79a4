// Reading result files (reports/result_file.hpp): kinds, topology polylines,
// frames, curve, KES, regimes, release and fit groups; files that are not
// knitcal results and frames out of range are named in the error.
#include "reports/result_file.hpp"

#include <gtest/gtest.h>

#include <fstream>

#include "sim/errors.hpp"
#include "tests/reports/fixtures.hpp"

namespace knitcal {
namespace {

namespace fs = std::filesystem;

using testing::TempDir;

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(ResultFile, SimulationFramesAndTopology) {
  TempDir tmp;
  testing::write_simulation(tmp / "h.h5", 4, 4, 4, 2);
  const ResultFile rf = ResultFile::open(tmp / "h.h5");
  EXPECT_EQ(rf.kind(), ResultKind::Simulate);
  ASSERT_EQ(rf.frame_count(), 3);
  EXPECT_DOUBLE_EQ(rf.frames()[2].time, 0.004);
  EXPECT_EQ(rf.rest_frame(), 0);
  EXPECT_EQ(rf.extreme_frame(), 2);
  const ResultTopology t = rf.topology();
  EXPECT_EQ(t.courses, 4);
  EXPECT_EQ(t.wales, 4);
  EXPECT_EQ(t.pass_nodes.size(), 4u);       // one pass per course
  EXPECT_EQ(t.num_nodes(), 64);             // 4 nodes per loop
  EXPECT_EQ(t.stitch_contacts.size(), 24u); // README: garter 4 × 4
  size_t visits = 0;
  for (const auto& p : t.pass_nodes) visits += p.size();
  EXPECT_EQ(visits, 64u + 48u);             // two-pass nodes are visited twice
  EXPECT_DOUBLE_EQ(rf.yarn_radius(), 0.75e-3);
  const FrameState f = rf.frame(2);
  EXPECT_EQ(f.x.size(), 64u);
  const auto e = rf.energy();
  ASSERT_TRUE(e);
  EXPECT_EQ(e->time.size(), 3u);
  EXPECT_EQ(e->columns.back(), "kinetic");
  EXPECT_FALSE(rf.curve());
  EXPECT_FALSE(rf.fit());
}

TEST(ResultFile, ProtocolGroups) {
  TempDir tmp;
  testing::write_protocol(tmp / "rib.h5", testing::SyntheticProtocol::RibTensile);
  const ResultFile rf = ResultFile::open(tmp / "rib.h5");
  EXPECT_EQ(rf.kind(), ResultKind::Protocol);
  EXPECT_EQ(rf.root_string("protocol"), "tensile");
  EXPECT_EQ(rf.frames()[1].label, "extreme");
  EXPECT_DOUBLE_EQ(rf.frames()[1].x, 0.9);
  EXPECT_EQ(rf.extreme_frame(), 1);
  const auto c = rf.curve();
  ASSERT_TRUE(c);
  EXPECT_EQ(c->x.size(), 61u);
  EXPECT_EQ(c->x_name, "strain");
  EXPECT_EQ(c->branch.back(), 1);
  // The per-sample term energies, in the reader's term order, aligned with x.
  ASSERT_EQ(c->energies.size(), 3u);
  EXPECT_EQ(c->energies[0].first, "stretch");
  EXPECT_EQ(c->energies[1].first, "bending");
  EXPECT_EQ(c->energies[2].first, "wrapping");
  EXPECT_EQ(c->energies[2].second.size(), 61u);
  EXPECT_NEAR(c->energies[0].second[30], 1.5e-6, 1e-15);  // stretch at e = 0.9
  const auto kes = rf.kes();
  ASSERT_EQ(kes.size(), 4u);
  EXPECT_EQ(kes[0].name, "EMT");
  EXPECT_DOUBLE_EQ(kes[0].kes, 90);
  EXPECT_EQ(kes[2].kes_units, "gf·cm/cm²");
  EXPECT_TRUE(std::isnan(kes[3].si));
  EXPECT_EQ(kes[3].note, "no unloading branch");
  const auto r = rf.regimes();
  ASSERT_TRUE(r);
  EXPECT_EQ(r->slopes[2], 150);
  EXPECT_EQ(r->intercepts.size(), 3u);
  EXPECT_FALSE(rf.release());
}

TEST(ResultFile, ReleaseAndFit) {
  TempDir tmp;
  testing::write_protocol(tmp / "r.h5", testing::SyntheticProtocol::Release);
  const auto rel = ResultFile::open(tmp / "r.h5").release();
  ASSERT_TRUE(rel);
  EXPECT_EQ(rel->time_s.size(), 51u);
  EXPECT_DOUBLE_EQ(rel->mean_sliding_m, 1.7e-4);

  testing::write_fit(tmp / "fit.h5");
  const ResultFile rf = ResultFile::open(tmp / "fit.h5");
  EXPECT_EQ(rf.kind(), ResultKind::Fit);
  EXPECT_FALSE(rf.has_model());
  EXPECT_EQ(rf.frame_count(), 0);
  const auto fit = rf.fit();
  ASSERT_TRUE(fit);
  EXPECT_EQ(fit->names, (std::vector<std::string>{"k_b", "k_w", "mu"}));
  EXPECT_EQ(fit->correlation.size(), 9u);
  EXPECT_EQ(fit->determined, (std::vector<int>{1, 1, 0}));
  EXPECT_EQ(fit->cost.size(), 12u);
  EXPECT_EQ(fit->iteration[11], 11.0);  // int32 in the file
  EXPECT_EQ(fit->units[0], "N·m²");
  EXPECT_EQ(fit->converged, true);
  ASSERT_EQ(fit->targets.size(), 2u);
  EXPECT_EQ(fit->targets[0].name, "tensile_course");  // name order
  EXPECT_DOUBLE_EQ(fit->targets[1].relative_rms, 0.031);
}

// A fit file written by a stage that leaves out what it does not have.
TEST(ResultFile, SparseFitIsReadDefensively) {
  TempDir tmp;
  {
    h5::File f = h5::File::create(tmp / "sparse.h5");
    f.attr("/", "format", std::string("knitcal"));
    f.attr("/", "kind", std::string("fit"));
    f.create_group("/fit");
    f.write("/fit/value", std::vector<double>{1, 2}, {2});
    f.write("/fit/std", std::vector<double>{0.1}, {1});  // wrong length: dropped
    f.commit();
  }
  const auto fit = ResultFile::open(tmp / "sparse.h5").fit();
  ASSERT_TRUE(fit);
  EXPECT_EQ(fit->names, (std::vector<std::string>{"p0", "p1"}));
  EXPECT_TRUE(fit->std.empty());
  EXPECT_TRUE(fit->correlation.empty());
  EXPECT_TRUE(fit->targets.empty());
}

TEST(ResultFile, SwatchFileHasOneState) {
  TempDir tmp;
  {
    const Model m = testing::small_model(3, 3);
    h5::File f = h5::File::create(tmp / "s.h5");
    write_model(f, m, m.swatch.config, effective_config_toml(m));
    f.attr("/", "command", std::string("swatch"));
    f.commit();
  }
  const ResultFile rf = ResultFile::open(tmp / "s.h5");
  EXPECT_EQ(rf.kind(), ResultKind::Swatch);
  ASSERT_EQ(rf.frame_count(), 1);
  EXPECT_EQ(rf.frames()[0].group, "/state");
}

TEST(ResultFile, NotAKnitcalResult) {
  TempDir tmp;
  { std::ofstream(tmp / "text.h5") << "hello\n"; }
  EXPECT_NE(error_of([&] { ResultFile::open(tmp / "text.h5"); })
                .find(tmp / "text.h5" + ": not a knitcal result (not an HDF5 file)"),
            std::string::npos);
  {
    h5::File f = h5::File::create(tmp / "bare.h5");
    f.create_group("/data");
    f.commit();
  }
  const std::string m = error_of([&] { ResultFile::open(tmp / "bare.h5"); });
  EXPECT_NE(m.find("bare.h5: not a knitcal result (root attribute format = absent"), std::string::npos) << m;
  // format = knitcal but none of a result's groups, as in a fit checkpoint.
  {
    h5::File f = h5::File::create(tmp / "checkpoint.h5");
    f.attr("/", "format", std::string("knitcal"));
    f.create_group("/history");
    f.commit();
  }
  const std::string c = error_of([&] { ResultFile::open(tmp / "checkpoint.h5"); });
  EXPECT_NE(c.find("checkpoint.h5: not a knitcal result (it has no /topology"), std::string::npos) << c;
  EXPECT_NE(error_of([&] { ResultFile::open(tmp / "none.h5"); }).find("no such file"), std::string::npos);
  EXPECT_NE(error_of([&] { ResultFile::open(tmp.path.string()); }).find("not a knitcal result"),
            std::string::npos);
}

TEST(ResultFile, FrameOutOfRangeNamesFrameAndCount) {
  TempDir tmp;
  testing::write_simulation(tmp / "h.h5", 3, 3, 2, 1);
  const ResultFile rf = ResultFile::open(tmp / "h.h5");
  const std::string m = error_of([&] { rf.frame(7); });
  EXPECT_NE(m.find("frame 7 out of range (3 frames, 0..2)"), std::string::npos) << m;
  EXPECT_NE(error_of([&] { rf.frame(-1); }).find("frame -1 out of range"), std::string::npos);
}

TEST(ResultFile, SplitList) {
  EXPECT_EQ(split_list(" a, b,,c "), (std::vector<std::string>{"a", "b", "c"}));
  EXPECT_TRUE(split_list("").empty());
}

}  // namespace
}  // namespace knitcal
