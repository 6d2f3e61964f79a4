// VTK PolyData export (reports/vtp.hpp): counts and arrays match the
// topology, the XML is well formed (python3's xml.dom.minidom when python3
// is there, tag balance always), displacement is x − x_rest, frame "last"
// and out-of-range frames, nothing half-written.
#include "reports/vtp.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <iterator>
#include <regex>
#include <sstream>

#include "reports/result_file.hpp"
#include "sim/errors.hpp"
#include "tests/reports/fixtures.hpp"

namespace knitcal {
namespace {

namespace fs = std::filesystem;

using testing::listing;
using testing::TempDir;

std::string read(const std::string& path) {
  std::ifstream in(path);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// The numbers of the DataArray named `name`.
std::vector<double> array(const std::string& xml, const std::string& name) {
  const std::string key = "Name=\"" + name + "\"";
  const size_t at = xml.find(key);
  if (at == std::string::npos) return {};
  const size_t open = xml.find('>', at) + 1, close = xml.find("</DataArray>", open);
  std::istringstream in(xml.substr(open, close - open));
  std::vector<double> v;
  double x;
  while (in >> x) v.push_back(x);
  return v;
}

long long attr(const std::string& xml, const std::string& name) {
  std::smatch m;
  if (!std::regex_search(xml, m, std::regex(name + "=\"([0-9]+)\""))) return -1;
  return std::stoll(m[1]);
}

// Every opening tag closed in order (the writer emits no comments inside
// tags and no CDATA); the XML declaration and comments are skipped.
bool balanced(const std::string& xml) {
  std::vector<std::string> stack;
  std::regex tag("<(/?)([A-Za-z]+)[^>]*?(/?)>");
  for (auto it = std::sregex_iterator(xml.begin(), xml.end(), tag); it != std::sregex_iterator(); ++it) {
    const auto& m = *it;
    if (m[3] == "/") continue;
    if (m[1] == "/") {
      if (stack.empty() || stack.back() != m[2]) return false;
      stack.pop_back();
    } else {
      stack.push_back(m[2]);
    }
  }
  return stack.empty();
}

TEST(Vtp, ExportMatchesTopologyAndIsWellFormed) {
  TempDir tmp;
  testing::write_simulation(tmp / "h.h5", 4, 4, 4, 2);
  const VtpSummary s = export_vtp(tmp / "h.h5", kLastFrame, tmp / "swatch.vtp");
  EXPECT_EQ(s.frame, 2);
  EXPECT_EQ(s.frames, 3);
  EXPECT_EQ(s.lines, 4);
  EXPECT_EQ(s.points, 112);  // 64 nodes, 48 of them on two passes
  const std::string xml = read(tmp / "swatch.vtp");
  EXPECT_TRUE(balanced(xml));
  EXPECT_EQ(attr(xml, "NumberOfPoints"), 112);
  EXPECT_EQ(attr(xml, "NumberOfLines"), 4);
  EXPECT_EQ(array(xml, "Points").size(), 3u * 112);
  EXPECT_EQ(array(xml, "radius").size(), 112u);
  EXPECT_EQ(array(xml, "arc_s").size(), 112u);
  EXPECT_EQ(array(xml, "node").size(), 112u);
  EXPECT_EQ(array(xml, "displacement").size(), 3u * 112);
  EXPECT_EQ(array(xml, "pass").size(), 4u);
  EXPECT_DOUBLE_EQ(array(xml, "radius")[0], 0.75e-3);
  EXPECT_DOUBLE_EQ(array(xml, "TimeValue").at(0), 0.004);
  const auto offsets = array(xml, "offsets");
  ASSERT_EQ(offsets.size(), 4u);
  EXPECT_EQ(offsets.back(), 112);
  const auto conn = array(xml, "connectivity");
  ASSERT_EQ(conn.size(), 112u);
  for (size_t i = 0; i < conn.size(); ++i) EXPECT_EQ(conn[i], static_cast<double>(i));

  // The arrays against the file: node order of pass 0, displacement, arc s.
  const ResultFile rf = ResultFile::open(tmp / "h.h5");
  const ResultTopology t = rf.topology();
  const FrameState f = rf.frame(2), rest = rf.rest();
  const auto nodes = array(xml, "node"), pts = array(xml, "Points"), disp = array(xml, "displacement"),
             arc = array(xml, "arc_s");
  double max_disp = 0;
  for (size_t k = 0; k < t.pass_nodes[0].size(); ++k) {
    const int n = t.pass_nodes[0][k];
    EXPECT_EQ(nodes[k], n);
    for (int d = 0; d < 3; ++d) {
      EXPECT_NEAR(pts[3 * k + d], f.x[n][d], 1e-12);
      EXPECT_NEAR(disp[3 * k + d], f.x[n][d] - rest.x[n][d], 1e-12);
      max_disp = std::max(max_disp, std::abs(disp[3 * k + d]));
    }
    EXPECT_NEAR(arc[k], f.s[n][t.pass_slots[0][k]], 1e-12);
  }
  EXPECT_GT(max_disp, 0);  // the swatch moved in 4 ms of hanging
  EXPECT_EQ(listing(tmp.path), (std::vector<std::string>{"h.h5", "swatch.vtp"}));  // no .tmp

  // An XML parser's opinion, where there is one.
  if (std::system("command -v python3 >/dev/null 2>&1") == 0) {
    const std::string cmd = "python3 -c \"import sys, xml.dom.minidom as m; d = m.parse(sys.argv[1]); "
                            "p = d.getElementsByTagName('Piece')[0]; "
                            "assert p.getAttribute('NumberOfPoints') == '112'; "
                            "assert len(d.getElementsByTagName('DataArray')) == 9\" " +
                            tmp / "swatch.vtp";
    EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
  }
}

TEST(Vtp, FrameZeroHasNoDisplacement) {
  TempDir tmp;
  testing::write_simulation(tmp / "h.h5", 3, 3, 2, 2);
  export_vtp(tmp / "h.h5", 0, tmp / "f0.vtp");
  for (double d : array(read(tmp / "f0.vtp"), "displacement")) EXPECT_EQ(d, 0.0);
}

TEST(Vtp, FrameOutOfRange) {
  TempDir tmp;
  testing::write_simulation(tmp / "h.h5", 3, 3, 2, 2);
  try {
    export_vtp(tmp / "h.h5", 5, tmp / "x.vtp");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("frame 5 out of range (2 frames, 0..1)"), std::string::npos)
        << e.what();
  }
  EXPECT_EQ(listing(tmp.path), std::vector<std::string>{"h.h5"});
}

TEST(Vtp, ErrorsLeaveNothing) {
  TempDir tmp;
  testing::write_fit(tmp / "fit.h5");
  EXPECT_THROW(export_vtp(tmp / "fit.h5", 0, tmp / "x.vtp"), InputError);  // no model
  testing::write_simulation(tmp / "h.h5", 3, 3, 2, 2);
  EXPECT_THROW(export_vtp(tmp / "h.h5", 0, tmp / "no/such/dir/x.vtp"), InputError);
  EXPECT_THROW(export_vtp(tmp / "h.h5", 0, tmp.path.string()), InputError);  // a folder
  { std::ofstream(tmp / "text.h5") << "x"; }
  EXPECT_THROW(export_vtp(tmp / "text.h5", 0, tmp / "x.vtp"), InputError);
  EXPECT_EQ(listing(tmp.path), (std::vector<std::string>{"fit.h5", "h.h5", "text.h5"}));
}

TEST(Vtp, ParseFrame) {
  EXPECT_EQ(parse_frame("last", "--frame"), kLastFrame);
  EXPECT_EQ(parse_frame("12", "--frame"), 12);
  EXPECT_THROW(parse_frame("-1", "--frame"), InputError);
  EXPECT_THROW(parse_frame("3x", "--frame"), InputError);
  EXPECT_THROW(parse_frame("", "--frame"), InputError);
}

}  // namespace
}  // namespace knitcal
