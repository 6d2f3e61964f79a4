// Material: validation, exact TOML round trip, the file format and one test
// per kind of bad input (each message must name the file, key and value).
#include "sim/material.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <unistd.h>
#include <numbers>
#include <string>
#include <vector>

#include "sim/errors.hpp"
#include "sim/presets.hpp"

namespace knitcal {
namespace {

namespace fs = std::filesystem;

// (gmock is not linked: a plain substring check with a readable failure.)
::testing::AssertionResult contains(const std::string& text, const std::string& part) {
  if (text.find(part) != std::string::npos) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "'" << text << "' does not contain '" << part << "'";
}

const std::string kDataDir = std::string(KNITCAL_SOURCE_DIR) + "/tests/data/config/";

// A file in a folder of its own per test (tests may run in parallel).
std::string write_file(const std::string& name, const std::string& text) {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const fs::path dir = fs::temp_directory_path() /
                       ("knitcal_material_test_" + std::string(info->name()) + "_" +
                        std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path path = dir / name;
  std::ofstream(path) << text;
  return path.string();
}

// Loads `text` from a file called `file_name` and expects a ConfigError
// whose message contains the file name, `key` and `value`.
ConfigError expect_error(const std::string& file_name, const std::string& text,
                         const std::string& key, const std::string& value) {
  const std::string path = write_file(file_name, text);
  try {
    load_material_file(path);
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

void expect_same(const Material& a, const Material& b) {
  EXPECT_EQ(a.name, b.name);
  EXPECT_EQ(a.linear_density_kg_per_m, b.linear_density_kg_per_m);
  EXPECT_EQ(a.youngs_modulus_Pa, b.youngs_modulus_Pa);
  EXPECT_EQ(a.bending_stiffness_N_m2, b.bending_stiffness_N_m2);
  EXPECT_EQ(a.jamming_angle_rad, b.jamming_angle_rad);
  EXPECT_EQ(a.jamming_factor, b.jamming_factor);
  EXPECT_EQ(a.wrapping_stiffness_N, b.wrapping_stiffness_N);
  EXPECT_EQ(a.wrapping_rest_angle_rad, b.wrapping_rest_angle_rad);
  EXPECT_EQ(a.stitch_length_stiffness_N, b.stitch_length_stiffness_N);
  EXPECT_EQ(a.loop_contact_stiffness_N, b.loop_contact_stiffness_N);
  EXPECT_EQ(a.friction_stiffness_N_per_m, b.friction_stiffness_N_per_m);
  EXPECT_EQ(a.friction_coefficient, b.friction_coefficient);
  EXPECT_EQ(a.rayleigh_alpha_per_s, b.rayleigh_alpha_per_s);
  EXPECT_EQ(a.rayleigh_beta_s, b.rayleigh_beta_s);
  EXPECT_EQ(a.gravity_m_per_s2, b.gravity_m_per_s2);
  EXPECT_EQ(a.wrapping_degenerate_floor, b.wrapping_degenerate_floor);
  EXPECT_EQ(a.yarn_contact_stiffness_N, b.yarn_contact_stiffness_N);
}

// A complete, valid [material] table with one line replaced or dropped.
std::string full_material(const std::string& replace_key = "", const std::string& line = "") {
  const std::vector<std::pair<std::string, std::string>> keys = {
      {"linear_density_kg_per_m", "5e-4"},   {"youngs_modulus_Pa", "1e7"},
      {"bending_stiffness_N_m2", "1.767e-9"}, {"jamming_angle_rad", "1.5"},
      {"jamming_factor", "10"},              {"wrapping_stiffness_N", "1e-2"},
      {"wrapping_rest_angle_rad", "1.5"},    {"stitch_length_stiffness_N", "10"},
      {"loop_contact_stiffness_N", "1"},     {"friction_stiffness_N_per_m", "1e3"},
      {"friction_coefficient", "0.3"},       {"rayleigh_alpha_per_s", "10"},
      {"rayleigh_beta_s", "0.01"},           {"gravity_m_per_s2", "[0, -9.81, 0]"},
  };
  std::string text = "[material]\n";
  for (const auto& [k, v] : keys) {
    if (k == replace_key)
      text += line.empty() ? "" : line + "\n";
    else
      text += k + " = " + v + "\n";
  }
  return text;
}

TEST(MaterialValidate, DefaultsAndPresetsAreValid) {
  EXPECT_EQ(Material{}.validate(), "");
  for (const auto& name : preset_names()) EXPECT_EQ(preset(name).material.validate(), "") << name;
}

TEST(MaterialValidate, NamesTheFirstBadField) {
  Material m;
  m.youngs_modulus_Pa = -1;
  EXPECT_EQ(m.validate(), "youngs_modulus_Pa: must be positive (got -1.0)");
  m = Material{};
  m.friction_coefficient = -0.1;
  EXPECT_TRUE(contains(m.validate(), "friction_coefficient: must be non-negative"));
  m = Material{};
  m.friction_coefficient = 0;  // frictionless is allowed
  m.rayleigh_alpha_per_s = 0;
  m.rayleigh_beta_s = 0;
  EXPECT_EQ(m.validate(), "");
  m = Material{};
  m.jamming_factor = 0.5;
  EXPECT_TRUE(contains(m.validate(), "jamming_factor: must be at least 1 (got 0.5)"));
  m = Material{};
  m.jamming_angle_rad = std::numbers::pi;
  EXPECT_TRUE(contains(m.validate(), "jamming_angle_rad: must lie in (0, π)"));
  m = Material{};
  m.wrapping_rest_angle_rad = 0;
  EXPECT_TRUE(contains(m.validate(), "wrapping_rest_angle_rad"));
  m = Material{};
  m.bending_stiffness_N_m2 = NAN;
  EXPECT_EQ(m.validate(), "bending_stiffness_N_m2: must be finite (got nan)");
  m = Material{};
  m.gravity_m_per_s2.y() = INFINITY;
  EXPECT_EQ(m.validate(), "gravity_m_per_s2[1]: must be finite (got inf)");
  m = Material{};
  m.gravity_m_per_s2.y() = -1e200;  // finite, but the force scale would overflow
  EXPECT_TRUE(contains(m.validate(), "gravity_m_per_s2[1]: must be at most 1000 m/s² in magnitude"));
  m.gravity_m_per_s2.y() = -1e3;
  EXPECT_EQ(m.validate(), "");
  m = Material{};
  m.youngs_modulus_Pa = 1e300;
  EXPECT_TRUE(contains(m.validate(), "youngs_modulus_Pa: must be at most 1e13 Pa"));
  m.youngs_modulus_Pa = 1e10;  // the stiffest hard case
  EXPECT_EQ(m.validate(), "");
  m = Material{};
  m.loop_contact_stiffness_N = 0;
  EXPECT_TRUE(contains(m.validate(), "loop_contact_stiffness_N: must be positive"));
}

TEST(MaterialToml, RoundTripsExactly) {
  Material m;
  m.name = "odd \"quoted\" \\ name\twith ünïcode";
  m.linear_density_kg_per_m = 0.1 + 0.2;
  m.youngs_modulus_Pa = 1.0 / 3.0 * 1e7;
  m.bending_stiffness_N_m2 = std::nextafter(1.767e-9, 1.0);
  m.jamming_angle_rad = std::numbers::pi / 3;
  m.jamming_factor = 1;
  m.wrapping_stiffness_N = 1e-300;
  m.wrapping_rest_angle_rad = std::numbers::pi / 2;
  m.stitch_length_stiffness_N = 123456789.123456789;
  m.loop_contact_stiffness_N = 5e-324;  // smallest subnormal
  m.friction_stiffness_N_per_m = 1e300;
  m.friction_coefficient = 0;
  m.rayleigh_alpha_per_s = 7;
  m.rayleigh_beta_s = 2.0 / 7.0;
  m.gravity_m_per_s2 = Vec3(-0.0, -9.80665, 1e-17);
  ASSERT_EQ(m.validate(), "");
  const std::string text = m.to_toml();
  const Material back = parse_material_toml(text, "roundtrip.toml");
  expect_same(back, m);
  EXPECT_TRUE(std::signbit(back.gravity_m_per_s2.x()));
  EXPECT_EQ(back.to_toml(), text);
}

TEST(MaterialToml, PresetsRoundTrip) {
  for (const auto& name : preset_names()) {
    const Material m = preset(name).material;
    expect_same(parse_material_toml(m.to_toml(), name + ".toml"), m);
  }
}

TEST(MaterialToml, ReadsACompleteFile) {
  const Material m = load_material_file(kDataDir + "material_full.toml");
  EXPECT_EQ(m.name, "test wool");
  EXPECT_EQ(m.linear_density_kg_per_m, 6e-4);
  EXPECT_EQ(m.youngs_modulus_Pa, 2e7);
  EXPECT_EQ(m.bending_stiffness_N_m2, 2.5e-9);
  EXPECT_EQ(m.jamming_angle_rad, 1.2);
  EXPECT_EQ(m.jamming_factor, 5.0);
  EXPECT_EQ(m.wrapping_stiffness_N, 0.02);
  EXPECT_EQ(m.wrapping_rest_angle_rad, 1.4);
  EXPECT_EQ(m.stitch_length_stiffness_N, 12.5);
  EXPECT_EQ(m.loop_contact_stiffness_N, 2.0);
  EXPECT_EQ(m.friction_stiffness_N_per_m, 500.0);
  EXPECT_EQ(m.friction_coefficient, 0.25);
  EXPECT_EQ(m.rayleigh_alpha_per_s, 0.0);
  EXPECT_EQ(m.rayleigh_beta_s, 0.02);
  EXPECT_EQ(m.gravity_m_per_s2, Vec3(0, 0, -9.81));
}

TEST(MaterialToml, NameDefaultsToCustomWithoutPreset) {
  EXPECT_EQ(parse_material_toml(full_material(), "x.toml").name, "custom");
}

TEST(MaterialToml, PresetPlusOverride) {
  const Material m = load_material_file(kDataDir + "material_sweater_override.toml");
  Material expected = preset("sweater").material;
  expected.name = "stiffer sweater";
  expected.youngs_modulus_Pa = 2e7;
  expected.friction_coefficient = 0.5;
  expect_same(m, expected);
}

TEST(MaterialToml, PresetAloneGivesThePresetAndItsName) {
  const Material m = parse_material_toml("[material]\npreset = \"shirt\"\n", "shirt.toml");
  expect_same(m, preset("shirt").material);
  EXPECT_EQ(m.name, "shirt");
}

// wrapping_degenerate_floor is optional with or without a preset (default 0),
// round-trips, and must lie in [0, 1].
TEST(MaterialToml, WrappingDegenerateFloorIsOptionalAndChecked) {
  EXPECT_EQ(load_material_file(write_file("floorless.toml", full_material())).wrapping_degenerate_floor, 0.0);
  const Material m = parse_material_toml("[material]\npreset = \"sweater\"\nwrapping_degenerate_floor = 1\n", "f.toml");
  EXPECT_EQ(m.wrapping_degenerate_floor, 1.0);
  expect_same(parse_material_toml(m.to_toml(), "round.toml"), m);
  expect_error("floor.toml", full_material() + "wrapping_degenerate_floor = 1.5\n", "material.wrapping_degenerate_floor",
               "1.5");
  expect_error("floor_nan.toml", full_material() + "wrapping_degenerate_floor = nan\n",
               "material.wrapping_degenerate_floor", "nan");
}

// yarn_contact_stiffness_N is optional (default 0: no yarn contact),
// round-trips, and must be finite and non-negative.
TEST(MaterialToml, YarnContactStiffnessIsOptionalAndChecked) {
  EXPECT_EQ(load_material_file(write_file("contactless.toml", full_material())).yarn_contact_stiffness_N, 0.0);
  const Material m = parse_material_toml("[material]\npreset = \"sweater\"\nyarn_contact_stiffness_N = 10\n", "f.toml");
  EXPECT_EQ(m.yarn_contact_stiffness_N, 10.0);
  expect_same(parse_material_toml(m.to_toml(), "round.toml"), m);
  expect_error("contact.toml", full_material() + "yarn_contact_stiffness_N = -1\n", "material.yarn_contact_stiffness_N",
               "-1");
  expect_error("contact_inf.toml", full_material() + "yarn_contact_stiffness_N = inf\n",
               "material.yarn_contact_stiffness_N", "inf");
}

TEST(MaterialToml, IgnoresOtherTopLevelTables) {
  const Material m = load_material_file(kDataDir + "scene_combined.toml");
  expect_same(m, preset("pullover").material);
}

// One test per kind of bad input.

TEST(MaterialErrors, UnknownKeySuggestsTheNearest) {
  const auto e = expect_error("typo.toml", full_material() + "youngs_modulus = 1e7\n",
                              "material.youngs_modulus", "1e+07");
  EXPECT_TRUE(contains(e.what(), "did you mean 'material.youngs_modulus_Pa'"));
  const auto e2 = expect_error("typo2.toml", full_material() + "frictoin_coefficient = 0.3\n",
                               "material.frictoin_coefficient", "0.3");
  EXPECT_TRUE(contains(e2.what(), "did you mean 'material.friction_coefficient'"));
}

TEST(MaterialErrors, UnknownKeyFarFromAnyListsTheKnownKeys) {
  const auto e = expect_error("colour.toml", full_material() + "colour = \"red\"\n",
                              "material.colour", "\"red\"");
  EXPECT_TRUE(contains(e.what(), "known keys:"));
  EXPECT_TRUE(contains(e.what(), "rayleigh_beta_s"));
}

TEST(MaterialErrors, UnknownSubTable) {
  expect_error("sub.toml", full_material() + "[material.extra]\nx = 1\n", "material.extra",
               "{ x = 1 }");
}

TEST(MaterialErrors, MissingKeyWithoutPreset) {
  const auto e = expect_error("missing.toml", full_material("wrapping_stiffness_N"),
                              "material.wrapping_stiffness_N", "");
  EXPECT_TRUE(contains(e.what(), "missing"));
  expect_error("missing_g.toml", full_material("gravity_m_per_s2"), "material.gravity_m_per_s2",
               "");
}

TEST(MaterialErrors, MissingTable) {
  const auto e = expect_error("no_table.toml", "[swatch]\ncourses = 3\n", "material", "");
  EXPECT_TRUE(contains(e.what(), "missing [material] table"));
  expect_error("not_table.toml", "material = 3\n", "material", "3");
}

TEST(MaterialErrors, StringForANumber) {
  const auto e = expect_error("type.toml",
                              full_material("youngs_modulus_Pa", "youngs_modulus_Pa = \"1e7\""),
                              "material.youngs_modulus_Pa", "\"1e7\"");
  EXPECT_TRUE(contains(e.what(), "must be a number"));
  expect_error("bool.toml", full_material("jamming_factor", "jamming_factor = true"),
               "material.jamming_factor", "true");
  expect_error("name.toml", full_material() + "name = 3\n", "material.name", "3");
}

TEST(MaterialErrors, GravityArrayOfWrongLength) {
  const auto e = expect_error("gravity.toml",
                              full_material("gravity_m_per_s2", "gravity_m_per_s2 = [0, -9.81]"),
                              "material.gravity_m_per_s2", "[0, -9.81]");
  EXPECT_TRUE(contains(e.what(), "array of 3 numbers"));
  expect_error("gravity_scalar.toml",
               full_material("gravity_m_per_s2", "gravity_m_per_s2 = -9.81"),
               "material.gravity_m_per_s2", "-9.81");
  expect_error("gravity_elem.toml",
               full_material("gravity_m_per_s2", "gravity_m_per_s2 = [0, \"down\", 0]"),
               "material.gravity_m_per_s2[1]", "\"down\"");
}

TEST(MaterialErrors, NanAndInfLiterals) {
  expect_error("nan.toml", full_material("rayleigh_beta_s", "rayleigh_beta_s = nan"),
               "material.rayleigh_beta_s", "nan");
  expect_error("inf.toml", full_material("youngs_modulus_Pa", "youngs_modulus_Pa = -inf"),
               "material.youngs_modulus_Pa", "-inf");
  const auto e = expect_error(
      "gravity_inf.toml", full_material("gravity_m_per_s2", "gravity_m_per_s2 = [0, +inf, 0]"),
      "material.gravity_m_per_s2[1]", "inf");
  EXPECT_TRUE(contains(e.what(), "finite"));
}

TEST(MaterialErrors, OutOfRange) {
  const auto e = expect_error(
      "negative.toml", full_material("bending_stiffness_N_m2", "bending_stiffness_N_m2 = -1e-9"),
      "material.bending_stiffness_N_m2", "-1e-09");
  EXPECT_TRUE(contains(e.what(), "must be positive"));
  expect_error("mu.toml", full_material("friction_coefficient", "friction_coefficient = -1"),
               "material.friction_coefficient", "-1");
  expect_error("cj.toml", full_material("jamming_factor", "jamming_factor = 0.5"),
               "material.jamming_factor", "0.5");
  expect_error("angle.toml", full_material("jamming_angle_rad", "jamming_angle_rad = 3.5"),
               "material.jamming_angle_rad", "3.5");
  // With a preset too: overrides are checked.
  expect_error("preset_negative.toml",
               "[material]\npreset = \"sweater\"\nrayleigh_alpha_per_s = -10\n",
               "material.rayleigh_alpha_per_s", "-10");
}

TEST(MaterialErrors, SyntaxErrorReportsLineAndColumn) {
  const auto e = expect_error(
      "syntax.toml", "[material]\npreset = \"sweater\"\nyoungs_modulus_Pa = 1e7x\n", "material",
      "youngs_modulus_Pa = 1e7x");
  EXPECT_TRUE(contains(e.what(), "syntax.toml:3:"));
  EXPECT_TRUE(contains(e.what(), "TOML syntax error"));
  // A duplicate key is a TOML error too.
  const auto e2 = expect_error("duplicate.toml",
                               "[material]\npreset = \"sweater\"\npreset = \"shirt\"\n", "material",
                               "preset = \"shirt\"");
  EXPECT_TRUE(contains(e2.what(), "duplicate.toml:3:"));
}

TEST(MaterialErrors, MissingFileNamesThePath) {
  const std::string path = kDataDir + "no_such_material.toml";
  try {
    load_material_file(path);
    FAIL() << "no ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_TRUE(contains(e.what(), path));
    EXPECT_TRUE(contains(e.what(), "not found"));
    EXPECT_EQ(e.source(), path);
  }
}

TEST(MaterialErrors, UnknownPresetListsTheKnownOnes) {
  const auto e = expect_error("preset.toml", "[material]\npreset = \"jumper\"\n", "material.preset",
                              "jumper");
  EXPECT_TRUE(contains(e.what(), "sweater, shirt, pullover"));
  expect_error("preset_type.toml", "[material]\npreset = 1\n", "material.preset", "1");
}

TEST(MaterialErrors, ErrorAccessorsCarryTheParts) {
  try {
    parse_material_toml(full_material("youngs_modulus_Pa", "youngs_modulus_Pa = 0"), "inline");
    FAIL() << "no ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.source(), "inline");
    EXPECT_EQ(e.key(), "material.youngs_modulus_Pa");
    EXPECT_EQ(e.value(), "0");
  }
}

}  // namespace
}  // namespace knitcal
