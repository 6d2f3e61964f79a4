// Curves: unit names, the CSV reader and writer (round trip, the real lab
// files, one test per kind of bad input) and GSL interpolation/integration.
#include "protocols/curve.hpp"

#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>

#include "sim/errors.hpp"

namespace knitcal {
namespace {

namespace fs = std::filesystem;

std::string fixture(const std::string& name) {
  return std::string(KNITCAL_SOURCE_DIR) + "/tests/data/curves/" + name;
}

// The measured curves (README in that folder); KNITCAL_REAL_DATA_DIR overrides.
fs::path real_data_dir() {
  if (const char* dir = std::getenv("KNITCAL_REAL_DATA_DIR")) return dir;
  return "/work/shared/data/real";
}

// A fresh folder for written files, removed at the end of the test.
class TempDir {
 public:
  TempDir() {
    const auto* info = testing::UnitTest::GetInstance()->current_test_info();
    path_ = fs::temp_directory_path() /
            ("knitcal_curve_test_" + std::string(info->name()) + "_" + std::to_string(::getpid()));
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  std::string file(const std::string& name) const { return (path_ / name).string(); }

 private:
  fs::path path_;
};

void write_text(const std::string& path, const std::string& text) {
  std::ofstream(path, std::ios::binary) << text;
}

// The ConfigError thrown by `f` (a test failure when there is none).
ConfigError config_error(const std::function<void()>& f) {
  try {
    f();
  } catch (const ConfigError& e) {
    return e;
  } catch (const std::exception& e) {
    ADD_FAILURE() << "expected ConfigError, got: " << e.what();
    return ConfigError("", "", "", "");
  }
  ADD_FAILURE() << "expected ConfigError, nothing was thrown";
  return ConfigError("", "", "", "");
}

// The error names the file, the key and the offending value, in what() too.
void expect_names(const ConfigError& e, const std::string& path, const std::string& key,
                  const std::string& value) {
  const std::string what = e.what();
  EXPECT_EQ(e.source(), path);
  EXPECT_EQ(e.key(), key);
  EXPECT_EQ(e.value(), value);
  EXPECT_NE(what.find(path), std::string::npos) << what;
  EXPECT_NE(what.find(key), std::string::npos) << what;
  EXPECT_NE(what.find(value), std::string::npos) << what;
}

TEST(ColumnUnits, ReadsTheUnitSuffix) {
  EXPECT_EQ(column_units("strain"), "1");
  EXPECT_EQ(column_units("force_N_per_m"), "N/m");
  EXPECT_EQ(column_units("stress_N_per_m"), "N/m");
  EXPECT_EQ(column_units("stress_N_per_m_mean"), "N/m");
  EXPECT_EQ(column_units("stress_N_per_m_std"), "N/m");
  EXPECT_EQ(column_units("shear_angle_deg"), "deg");
  EXPECT_EQ(column_units("shear_force_N_per_m"), "N/m");
  EXPECT_EQ(column_units("curvature_per_m"), "1/m");
  EXPECT_EQ(column_units("moment_N_m_per_m"), "N·m/m");
  EXPECT_EQ(column_units("time_s"), "s");
  EXPECT_EQ(column_units("n_videos"), "");
  EXPECT_EQ(column_units("branch"), "");
  EXPECT_EQ(column_units("video"), "");
  EXPECT_EQ(column_units("_s"), "");  // a suffix alone names no quantity
}

TEST(Curve, SelectAndValidate) {
  Curve c;
  c.add(0, 0);
  c.add(1, 2);
  c.add(0.5, 1, Branch::Unload);
  EXPECT_EQ(c.validate(), "");
  const Curve u = c.select(Branch::Unload);
  ASSERT_EQ(u.size(), 1u);
  EXPECT_EQ(u.x[0], 0.5);
  EXPECT_EQ(u.branch[0], Branch::Unload);
  EXPECT_EQ(c.select(Branch::Load).size(), 2u);

  Curve bad = c;
  bad.y[1] = std::nan("");
  EXPECT_NE(bad.validate().find("force_N_per_m[1]"), std::string::npos) << bad.validate();
  bad = c;
  bad.branch.pop_back();
  EXPECT_NE(bad.validate(), "");
}

TEST(CurveCsv, WriteReadRoundTripIsExact) {
  TempDir dir;
  Curve c;
  c.x_name = "shear_angle_deg";
  c.y_name = "shear_force_N_per_m";
  std::vector<double> time;
  for (int i = 0; i <= 10; ++i) {
    c.add(0.1 * i, std::sin(0.3 * i) / 3.0, Branch::Load);
    time.push_back(1e-3 * i);
  }
  for (int i = 9; i >= 0; --i) {
    c.add(0.1 * i, -std::exp(-i) * 1e-7, Branch::Unload);
    time.push_back(1e-3 * (20 - i));
  }
  const std::string path = dir.file("loop.csv");
  write_curve_csv(path, c, {{"time_s", time}});
  EXPECT_FALSE(fs::exists(path + ".tmp"));

  std::ifstream in(path);
  std::string header;
  std::getline(in, header);
  EXPECT_EQ(header, "shear_angle_deg,shear_force_N_per_m,branch,time_s");

  const Curve r = read_curve_csv(path);
  EXPECT_EQ(r.x_name, c.x_name);
  EXPECT_EQ(r.y_name, c.y_name);
  EXPECT_EQ(r.x, c.x);  // bit-exact: shortest round-trip formatting
  EXPECT_EQ(r.y, c.y);
  EXPECT_EQ(r.branch, c.branch);

  // The extra column reads back as a y column, and rewriting replaces the file.
  CsvReadOptions o;
  o.y_column = "time_s";
  EXPECT_EQ(read_curve_csv(path, o).y, time);
  Curve small;
  for (int i = 0; i < 3; ++i) small.add(i, 2 * i);
  write_curve_csv(path, small);
  EXPECT_EQ(read_curve_csv(path).size(), 3u);
}

TEST(CurveCsv, WriteRejectsAnExtraColumnOfTheWrongLength) {
  TempDir dir;
  Curve c;
  for (int i = 0; i < 3; ++i) c.add(i, i);
  const std::string path = dir.file("bad.csv");
  const ConfigError e = config_error([&] { write_curve_csv(path, c, {{"time_s", {0.0, 1.0}}}); });
  EXPECT_EQ(e.source(), path);
  EXPECT_EQ(e.key(), "column time_s");
  EXPECT_FALSE(fs::exists(path));
  EXPECT_FALSE(fs::exists(path + ".tmp"));
}

TEST(CurveCsv, ReadsBranchesAndLabels) {
  const Curve c = read_curve_csv(fixture("tensile_loop.csv"));
  ASSERT_EQ(c.size(), 7u);
  EXPECT_EQ(c.x_name, "strain");
  EXPECT_EQ(c.y_name, "force_N_per_m");
  EXPECT_EQ(c.select(Branch::Load).size(), 4u);
  EXPECT_EQ(c.select(Branch::Unload).size(), 3u);
  EXPECT_EQ(c.y[3], 30.0);
  // Each branch run is monotone (the unloading run decreases).
  CsvReadOptions o;
  o.require_monotone = true;
  EXPECT_EQ(read_curve_csv(fixture("tensile_loop.csv"), o).size(), 7u);
}

TEST(CurveCsv, DefaultYColumnSkipsCountsSpreadsAndBranch) {
  TempDir dir;
  const std::string path = dir.file("mixed.csv");
  // A BOM, CRLF line ends, a comment, 0/1 branch labels, padded cells.
  write_text(path,
             "\xEF\xBB\xBF# a comment\r\n"
             "strain,branch,n_videos,stress_N_per_m_std,stress_N_per_m_mean\r\n"
             "0, 0 ,4,0.1,1.5\r\n"
             "\r\n"
             "0.1,0,4,0.2,2.5\r\n"
             "0.05,1,4,0.2,+2.0\r\n");
  const Curve c = read_curve_csv(path);
  EXPECT_EQ(c.x_name, "strain");
  EXPECT_EQ(c.y_name, "stress_N_per_m_mean");
  EXPECT_EQ(c.y, (std::vector<double>{1.5, 2.5, 2.0}));
  EXPECT_EQ(c.branch, (std::vector<Branch>{Branch::Load, Branch::Load, Branch::Unload}));
}

TEST(CurveCsv, ReadsEveryRealLabFile) {
  const fs::path dir = real_data_dir();
  if (!fs::is_directory(dir)) GTEST_SKIP() << "no measured curves at " << dir;
  int files = 0;
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (entry.path().extension() != ".csv") continue;
    ++files;
    const std::string path = entry.path().string();
    SCOPED_TRACE(path);
    const bool mean = entry.path().stem().string().ends_with("_mean");
    const Curve c = read_curve_csv(path);
    EXPECT_GT(c.size(), 20u);
    EXPECT_EQ(c.validate(), "");
    EXPECT_EQ(c.x_name, "strain");
    EXPECT_EQ(c.y_name, mean ? "stress_N_per_m_mean" : "stress_N_per_m");
    EXPECT_EQ(column_units(c.y_name), "N/m");
    EXPECT_TRUE(std::all_of(c.x.begin(), c.x.end(), [](double v) { return std::isfinite(v); }));
    EXPECT_TRUE(std::all_of(c.y.begin(), c.y.end(), [](double v) { return std::isfinite(v); }));
    EXPECT_TRUE(std::all_of(c.branch.begin(), c.branch.end(), [](Branch b) { return b == Branch::Load; }));
    // Forces of up to a few hundred N/m at strains below 1 (README table).
    EXPECT_GT(*std::max_element(c.y.begin(), c.y.end()), 10.0);
    EXPECT_LT(*std::max_element(c.y.begin(), c.y.end()), 1000.0);
    EXPECT_LT(*std::max_element(c.x.begin(), c.x.end()), 1.0);

    // The means are on a strain grid; the raw files concatenate 5 pulls, so
    // x restarts and the monotone check (asked for) must reject them.
    CsvReadOptions o;
    o.require_monotone = true;
    if (mean)
      EXPECT_EQ(read_curve_csv(path, o).size(), c.size());
    else
      EXPECT_THROW(read_curve_csv(path, o), ConfigError);
  }
  EXPECT_EQ(files, 8);
}

TEST(CurveCsvErrors, MissingFile) {
  TempDir dir;
  const std::string path = dir.file("no_such_curve.csv");
  const ConfigError e = config_error([&] { read_curve_csv(path); });
  expect_names(e, path, "file", path);
}

TEST(CurveCsvErrors, UnknownRequestedColumn) {
  const std::string path = fixture("tensile_loop.csv");
  CsvReadOptions o;
  o.y_column = "moment_N_m_per_m";
  ConfigError e = config_error([&] { read_curve_csv(path, o); });
  expect_names(e, path, "column y", "moment_N_m_per_m");
  EXPECT_NE(std::string(e.what()).find("strain, force_N_per_m, branch"), std::string::npos) << e.what();
  o = {};
  o.x_column = "time_s";
  e = config_error([&] { read_curve_csv(path, o); });
  expect_names(e, path, "column x", "time_s");
}

TEST(CurveCsvErrors, NonNumericCell) {
  const std::string path = fixture("non_numeric.csv");
  expect_names(config_error([&] { read_curve_csv(path); }), path, "row 4, column force_N_per_m", "2O.5");
}

TEST(CurveCsvErrors, NaNCell) {
  const std::string path = fixture("nan_cell.csv");
  const ConfigError e = config_error([&] { read_curve_csv(path); });
  expect_names(e, path, "row 5, column force_N_per_m", "nan");
  EXPECT_NE(std::string(e.what()).find("finite"), std::string::npos) << e.what();
}

TEST(CurveCsvErrors, RaggedRow) {
  const std::string path = fixture("ragged_row.csv");
  const ConfigError e = config_error([&] { read_curve_csv(path); });
  expect_names(e, path, "row 4", "0.2,20");
  EXPECT_NE(std::string(e.what()).find("has 2 cells but the header has 3"), std::string::npos) << e.what();
}

TEST(CurveCsvErrors, UnknownBranchLabel) {
  const std::string path = fixture("unknown_branch.csv");
  expect_names(config_error([&] { read_curve_csv(path); }), path, "row 4, column branch", "reload");
}

TEST(CurveCsvErrors, TooFewSamples) {
  const std::string path = fixture("too_few.csv");
  const ConfigError e = config_error([&] { read_curve_csv(path); });
  expect_names(e, path, "rows", "2 samples");
  EXPECT_NE(std::string(e.what()).find("at least 3"), std::string::npos) << e.what();
  CsvReadOptions o;
  o.min_samples = 2;
  EXPECT_EQ(read_curve_csv(path, o).size(), 2u);
}

TEST(CurveCsvErrors, NonMonotoneWhenRequired) {
  const std::string path = fixture("non_monotone.csv");
  EXPECT_EQ(read_curve_csv(path).size(), 5u);  // only enforced when asked
  CsvReadOptions o;
  o.require_monotone = true;
  const ConfigError e = config_error([&] { read_curve_csv(path, o); });
  expect_names(e, path, "row 5, column strain", "0.22");
  EXPECT_NE(std::string(e.what()).find("row 4 has 0.25"), std::string::npos) << e.what();
}

Curve linear_curve() {
  // y = 3x + 1 on loading (increasing x), y = −x on unloading (decreasing).
  Curve c;
  for (int i = 0; i <= 4; ++i) c.add(0.25 * i, 3 * 0.25 * i + 1);
  for (int i = 4; i >= 0; --i) c.add(0.25 * i, -0.25 * i, Branch::Unload);
  return c;
}

TEST(Interpolate, ExactOnLinearDataAndNaNOutside) {
  const Curve c = linear_curve();
  for (double at : {0.0, 0.1, 0.37, 0.5, 0.999, 1.0}) {
    EXPECT_NEAR(interpolate(c, Branch::Load, at), 3 * at + 1, 1e-14) << at;
    EXPECT_NEAR(interpolate(c, Branch::Unload, at), -at, 1e-14) << at;
  }
  EXPECT_EQ(interpolate(c, Branch::Load, 0.25), 1.75);  // a sample: exactly
  EXPECT_TRUE(std::isnan(interpolate(c, Branch::Load, -1e-9)));
  EXPECT_TRUE(std::isnan(interpolate(c, Branch::Load, 1.0 + 1e-9)));
  EXPECT_TRUE(std::isnan(interpolate(c, Branch::Unload, 2.0)));
  EXPECT_TRUE(std::isnan(interpolate(c, Branch::Load, std::nan(""))));
  EXPECT_TRUE(std::isnan(interpolate(c.select(Branch::Load), Branch::Unload, 0.5)));  // no such branch
}

TEST(Interpolate, IntegralIsExactOnPiecewiseLinearData) {
  const Curve c = linear_curve();
  EXPECT_NEAR(integrate(c, Branch::Load, 0, 1), 2.5, 1e-14);
  EXPECT_NEAR(integrate(c, Branch::Load, 0.1, 0.6), 1.5 * (0.36 - 0.01) + 0.5, 1e-14);
  EXPECT_NEAR(integrate(c, Branch::Load, 1, 0), -2.5, 1e-14);
  EXPECT_NEAR(integrate(c, Branch::Unload, 0, 1), -0.5, 1e-14);
  EXPECT_EQ(integrate(c, Branch::Load, 0.5, 0.5), 0.0);
  EXPECT_TRUE(std::isnan(integrate(c, Branch::Load, -0.1, 0.5)));
  EXPECT_TRUE(std::isnan(integrate(c, Branch::Load, 0.5, 1.1)));
}

TEST(Interpolate, RejectsANonMonotoneBranch) {
  Curve c;
  for (double x : {0.0, 0.5, 1.0, 0.2, 0.8}) c.add(x, x);
  EXPECT_THROW(interpolate(c, Branch::Load, 0.3), InputError);
  EXPECT_THROW(integrate(c, Branch::Load, 0, 0.3), InputError);
}

}  // namespace
}  // namespace knitcal
