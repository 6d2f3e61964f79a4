// Running gnuplot (reports/gnuplot.hpp): a figure renders to a PNG > 2 KB;
// a gnuplot error or warning fails with gnuplot's own message and leaves no
// PNG and no temporary folder; a blank figure is rejected; a missing
// executable is named.
#include "reports/gnuplot.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "tests/reports/fixtures.hpp"

namespace knitcal {
namespace {

namespace fs = std::filesystem;

using testing::file_size;
using testing::listing;
using testing::TempDir;

std::string message_of(const GnuplotFigure& fig) {
  try {
    fig.run();
  } catch (const GnuplotError& e) {
    return e.what();
  }
  return "";
}

TEST(Gnuplot, RendersAFigureWithInlineData) {
  TempDir tmp;
  GnuplotFigure fig(tmp / "sine.png", 640, 400);
  std::ostringstream d;
  for (int i = 0; i <= 50; ++i) d << i * 0.1 << " " << std::sin(i * 0.1) << "\n";
  const std::string file = fig.data("sine.dat", d.str());
  fig.script() << "set title 'sine'\nset xrange [0:5]\nset yrange [-1.1:1.1]\n"
               << "plot " << file << " using 1:2 with linespoints title 'sin'\n";
  ASSERT_NO_THROW(fig.run());
  EXPECT_GT(file_size(tmp / "sine.png"), kMinFigureBytes);
  EXPECT_EQ(listing(tmp.path), std::vector<std::string>{"sine.png"});  // no temporaries
}

TEST(Gnuplot, ErrorCarriesGnuplotsMessage) {
  TempDir tmp;
  GnuplotFigure fig(tmp / "bad.png");
  fig.script() << "set xrange [0:1]\nplot undefined_function_xyz(x)\n";
  const std::string m = message_of(fig);
  EXPECT_NE(m.find("undefined_function_xyz"), std::string::npos) << m;
  EXPECT_NE(m.find("bad.png"), std::string::npos) << m;
  EXPECT_TRUE(listing(tmp.path).empty());
}

TEST(Gnuplot, WarningFailsTheFigure) {
  TempDir tmp;
  GnuplotFigure fig(tmp / "warn.png");
  // A constant series autoscales to an empty y range: gnuplot warns.
  fig.script() << "plot '-' using 1:2 with lines\n0 1\n1 1\ne\n";
  const std::string m = message_of(fig);
  EXPECT_NE(m.find("arning"), std::string::npos) << m;
  EXPECT_NE(m.find("empty y range"), std::string::npos) << m;
  EXPECT_TRUE(listing(tmp.path).empty());
}

TEST(Gnuplot, BlankFigureRejected) {
  TempDir tmp;
  GnuplotFigure fig(tmp / "blank.png", 60, 40);
  fig.script() << "unset border\nunset tics\nunset key\nset xrange [0:1]\nset yrange [0:1]\n"
               << "plot -1 notitle\n";
  const std::string m = message_of(fig);
  EXPECT_NE(m.find("empty figure"), std::string::npos) << m;
  EXPECT_TRUE(listing(tmp.path).empty());
}

TEST(Gnuplot, MissingExecutableIsNamed) {
  TempDir tmp;
  ::setenv("KNITCAL_GNUPLOT", "/nonexistent/bin/gnuplot", 1);
  GnuplotFigure fig(tmp / "x.png");
  fig.script() << "plot x\n";
  const std::string m = message_of(fig);
  ::unsetenv("KNITCAL_GNUPLOT");
  EXPECT_NE(m.find("gnuplot not found"), std::string::npos) << m;
  // Nothing on PATH either.
  const std::string path = std::getenv("PATH") ? std::getenv("PATH") : "";
  ::setenv("PATH", tmp.path.c_str(), 1);
  const std::string m2 = message_of(fig);
  ::setenv("PATH", path.c_str(), 1);
  EXPECT_NE(m2.find("gnuplot not found on PATH"), std::string::npos) << m2;
}

TEST(Gnuplot, RangesNeverEmpty) {
  EXPECT_EQ(gp_range(0, 1, 0), "[0:1]");
  EXPECT_EQ(gp_range(2, 2, 0.05), "[1.8:2.2]");
  EXPECT_EQ(gp_range(0, 0), "[-1:1]");
  EXPECT_EQ(gp_range(NAN, NAN), "[-0.05:1.05]");
  EXPECT_EQ(gp_quote("it's"), "'it''s'");
}

}  // namespace
}  // namespace knitcal
