// `knitcal report` and `knitcal export` end to end: exit codes (0 done, 2
// bad input, 1 gnuplot missing or failing), messages on stderr, outputs only
// when complete. Runs the knitcal binary of this build; skipped when it has
// not been built (the test executables do not depend on it).
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <fstream>
#include <iterator>

#include "tests/reports/fixtures.hpp"

namespace knitcal {
namespace {

namespace fs = std::filesystem;

using testing::file_size;
using testing::listing;
using testing::TempDir;

const std::string kKnitcal = std::string(KNITCAL_BINARY_DIR) + "/apps/knitcal";

struct Outcome {
  int rc;
  std::string out, err;
};

Outcome run(const TempDir& tmp, const std::string& args, const std::string& env = "") {
  const std::string out = tmp / "stdout.txt", err = tmp / "stderr.txt";
  const std::string cmd = env + " '" + kKnitcal + "' " + args + " >'" + out + "' 2>'" + err + "'";
  const int status = std::system(cmd.c_str());
  auto slurp = [](const std::string& p) {
    std::ifstream in(p);
    return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  };
  Outcome r{WIFEXITED(status) ? WEXITSTATUS(status) : -1, slurp(out), slurp(err)};
  fs::remove(out);
  fs::remove(err);
  return r;
}

class Commands : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!fs::exists(kKnitcal)) GTEST_SKIP() << kKnitcal << " not built";
  }
};

TEST_F(Commands, ReportAndExport) {
  TempDir tmp;
  testing::write_simulation(tmp / "h.h5", 3, 3, 2, 1);
  Outcome r = run(tmp, "report '" + tmp / "h.h5" + "' -o '" + tmp / "rep/" + "' --no-3d");
  EXPECT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.out.find("report.md"), std::string::npos) << r.out;
  EXPECT_GT(file_size(tmp / "rep/report.md"), 0);
  EXPECT_GT(file_size(tmp / "rep/swatch_deformed.png"), 2048);
  EXPECT_GT(file_size(tmp / "rep/energy.png"), 2048);

  r = run(tmp, "export '" + tmp / "h.h5" + "' --frame last -o '" + tmp / "s.vtp" + "'");
  EXPECT_EQ(r.rc, 0) << r.err;
  EXPECT_NE(r.out.find("frame 2 of 3"), std::string::npos) << r.out;
  r = run(tmp, "export '" + tmp / "h.h5" + "' --frame 1 -o '" + tmp / "s1.vtp" + "'");
  EXPECT_EQ(r.rc, 0) << r.err;
  EXPECT_GT(file_size(tmp / "s1.vtp"), 1000);
}

TEST_F(Commands, BadInputExitsTwo) {
  TempDir tmp;
  testing::write_simulation(tmp / "h.h5", 3, 3, 2, 1);
  { std::ofstream(tmp / "notes.h5") << "x\n"; }
  Outcome r = run(tmp, "report '" + tmp / "notes.h5" + "' -o '" + tmp / "rep" + "'");
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("not a knitcal result"), std::string::npos) << r.err;
  r = run(tmp, "export '" + tmp / "h.h5" + "' --frame 9 -o '" + tmp / "s.vtp" + "'");
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("frame 9 out of range (3 frames, 0..2)"), std::string::npos) << r.err;
  r = run(tmp, "export '" + tmp / "h.h5" + "' --frame first -o '" + tmp / "s.vtp" + "'");
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("first"), std::string::npos) << r.err;
  r = run(tmp, "report '" + tmp / "h.h5" + "' --frame 3 -o '" + tmp / "rep" + "'");
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("frame 3 out of range"), std::string::npos) << r.err;
  r = run(tmp, "report '" + tmp / "h.h5" + "' -o '" + tmp / "notes.h5/rep" + "'");
  EXPECT_EQ(r.rc, 2);
  EXPECT_NE(r.err.find("cannot create the output folder"), std::string::npos) << r.err;
  r = run(tmp, "report '" + tmp / "h.h5" + "'");  // no -o
  EXPECT_EQ(r.rc, 2);
  EXPECT_EQ(listing(tmp.path), (std::vector<std::string>{"h.h5", "notes.h5"}));
}

TEST_F(Commands, MissingGnuplotExitsOne) {
  TempDir tmp;
  testing::write_fit(tmp / "fit.h5");
  const Outcome r = run(tmp, "report '" + tmp / "fit.h5" + "' -o '" + tmp / "rep" + "'",
                    "KNITCAL_GNUPLOT=/nonexistent/gnuplot");
  EXPECT_EQ(r.rc, 1);
  EXPECT_NE(r.err.find("gnuplot not found"), std::string::npos) << r.err;
  EXPECT_EQ(listing(tmp.path), std::vector<std::string>{"fit.h5"});
}

}  // namespace
}  // namespace knitcal
