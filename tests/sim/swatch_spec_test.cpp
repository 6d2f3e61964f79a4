// SwatchSpec and LoopShape: validation, exact TOML round trip, the file
// format (units, presets, loop-shape files) and one test per kind of bad
// input (each message must name the file, key and value).
#include "sim/swatch_spec.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <unistd.h>
#include <string>
#include <vector>

#include "sim/errors.hpp"
#include "sim/presets.hpp"

namespace knitcal {
namespace {

namespace fs = std::filesystem;

const std::string kDataDir = std::string(KNITCAL_SOURCE_DIR) + "/tests/data/config/";

::testing::AssertionResult contains(const std::string& text, const std::string& part) {
  if (text.find(part) != std::string::npos) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "'" << text << "' does not contain '" << part << "'";
}

// A folder of its own per test (tests may run in parallel).
fs::path test_dir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const fs::path dir = fs::temp_directory_path() /
                       ("knitcal_swatch_spec_test_" + std::string(info->name()) + "_" +
                        std::to_string(::getpid()));
  fs::create_directories(dir);
  return dir;
}

std::string write_file(const std::string& name, const std::string& text) {
  const fs::path path = test_dir() / name;
  fs::create_directories(path.parent_path());
  std::ofstream(path) << text;
  return path.string();
}

ConfigError expect_error(const std::string& file_name, const std::string& text,
                         const std::string& key, const std::string& value) {
  const std::string path = write_file(file_name, text);
  try {
    load_swatch_file(path);
  } catch (const ConfigError& e) {
    const std::string what = e.what();
    EXPECT_TRUE(contains(what, file_name));
    EXPECT_TRUE(contains(what, "'" + key));
    EXPECT_TRUE(contains(what, value));
    return e;
  }
  ADD_FAILURE() << "no ConfigError for " << key << " in:\n" << text;
  return ConfigError("", "", "", "");
}

void expect_same(const SwatchSpec& a, const SwatchSpec& b) {
  EXPECT_EQ(a.pattern.kind, b.pattern.kind);
  EXPECT_EQ(a.pattern.rib_k, b.pattern.rib_k);
  EXPECT_EQ(a.courses, b.courses);
  EXPECT_EQ(a.wales, b.wales);
  EXPECT_EQ(a.loop_width_m, b.loop_width_m);
  EXPECT_EQ(a.loop_height_m, b.loop_height_m);
  EXPECT_EQ(a.yarn_radius_m, b.yarn_radius_m);
  EXPECT_EQ(a.yarn_length_per_stitch_m, b.yarn_length_per_stitch_m);
  for (int i = 0; i < 4; ++i) EXPECT_EQ(a.loop_shape.head[i], b.loop_shape.head[i]) << "H" << i + 1;
}

// A complete [swatch] table without a preset, with one line replaced or dropped.
std::string full_swatch(const std::string& replace_key = "", const std::string& line = "") {
  const std::vector<std::pair<std::string, std::string>> keys = {
      {"pattern", "\"garter\""},   {"courses", "10"},        {"wales", "12"},
      {"loop_width_mm", "3"},      {"loop_height_mm", "3"},  {"yarn_radius_mm", "0.75"},
  };
  std::string text = "[swatch]\n";
  for (const auto& [k, v] : keys) {
    if (k == replace_key)
      text += line.empty() ? "" : line + "\n";
    else
      text += k + " = " + v + "\n";
  }
  return text;
}

TEST(SwatchValidate, DefaultsAreValid) {
  EXPECT_EQ(SwatchSpec{}.validate(), "");
  EXPECT_EQ(LoopShape{}.validate(), "");
}

TEST(SwatchValidate, NamesTheFirstBadField) {
  SwatchSpec s;
  s.courses = 1;
  EXPECT_EQ(s.validate(), "courses: must be at least 2 (got 1)");
  s = SwatchSpec{};
  s.wales = 0;
  EXPECT_EQ(s.validate(), "wales: must be at least 2 (got 0)");
  s = SwatchSpec{};
  s.loop_width_m = 0;
  EXPECT_TRUE(contains(s.validate(), "loop_width_m: must be positive"));
  s = SwatchSpec{};
  s.loop_height_m = INFINITY;
  EXPECT_TRUE(contains(s.validate(), "loop_height_m: must be positive and finite (got inf)"));
  s = SwatchSpec{};
  s.yarn_radius_m = -1e-3;
  EXPECT_TRUE(contains(s.validate(), "yarn_radius_m"));
  s = SwatchSpec{};
  s.yarn_length_per_stitch_m = 0.0;
  EXPECT_TRUE(contains(s.validate(), "yarn_length_per_stitch_m"));
  s.yarn_length_per_stitch_m = 1e-2;
  EXPECT_EQ(s.validate(), "");
  s = SwatchSpec{};
  s.pattern = Pattern{PatternKind::Rib, 0};
  EXPECT_TRUE(contains(s.validate(), "pattern"));
  s = SwatchSpec{};
  s.loop_shape.head[2][1] = NAN;
  EXPECT_EQ(s.validate(), "loop_shape[2][1]: must be finite (got nan)");
  s = SwatchSpec{};
  s.loop_shape.head[3] = s.loop_shape.head[2];
  EXPECT_TRUE(contains(s.validate(), "loop_shape: H3 and H4 coincide"));
}

TEST(LoopShapeValidate, CoincidentHeadNodes) {
  LoopShape shape;
  shape.head[1] = shape.head[0];
  EXPECT_TRUE(contains(shape.validate(), "head: H1 and H2 coincide"));
  // H2 = H3 is a legitimate (if odd) shape: no contact segment joins them.
  shape = LoopShape{};
  shape.head[2] = shape.head[1];
  EXPECT_EQ(shape.validate(), "");
}

TEST(SwatchToml, RoundTripsExactly) {
  SwatchSpec s;
  s.pattern = Pattern{PatternKind::Rib, 3};
  s.courses = 7;
  s.wales = 33;
  s.loop_width_m = (0.1 + 0.2) * 1e-2;  // not a short decimal (and a loop the yarn fits)
  s.loop_height_m = std::nextafter(3e-3, 1.0);
  s.yarn_radius_m = 1.0 / 3.0 * 1e-3;
  s.yarn_length_per_stitch_m = 1.234567890123e-2;
  s.loop_shape.head[0] = Vec3(-0.37, 0.88, -1.0 / 3.0);
  s.loop_shape.head[3] = Vec3(0.37, 0.88, -2.0 / 3.0);
  ASSERT_EQ(s.validate(), "");
  const std::string text = s.to_toml();
  const SwatchSpec back = parse_swatch_toml(text, "roundtrip.toml");
  expect_same(back, s);
  EXPECT_EQ(back.to_toml(), text);

  for (auto kind : {PatternKind::Stockinette, PatternKind::Garter, PatternKind::Seed}) {
    SwatchSpec t;
    t.pattern.kind = kind;
    expect_same(parse_swatch_toml(t.to_toml(), "p.toml"), t);
  }
}

TEST(SwatchToml, LoopShapeFileRoundTrips) {
  LoopShape shape;
  shape.head[1] = Vec3(-0.1 / 3, 1.0 + 1e-15, 0.5);
  const std::string path = write_file("shape.toml", loop_shape_to_toml(shape));
  const LoopShape back = load_loop_shape_file(path);
  for (int i = 0; i < 4; ++i) EXPECT_EQ(back.head[i], shape.head[i]);
}

TEST(SwatchToml, ReadsACompleteFileInMillimetres) {
  const SwatchSpec s = load_swatch_file(kDataDir + "swatch_full.toml");
  EXPECT_EQ(s.pattern.kind, PatternKind::Rib);
  EXPECT_EQ(s.pattern.rib_k, 2);
  EXPECT_EQ(s.courses, 12);
  EXPECT_EQ(s.wales, 16);
  EXPECT_EQ(s.loop_width_m, 3e-3);  // exactly: mm are divided by 1000
  EXPECT_EQ(s.loop_height_m, 2.5e-3);
  EXPECT_EQ(s.yarn_radius_m, 0.75e-3);
  ASSERT_TRUE(s.yarn_length_per_stitch_m.has_value());
  EXPECT_EQ(*s.yarn_length_per_stitch_m, 12e-3);
  EXPECT_EQ(s.loop_shape.head[0], Vec3(-0.4, 0.9, -0.5));
  EXPECT_EQ(s.loop_shape.head[3], Vec3(0.4, 0.9, -0.5));
}

TEST(SwatchToml, MetreKeysAndDefaultLoopShape) {
  const SwatchSpec s = parse_swatch_toml(
      "[swatch]\npattern = \"stockinette\"\ncourses = 4\nwales = 5\nloop_width_m = 0.002\n"
      "loop_height_m = 0.0025\nyarn_radius_m = 5e-4\n",
      "m.toml");
  EXPECT_EQ(s.pattern.kind, PatternKind::Stockinette);
  EXPECT_EQ(s.loop_width_m, 0.002);
  EXPECT_EQ(s.loop_height_m, 0.0025);
  EXPECT_EQ(s.yarn_radius_m, 5e-4);
  EXPECT_FALSE(s.yarn_length_per_stitch_m.has_value());
  for (int i = 0; i < 4; ++i) EXPECT_EQ(s.loop_shape.head[i], LoopShape{}.head[i]);
}

TEST(SwatchToml, PresetGivesGeometryAndDefaults) {
  const SwatchSpec s = parse_swatch_toml("[swatch]\npreset = \"pullover\"\n", "p.toml");
  const Preset p = preset("pullover");
  EXPECT_EQ(s.pattern.kind, PatternKind::Garter);
  EXPECT_EQ(s.courses, 20);
  EXPECT_EQ(s.wales, 20);
  EXPECT_EQ(s.loop_width_m, p.loop_width_m);
  EXPECT_EQ(s.loop_height_m, p.loop_height_m);
  EXPECT_EQ(s.yarn_radius_m, p.yarn_radius_m);
}

TEST(SwatchToml, PresetPlusOverrideWithLoopShapeFile) {
  const SwatchSpec s = load_swatch_file(kDataDir + "swatch_shirt_override.toml");
  EXPECT_EQ(s.pattern.kind, PatternKind::Seed);
  EXPECT_EQ(s.courses, 8);
  EXPECT_EQ(s.wales, 20);
  EXPECT_EQ(s.loop_width_m, 1e-3);
  EXPECT_EQ(s.loop_height_m, 1.2e-3);
  EXPECT_EQ(s.yarn_radius_m, 0.25e-3);
  EXPECT_EQ(s.loop_shape.head[0], Vec3(-0.36, 0.86, -0.55));
  EXPECT_EQ(s.loop_shape.head[2], Vec3(0.13, 1.1, 0.48));
}

TEST(SwatchToml, LoopShapeFileIsRelativeToTheSwatchFile) {
  LoopShape shape;
  shape.head[0] = Vec3(-0.3, 0.8, -0.6);
  write_file("shapes/relaxed.toml", loop_shape_to_toml(shape));
  const std::string path =
      write_file("swatch.toml", "[swatch]\npreset = \"sweater\"\nloop_shape_file = "
                                "\"shapes/relaxed.toml\"\n");
  EXPECT_EQ(load_swatch_file(path).loop_shape.head[0], shape.head[0]);
}

TEST(SwatchToml, IgnoresOtherTopLevelTables) {
  const SwatchSpec s = load_swatch_file(kDataDir + "scene_combined.toml");
  EXPECT_EQ(s.pattern.kind, PatternKind::Stockinette);
  EXPECT_EQ(s.loop_width_m, 6e-3);
}

// One test per kind of bad input.

TEST(SwatchErrors, UnknownKeySuggestsTheNearest) {
  const auto e = expect_error("typo.toml", full_swatch() + "loop_shape_fil = \"x.toml\"\n",
                              "swatch.loop_shape_fil", "\"x.toml\"");
  EXPECT_TRUE(contains(e.what(), "did you mean 'swatch.loop_shape_file'"));
  const auto e2 = expect_error("unit.toml", full_swatch("loop_width_mm", "loop_width = 3"),
                               "swatch.loop_width", "3");
  EXPECT_TRUE(contains(e2.what(), "did you mean"));
  const auto e3 = expect_error("far.toml", full_swatch() + "gauge = 22\n", "swatch.gauge", "22");
  EXPECT_TRUE(contains(e3.what(), "known keys:"));
}

TEST(SwatchErrors, MissingKeyWithoutPreset) {
  expect_error("no_pattern.toml", full_swatch("pattern"), "swatch.pattern", "");
  expect_error("no_courses.toml", full_swatch("courses"), "swatch.courses", "");
  const auto e = expect_error("no_radius.toml", full_swatch("yarn_radius_mm"),
                              "swatch.yarn_radius_m", "");
  EXPECT_TRUE(contains(e.what(), "missing"));
  const auto e2 = expect_error("no_table.toml", "[material]\npreset = \"sweater\"\n", "swatch", "");
  EXPECT_TRUE(contains(e2.what(), "missing [swatch] table"));
}

TEST(SwatchErrors, BothUnitsOfOneLength) {
  const auto e = expect_error("both.toml", full_swatch() + "loop_width_m = 0.003\n",
                              "swatch.loop_width_mm", "3");
  EXPECT_TRUE(contains(e.what(), "not both"));
  EXPECT_TRUE(contains(e.what(), "swatch.loop_width_m'"));
  expect_error("both_length.toml",
               full_swatch() + "yarn_length_per_stitch_m = 0.01\nyarn_length_per_stitch_mm = 10\n",
               "swatch.yarn_length_per_stitch_mm", "10");
}

TEST(SwatchErrors, BothLoopShapeAndFile) {
  const auto e = expect_error(
      "both_shape.toml",
      full_swatch() + "loop_shape_file = \"s.toml\"\nloop_shape = [[0,0,0],[1,1,1],[2,2,2],[3,3,3]]\n",
      "swatch.loop_shape_file", "\"s.toml\"");
  EXPECT_TRUE(contains(e.what(), "not both"));
}

TEST(SwatchErrors, WrongTypes) {
  expect_error("pattern_type.toml", full_swatch("pattern", "pattern = 1"), "swatch.pattern", "1");
  const auto e = expect_error("courses_float.toml", full_swatch("courses", "courses = 10.5"),
                              "swatch.courses", "10.5");
  EXPECT_TRUE(contains(e.what(), "must be an integer"));
  expect_error("courses_string.toml", full_swatch("courses", "courses = \"10\""), "swatch.courses",
               "\"10\"");
  expect_error("width_string.toml", full_swatch("loop_width_mm", "loop_width_mm = \"3mm\""),
               "swatch.loop_width_mm", "\"3mm\"");
  expect_error("shape_file_type.toml", full_swatch() + "loop_shape_file = 3\n",
               "swatch.loop_shape_file", "3");
}

TEST(SwatchErrors, LoopShapeOfWrongShape) {
  const auto e = expect_error("shape3.toml",
                              full_swatch() + "loop_shape = [[0,0,0],[1,1,1],[2,2,2]]\n",
                              "swatch.loop_shape", "[[0, 0, 0], [1, 1, 1], [2, 2, 2]]");
  EXPECT_TRUE(contains(e.what(), "4 arrays of 3 numbers"));
  expect_error("shape_row.toml",
               full_swatch() + "loop_shape = [[0,0,0],[1,1],[2,2,2],[3,3,3]]\n",
               "swatch.loop_shape[1]", "[1, 1]");
  expect_error("shape_elem.toml",
               full_swatch() + "loop_shape = [[0,0,0],[1,1,1],[2,'a',2],[3,3,3]]\n",
               "swatch.loop_shape[2][1]", "\"a\"");
}

TEST(SwatchErrors, NanAndInfLiterals) {
  expect_error("nan.toml", full_swatch("loop_height_mm", "loop_height_mm = nan"),
               "swatch.loop_height_mm", "nan");
  expect_error("inf.toml", full_swatch("yarn_radius_mm", "yarn_radius_mm = inf"),
               "swatch.yarn_radius_mm", "inf");
  expect_error("shape_nan.toml",
               full_swatch() + "loop_shape = [[0,0,0],[1,1,1],[2,2,-nan],[3,3,3]]\n",
               "swatch.loop_shape[2][2]", "nan");
}

TEST(SwatchErrors, OutOfRange) {
  const auto e = expect_error("radius.toml", full_swatch("yarn_radius_mm", "yarn_radius_mm = -0.75"),
                              "swatch.yarn_radius_mm", "-0.75");
  EXPECT_TRUE(contains(e.what(), "must be positive"));
  expect_error("zero_width.toml", full_swatch("loop_width_mm", "loop_width_mm = 0"),
               "swatch.loop_width_mm", "0");
  const auto e2 = expect_error("courses.toml", full_swatch("courses", "courses = 1"),
                               "swatch.courses", "1");
  EXPECT_TRUE(contains(e2.what(), "≥ 2"));
  expect_error("wales_huge.toml", full_swatch("wales", "wales = 10000000000"), "swatch.wales",
               "10000000000");
  expect_error("length.toml", full_swatch() + "yarn_length_per_stitch_mm = -12\n",
               "swatch.yarn_length_per_stitch_mm", "-12");
  const auto e3 = expect_error(
      "coincident.toml",
      full_swatch() + "loop_shape = [[0,1,0],[0,1,0],[2,2,2],[3,3,3]]\n", "swatch.loop_shape",
      "[0.0, 1.0, 0.0]");
  EXPECT_TRUE(contains(e3.what(), "H1 and H2 coincide"));
}

// Geometry no yarn can have: loops smaller than a fibre, a yarn thicker
// than the loop spacing (neighbouring loops' yarns inside each other), a
// stitch too short to reach the next wale and the course above.
TEST(SwatchErrors, ImplausibleGeometry) {
  const auto e1 = expect_error("tiny_width.toml", full_swatch("loop_width_mm", "loop_width_mm = 1e-300"),
                               "swatch.loop_width_mm", "1e-300");
  EXPECT_TRUE(contains(e1.what(), "must be at least 0.01 mm")) << e1.what();
  const auto e2 = expect_error("thick.toml", full_swatch("yarn_radius_mm", "yarn_radius_mm = 1.6"),
                               "swatch.yarn_radius_mm", "1.6");
  EXPECT_TRUE(contains(e2.what(), "diameter 3.2 mm exceeds the loop width 3 mm")) << e2.what();
  EXPECT_TRUE(contains(e2.what(), "at most 1.5 mm")) << e2.what();
  // The loop height limits it when it is the smaller spacing.
  const auto e3 = expect_error("flat.toml", full_swatch("loop_height_mm", "loop_height_mm = 1.2"),
                               "swatch.yarn_radius_mm", "0.75");
  EXPECT_TRUE(contains(e3.what(), "loop height 1.2 mm")) << e3.what();
  // With a preset the radius is the preset's, in metres.
  const auto e4 = expect_error("preset.toml", "[swatch]\npreset = \"sweater\"\nloop_width_mm = 1\n",
                               "swatch.yarn_radius_m", "0.00075 (the preset's)");
  const auto e5 = expect_error("short.toml", full_swatch() + "yarn_length_per_stitch_mm = 1e-6\n",
                               "swatch.yarn_length_per_stitch_mm", "1e-06");
  EXPECT_TRUE(contains(e5.what(), "at least √(w² + (2h)²) = 6.708 mm")) << e5.what();
  // At the limits: a diameter equal to the loop height (scripts/anisotropy_scan's
  // r = 1.0 mm on the acrylic garter's 2.4 × 2.0 mm loops), and √(w² + (2h)²).
  const SwatchSpec ok = load_swatch_file(
      write_file("acrylic.toml", "[swatch]\npattern = \"garter\"\ncourses = 5\nwales = 5\nloop_width_mm = 2.4\n"
                                 "loop_height_mm = 2.0\nyarn_radius_mm = 1.0\nyarn_length_per_stitch_mm = 4.7\n"));
  EXPECT_EQ(ok.yarn_radius_m, 1e-3);
}

TEST(SwatchErrors, UnknownPattern) {
  const auto e = expect_error("pattern.toml", full_swatch("pattern", "pattern = \"cable\""),
                              "swatch.pattern", "cable");
  EXPECT_TRUE(contains(e.what(), "stockinette, garter, seed"));
}

TEST(SwatchErrors, UnknownPreset) {
  const auto e = expect_error("preset.toml", "[swatch]\npreset = \"scarf\"\n", "swatch.preset",
                              "scarf");
  EXPECT_TRUE(contains(e.what(), "sweater, shirt, pullover"));
}

TEST(SwatchErrors, SyntaxErrorReportsLineAndColumn) {
  const auto e = expect_error("syntax.toml", "[swatch]\npreset = \"sweater\"\ncourses = = 3\n",
                              "swatch", "courses = = 3");
  EXPECT_TRUE(contains(e.what(), "syntax.toml:3:"));
  EXPECT_TRUE(contains(e.what(), "TOML syntax error"));
}

TEST(SwatchErrors, MissingFileNamesThePath) {
  const std::string path = kDataDir + "no_such_swatch.toml";
  try {
    load_swatch_file(path);
    FAIL() << "no ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_TRUE(contains(e.what(), path));
    EXPECT_EQ(e.source(), path);
  }
}

TEST(SwatchErrors, MissingLoopShapeFile) {
  const auto e = expect_error("shape_missing.toml",
                              "[swatch]\npreset = \"sweater\"\nloop_shape_file = \"gone.toml\"\n",
                              "swatch.loop_shape_file", "\"gone.toml\"");
  EXPECT_TRUE(contains(e.what(), (test_dir() / "gone.toml").string()));
}

TEST(SwatchErrors, BadLoopShapeFileNamesThatFile) {
  write_file("bad_shape.toml", "head = [[0,0,0],[1,1,1],[2,2,2]]\n");
  try {
    load_swatch_file(write_file(
        "uses_bad_shape.toml",
        "[swatch]\npreset = \"sweater\"\nloop_shape_file = \"bad_shape.toml\"\n"));
    FAIL() << "no ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_TRUE(contains(e.what(), "bad_shape.toml"));
    EXPECT_TRUE(contains(e.what(), "'head'"));
    EXPECT_TRUE(contains(e.what(), "[[0, 0, 0], [1, 1, 1], [2, 2, 2]]"));
  }
  // Unknown keys, a missing `head`, syntax errors, missing files.
  for (const auto& [text, part] : std::vector<std::pair<std::string, std::string>>{
           {"head = [[0,0,0],[1,1,1],[2,2,2],[3,3,3]]\nscale = 2\n", "'scale'"},
           {"# nothing\n", "'head': required key is missing"},
           {"head = [[0,0,0],[1,1,1],[2,2,2],[3,3,3]\n", "shape.toml:1:"},
           {"head = [[0,0,0],[0,0,0],[2,2,2],[3,3,3]]\n", "H1 and H2 coincide"}}) {
    const std::string path = write_file("shape.toml", text);
    try {
      load_loop_shape_file(path);
      ADD_FAILURE() << "no ConfigError for " << text;
    } catch (const ConfigError& e) {
      EXPECT_TRUE(contains(e.what(), part));
      EXPECT_TRUE(contains(e.what(), "shape.toml"));
    }
  }
  EXPECT_THROW(load_loop_shape_file((test_dir() / "none.toml").string()), ConfigError);
}

}  // namespace
}  // namespace knitcal
