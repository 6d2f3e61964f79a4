// The solver studies (reports/study.hpp) in their --quick versions: each
// writes its CSV and markdown (and accuracy its Pareto PNGs, > 2 KB), every
// row has finite numbers where the study measured something, and an output
// folder that cannot be written fails before anything runs, leaving nothing.
#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "protocols/curve.hpp"
#include "reports/study.hpp"
#include "sim/errors.hpp"

namespace knitcal {
namespace {

namespace fs = std::filesystem;

fs::path fresh_dir(const std::string& name) {
  const fs::path dir = fs::path(KNITCAL_BINARY_DIR) / "study_test" / (name + "-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  return dir;
}

std::vector<std::vector<std::string>> read_csv(const fs::path& path) {
  std::ifstream f(path);
  std::vector<std::vector<std::string>> rows;
  for (std::string line; std::getline(f, line);) {
    std::vector<std::string> cells;
    std::string cell;
    bool quoted = false;
    for (char c : line) {
      if (c == '"') quoted = !quoted;
      else if (c == ',' && !quoted) {
        cells.push_back(cell);
        cell.clear();
      } else cell += c;
    }
    cells.push_back(cell);
    rows.push_back(cells);
  }
  return rows;
}

int column(const std::vector<std::string>& header, const std::string& name) {
  for (size_t i = 0; i < header.size(); ++i)
    if (header[i] == name) return static_cast<int>(i);
  ADD_FAILURE() << "no column " << name;
  return 0;
}

// Every row's `columns` parse as finite numbers (rows where `skip` is set
// are not measured: effects rows that did not run).
void expect_finite(const fs::path& csv, const std::vector<std::string>& columns, const std::string& skip = "") {
  const auto rows = read_csv(csv);
  ASSERT_GE(rows.size(), 2u) << csv;
  for (size_t r = 1; r < rows.size(); ++r) {
    if (!skip.empty() && rows[r][column(rows[0], skip)].empty()) continue;
    ASSERT_EQ(rows[r].size(), rows[0].size()) << csv << " row " << r;
    for (const std::string& c : columns) {
      const std::string& v = rows[r][column(rows[0], c)];
      char* end = nullptr;
      const double x = std::strtod(v.c_str(), &end);
      EXPECT_TRUE(!v.empty() && *end == 0 && std::isfinite(x)) << csv << " row " << r << " " << c << " = '" << v << "'";
    }
  }
}

TEST(Study, CurveDifferenceOfShiftedCurveAndOfTwoLegCycles) {
  Curve ref, test;
  for (int i = 0; i <= 10; ++i) ref.add(0.1 * i, 10.0 * i);
  for (int i = 0; i <= 20; ++i) test.add(0.05 * i, 5.0 * i + 1.0);  // +1 everywhere
  CurveDifference d = curve_difference(test, ref);
  EXPECT_EQ(d.paired, 11);
  EXPECT_NEAR(d.rms, 0.01, 1e-12);
  EXPECT_NEAR(d.max, 0.01, 1e-12);
  // A branch with two legs (0 → 1 → −1), as a shear cycle has: each leg is
  // compared with its own counterpart.
  Curve a, b;
  for (int i = 0; i <= 4; ++i) a.add(0.25 * i, 0.25 * i);
  for (int i = 1; i <= 8; ++i) a.add(1 - 0.25 * i, 1 - 0.25 * i + 0.5);
  b = a;
  d = curve_difference(b, a);
  EXPECT_EQ(d.rms, 0.0);
  EXPECT_EQ(d.paired, 5 + 9);
}

TEST(Study, StabilityQuick) {
  const fs::path dir = fresh_dir("stability");
  StudyOptions o;
  o.output_dir = dir.string();
  o.quick = true;
  const StudyResult r = run_stability_study(o);
  EXPECT_TRUE(fs::exists(dir / "stability.csv"));
  EXPECT_TRUE(fs::exists(dir / "stability.md"));
  EXPECT_GE(r.json_rows.size(), 21u);
  expect_finite(dir / "stability.csv", {"steps", "steps_retried", "newton_iterations", "wall_s"});
  EXPECT_NE(r.markdown.find("| h=0.1ms |"), std::string::npos);
  std::printf("%s", r.markdown.c_str());
}

TEST(Study, EffectsQuick) {
  const fs::path dir = fresh_dir("effects");
  StudyOptions o;
  o.output_dir = dir.string();
  o.quick = true;
  const StudyResult r = run_effects_study(o);
  EXPECT_TRUE(fs::exists(dir / "effects.csv"));
  EXPECT_TRUE(fs::exists(dir / "effects.md"));
  expect_finite(dir / "effects.csv", {"time_s", "time_ratio", "curve_change_rms"}, "time_s");
  EXPECT_FALSE(r.json_rows.empty());
  std::printf("%s", r.markdown.c_str());
}

TEST(Study, AccuracyQuick) {
  const fs::path dir = fresh_dir("accuracy");
  StudyOptions o;
  o.output_dir = dir.string();
  o.quick = true;
  const StudyResult r = run_accuracy_study(o);
  EXPECT_TRUE(fs::exists(dir / "accuracy.csv"));
  EXPECT_TRUE(fs::exists(dir / "accuracy.md"));
  for (const char* p : {"tensile", "shear", "bend", "hang"}) {
    const fs::path png = dir / (std::string("accuracy_") + p + ".png");
    ASSERT_TRUE(fs::exists(png)) << png;
    EXPECT_GT(fs::file_size(png), 2048u) << png;
  }
  expect_finite(dir / "accuracy.csv", {"wall_s", "error_rms"});
  EXPECT_NE(r.markdown.find("Recommended defaults"), std::string::npos);
  // Every protocol has its reference-spread row (a second fine
  // discretisation against the reference) with a finite error, and a
  // recommendation line.
  for (const char* p : {"tensile", "shear", "bend", "hang"}) {
    int spread = 0;
    for (const std::string& row : r.json_rows)
      if (row.find(std::string("\"protocol\": \"") + p + "\"") != std::string::npos &&
          row.find("\"knob\": \"reference spread\"") != std::string::npos) {
        ++spread;
        EXPECT_EQ(row.find("\"error_rms\": null"), std::string::npos) << row;
      }
    EXPECT_EQ(spread, 1) << p;
    EXPECT_NE(r.markdown.find(std::string("- ") + p + ": "), std::string::npos) << p;
  }
  // Only the final files: no temporaries left behind.
  for (const auto& e : fs::directory_iterator(dir))
    EXPECT_NE(e.path().filename().string().rfind(".tmp-", 0), 0u) << e.path();
  std::printf("%s", r.markdown.c_str());
}

TEST(Study, UnwritableOutputFailsBeforeRunning) {
  const fs::path dir = fresh_dir("bad");
  fs::create_directories(dir);
  std::ofstream(dir / "file") << "x";
  StudyOptions o;
  o.quick = true;
  o.output_dir = (dir / "file" / "sub").string();  // below a plain file
  EXPECT_THROW(run_stability_study(o), InputError);
  o.output_dir = (dir / "file").string();  // a plain file
  try {
    run_effects_study(o);
    ADD_FAILURE() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("not a folder"), std::string::npos) << e.what();
  }
  if (::geteuid() != 0) {  // root writes anywhere
    const fs::path ro = dir / "readonly";
    fs::create_directories(ro);
    fs::permissions(ro, fs::perms::owner_read | fs::perms::owner_exec);
    o.output_dir = ro.string();
    EXPECT_THROW(run_accuracy_study(o), InputError);
    EXPECT_TRUE(fs::is_empty(ro));
    fs::permissions(ro, fs::perms::owner_all);
  }
}

}  // namespace
}  // namespace knitcal
