// `knitcal report` (reports/report.hpp): every kind of figure renders from a
// small run — a real short hang simulation and synthetic protocol and fit
// files — each PNG exists, is larger than 2 KB and gnuplot printed nothing;
// report.md links every figure; bad input and an unwritable or failing
// output leave nothing half-written. Set KNITCAL_KEEP_REPORTS=DIR to keep
// the reports for a look.
#include "reports/report.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <iterator>

#include "reports/gnuplot.hpp"
#include "sim/errors.hpp"
#include "tests/reports/fixtures.hpp"

namespace knitcal {
namespace {

namespace fs = std::filesystem;

using testing::file_size;
using testing::listing;
using testing::TempDir;

std::string read(const std::string& path) {
  std::ifstream in(path);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// Every figure the summary lists exists, is > 2 KB and is linked from report.md.
void expect_figures(const ReportSummary& s, const std::vector<std::string>& expected) {
  ASSERT_FALSE(s.files.empty());
  EXPECT_EQ(s.files.back(), "report.md");
  const std::string md = read(s.dir + "/report.md");
  for (const std::string& f : s.files) {
    if (f == "report.md") continue;
    const long long bytes = file_size(s.dir + "/" + f);
    std::printf("  %-28s %8lld bytes\n", f.c_str(), bytes);
    EXPECT_GT(bytes, kMinFigureBytes) << f;
    EXPECT_NE(md.find("](" + f + ")"), std::string::npos) << f << " not linked from report.md";
  }
  for (const std::string& e : expected)
    EXPECT_NE(std::find(s.files.begin(), s.files.end(), e), s.files.end()) << e << " missing";
  // No staging folder or gnuplot temporaries left behind.
  for (const std::string& name : listing(s.dir)) EXPECT_EQ(name.find(".tmp"), std::string::npos) << name;
  for (const std::string& name : listing(fs::path(s.dir).parent_path()))
    EXPECT_EQ(name.find(".tmp-"), std::string::npos) << name;
}

// The swatch pictures take most of the time: the simulate test draws all
// four, the tensile one the two x–y views, the others none.
ReportOptions quick(bool swatch = false) {
  ReportOptions o;
  o.swatch = swatch;
  o.view_3d = false;
  return o;
}

TEST(Report, SimulationEnergyAndSwatchPictures) {
  TempDir tmp;
  testing::write_simulation(tmp / "hang.h5");
  ReportOptions o;
  o.view_3d = true;
  const ReportSummary s = write_report(tmp / "hang.h5", tmp / "hang_report/", o);
  EXPECT_EQ(s.kind, ResultKind::Simulate);
  expect_figures(s, {"energy.png", "swatch_rest.png", "swatch_deformed.png", "swatch_rest_3d.png",
                     "swatch_deformed_3d.png"});
  const std::string md = read(s.dir + "/report.md");
  EXPECT_NE(md.find("## Energy"), std::string::npos);
  EXPECT_NE(md.find("| stretch |"), std::string::npos);
  EXPECT_NE(md.find("## Solver"), std::string::npos);
  EXPECT_NE(md.find("Largest deformation (last frame): frame 2, t = 0.004 s"), std::string::npos) << md;
  testing::keep(s.dir, "simulate");
}

TEST(Report, TensileCurveAndKesTable) {
  TempDir tmp;
  testing::write_protocol(tmp / "t.h5", testing::SyntheticProtocol::Tensile);
  const ReportSummary s = write_report(tmp / "t.h5", tmp / "out", quick(true));
  EXPECT_EQ(s.kind, ResultKind::Protocol);
  expect_figures(s, {"curve.png", "swatch_rest.png", "swatch_deformed.png"});
  const std::string md = read(s.dir + "/report.md");
  EXPECT_NE(md.find("## KES figures"), std::string::npos);
  EXPECT_NE(md.find("| EMT | 0.4 | 1 | 40 | % |"), std::string::npos) << md;
  EXPECT_NE(md.find("| WT | 4.2 | N/m | 4.28 | gf·cm/cm² |"), std::string::npos) << md;
  EXPECT_NE(md.find("no unloading branch"), std::string::npos);  // RT's note
  EXPECT_NE(md.find("31 loading, 30 unloading"), std::string::npos) << md;
  EXPECT_NE(md.find("### Largest deformation: frame 1 \"extreme\""), std::string::npos) << md;
  testing::keep(s.dir, "tensile");
}

TEST(Report, RibRegimesMarked) {
  TempDir tmp;
  testing::write_protocol(tmp / "rib.h5", testing::SyntheticProtocol::RibTensile);
  const ReportSummary s = write_report(tmp / "rib.h5", tmp / "out", quick());
  expect_figures(s, {"curve.png"});
  const std::string md = read(s.dir + "/report.md");
  EXPECT_NE(md.find("### Regimes"), std::string::npos);
  EXPECT_NE(md.find("| 2 | 0.3 | 0.6 | 40 |"), std::string::npos) << md;
  // Each piece is named by the term that takes the most energy over it.
  EXPECT_NE(md.find("| 1 | 0 | 0.3 | 5 | wrapping +0.6, "), std::string::npos) << md;
  EXPECT_NE(md.find("| 2 | 0.3 | 0.6 | 40 | bending +0.9, "), std::string::npos) << md;
  EXPECT_NE(md.find("| 3 | 0.6 | 0.9 | 150 | stretch +1.5, "), std::string::npos) << md;
  EXPECT_NE(md.find("energy taken by term (µJ)"), std::string::npos) << md;
  for (const char* dominant : {"| wrapping |\n", "| bending |\n", "| stretch |\n"})
    EXPECT_NE(md.find(dominant), std::string::npos) << dominant << md;
  testing::keep(s.dir, "rib");
}

TEST(Report, ShearCycle) {
  TempDir tmp;
  testing::write_protocol(tmp / "g.h5", testing::SyntheticProtocol::Shear);
  const ReportSummary s = write_report(tmp / "g.h5", tmp / "out", quick());
  expect_figures(s, {"curve.png"});
  const std::string md = read(s.dir + "/report.md");
  EXPECT_NE(md.find("| 2HG5 |"), std::string::npos);
  EXPECT_NE(md.find("| pre-tension held | within 0.25 N/m; 12 corrections; 1 load step outside the tolerance |"),
            std::string::npos)
      << md;
  testing::keep(s.dir, "shear");
}

TEST(Report, ReleaseStrainAgainstTime) {
  TempDir tmp;
  testing::write_protocol(tmp / "r.h5", testing::SyntheticProtocol::Release);
  const ReportSummary s = write_report(tmp / "r.h5", tmp / "out", quick());
  expect_figures(s, {"curve.png", "release.png", "solves.png"});
  EXPECT_EQ(s.files.size(), 4u);  // no swatch pictures asked for
  const std::string md = read(s.dir + "/report.md");
  EXPECT_NE(md.find("| residual strain at release | 0.15 |"), std::string::npos) << md;
  EXPECT_NE(md.find("| mean sliding | 0.17 mm of yarn |"), std::string::npos) << md;
  // The solves table counts the run's own solves, not the restored ones
  // (whose 40 iterations, 6 halvings and 0.5 s an earlier run spent).
  EXPECT_NE(md.find("| solves | 5 (2 static, 3 time steps) |"), std::string::npos) << md;
  EXPECT_NE(md.find("| Newton iterations | 41 (max 25 in one solve, solve 6, before the sample at x = 0.02667) |"),
            std::string::npos) << md;
  EXPECT_NE(md.find("| line-search halvings | 11 |"), std::string::npos) << md;
  EXPECT_NE(md.find("| solves not converged (retried smaller) | 1 |"), std::string::npos) << md;
  EXPECT_NE(md.find("| solves restored from an earlier run (in no other row) | 2 |"), std::string::npos)
      << md;
  EXPECT_NE(md.find("| solver wall time | 0.41 s |"), std::string::npos) << md;
  testing::keep(s.dir, "release");
}

TEST(Report, FitTargetsParametersCorrelationCost) {
  TempDir tmp;
  testing::write_fit(tmp / "fit.h5");
  const ReportSummary s = write_report(tmp / "fit.h5", tmp / "out", quick());
  EXPECT_EQ(s.kind, ResultKind::Fit);
  expect_figures(s, {"correlation.png", "cost.png", "target_tensile_wale.png",
                     "target_tensile_course.png"});
  const std::string md = read(s.dir + "/report.md");
  EXPECT_NE(md.find("| k_w | N | 0.012 | 0.004 | 0.33 |"), std::string::npos) << md;
  EXPECT_NE(md.find("| mu | 1 | 0.31 | 0.2 | 0.65 | 0.3 | 0 | 2 | **no** | central |"), std::string::npos) << md;
  EXPECT_NE(md.find("| yes | analytic+central (**unreliable**: rough central differences) |"), std::string::npos) << md;
  EXPECT_NE(md.find("| converged | yes |"), std::string::npos) << md;
  EXPECT_NE(md.find("| simulations | 96 |"), std::string::npos) << md;
  EXPECT_NE(md.find("| k_b | 1 | 0.85 | -0.2 |"), std::string::npos) << md;  // correlation row
  EXPECT_NE(md.find("| tensile_wale | 16 | 0.12 | 0.031 |"), std::string::npos) << md;
  // The failed evaluation's "cost" (the largest double) stays off the plot.
  EXPECT_NE(md.find("1 rejected steps whose evaluation failed are not plotted"), std::string::npos) << md;
  testing::keep(s.dir, "fit");
}

TEST(Report, ExistingFolderKeepsOtherFiles) {
  TempDir tmp;
  testing::write_fit(tmp / "fit.h5");
  fs::create_directories(tmp.path / "out");
  { std::ofstream(tmp / "out/notes.txt") << "mine\n"; }
  const ReportSummary s = write_report(tmp / "fit.h5", tmp / "out", quick());
  EXPECT_EQ(read(tmp / "out/notes.txt"), "mine\n");
  EXPECT_GT(file_size(tmp / "out/report.md"), 0);
  expect_figures(s, {"cost.png"});
}

TEST(Report, NotAKnitcalFile) {
  TempDir tmp;
  { std::ofstream(tmp / "plain.h5") << "not hdf5 at all\n"; }
  {
    h5::File f = h5::File::create(tmp / "other.h5");
    f.attr("/", "format", std::string("netcdf"));
    f.commit();
  }
  for (const char* name : {"plain.h5", "other.h5"}) {
    try {
      write_report(tmp / name, tmp / "out");
      FAIL() << name << " accepted";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("not a knitcal result"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
    }
  }
  EXPECT_THROW(write_report(tmp / "missing.h5", tmp / "out"), InputError);
  EXPECT_FALSE(fs::exists(tmp.path / "out"));
  EXPECT_EQ(listing(tmp.path), (std::vector<std::string>{"other.h5", "plain.h5"}));
}

// A /solves group whose datasets differ in length is refused, naming the
// file, and leaves no output.
TEST(Report, MalformedSolvesAreAnError) {
  TempDir tmp;
  testing::write_protocol(tmp / "r.h5", testing::SyntheticProtocol::Release, /*short_solves=*/true);
  try {
    write_report(tmp / "r.h5", tmp / "out", quick());
    FAIL() << "a /solves group of unequal lengths accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("r.h5: the /solves datasets differ in length"), std::string::npos)
        << e.what();
  }
  EXPECT_FALSE(fs::exists(tmp.path / "out"));
}

TEST(Report, FrameOutOfRange) {
  TempDir tmp;
  testing::write_protocol(tmp / "t.h5", testing::SyntheticProtocol::Tensile);
  ReportOptions o = quick();
  o.frame = 3;
  try {
    write_report(tmp / "t.h5", tmp / "out", o);
    FAIL() << "frame 3 of 3 accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("frame 3 out of range (3 frames, 0..2)"), std::string::npos)
        << e.what();
  }
  EXPECT_FALSE(fs::exists(tmp.path / "out"));
  o.frame = 2;  // the "end" frame instead of "extreme"
  o.swatch = true;
  const ReportSummary s = write_report(tmp / "t.h5", tmp / "out", o);
  EXPECT_NE(read(s.dir + "/report.md").find("### Selected frame: frame 2 \"end\""), std::string::npos);
}

TEST(Report, UnwritableOutputLeavesNothing) {
  TempDir tmp;
  testing::write_fit(tmp / "fit.h5");
  { std::ofstream(tmp / "afile") << "x\n"; }
  // A folder below a regular file cannot be created (even as root).
  try {
    write_report(tmp / "fit.h5", tmp / "afile/sub/out", quick());
    FAIL() << "an output below a file accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("cannot create the output folder"), std::string::npos) << e.what();
  }
  // The output itself is a file.
  EXPECT_THROW(write_report(tmp / "fit.h5", tmp / "afile", quick()), InputError);
  EXPECT_EQ(read(tmp / "afile"), "x\n");
  EXPECT_EQ(listing(tmp.path), (std::vector<std::string>{"afile", "fit.h5"}));
}

// gnuplot failing halfway (here: on the first figure) leaves no report
// folder, no staging folder and no figure.
TEST(Report, GnuplotFailureLeavesNothing) {
  TempDir tmp;
  testing::write_protocol(tmp / "t.h5", testing::SyntheticProtocol::Tensile);
  const std::string fake = tmp / "fake-gnuplot";
  {
    std::ofstream s(fake);
    s << "#!/bin/sh\necho 'line 3: simulated failure' >&2\nexit 1\n";
  }
  fs::permissions(fake, fs::perms::owner_all);
  ::setenv("KNITCAL_GNUPLOT", fake.c_str(), 1);
  try {
    write_report(tmp / "t.h5", tmp / "out", quick());
    ::unsetenv("KNITCAL_GNUPLOT");
    FAIL() << "a failing gnuplot accepted";
  } catch (const GnuplotError& e) {
    ::unsetenv("KNITCAL_GNUPLOT");
    EXPECT_NE(std::string(e.what()).find("simulated failure"), std::string::npos) << e.what();
  }
  EXPECT_EQ(listing(tmp.path), (std::vector<std::string>{"fake-gnuplot", "t.h5"}));
  // Into an existing folder: nothing added to it either.
  fs::create_directories(tmp.path / "existing");
  ::setenv("KNITCAL_GNUPLOT", fake.c_str(), 1);
  EXPECT_THROW(write_report(tmp / "t.h5", tmp / "existing", quick()), GnuplotError);
  ::unsetenv("KNITCAL_GNUPLOT");
  EXPECT_TRUE(listing(tmp.path / "existing").empty());
}

TEST(Report, MissingGnuplotIsClear) {
  TempDir tmp;
  testing::write_fit(tmp / "fit.h5");
  ::setenv("KNITCAL_GNUPLOT", "/nonexistent/gnuplot", 1);
  try {
    write_report(tmp / "fit.h5", tmp / "out", quick());
    ::unsetenv("KNITCAL_GNUPLOT");
    FAIL();
  } catch (const GnuplotError& e) {
    ::unsetenv("KNITCAL_GNUPLOT");
    EXPECT_NE(std::string(e.what()).find("gnuplot not found"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(tmp.path / "out"));
}

TEST(Report, ColumnLabels) {
  EXPECT_EQ(column_label("force_N_per_m"), "force per width (N/m)");
  EXPECT_EQ(column_label("shear_angle_deg"), "shear angle (deg)");
  EXPECT_EQ(column_label("deflection_m"), "deflection (m)");
  EXPECT_EQ(column_label("something_else"), "something_else");
}

}  // namespace
}  // namespace knitcal
