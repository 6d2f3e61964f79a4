// The presets against MODEL.md §3's table (the paper's Table 1).
#include "sim/presets.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <string>

#include "sim/errors.hpp"

namespace knitcal {
namespace {

struct Row {
  std::string name;
  double loop_width_m, yarn_radius_m, k_b, alpha, beta;
};

const Row kTable[] = {
    {"sweater", 3e-3, 0.75e-3, 1.767e-9, 10, 0.01},
    {"shirt", 1e-3, 0.25e-3, 5.890e-11, 2, 0.1},
    {"pullover", 6e-3, 1.5e-3, 2.121e-9, 5, 0.01},
};

TEST(Presets, NamesInTableOrder) {
  EXPECT_EQ(preset_names(), (std::vector<std::string>{"sweater", "shirt", "pullover"}));
}

TEST(Presets, MatchTheTable) {
  const Material defaults;
  for (const auto& row : kTable) {
    SCOPED_TRACE(row.name);
    const Preset p = preset(row.name);
    EXPECT_EQ(p.loop_width_m, row.loop_width_m);
    EXPECT_EQ(p.loop_height_m, row.loop_width_m);
    EXPECT_EQ(p.yarn_radius_m, row.yarn_radius_m);
    const Material& m = p.material;
    EXPECT_EQ(m.name, row.name);
    EXPECT_EQ(m.bending_stiffness_N_m2, row.k_b);
    EXPECT_EQ(m.rayleigh_alpha_per_s, row.alpha);
    EXPECT_EQ(m.rayleigh_beta_s, row.beta);
    EXPECT_EQ(m.youngs_modulus_Pa, 1e7);
    EXPECT_EQ(m.wrapping_stiffness_N, 1e-2);
    EXPECT_EQ(m.friction_coefficient, 0.3);
    EXPECT_EQ(m.linear_density_kg_per_m, 5e-4);
    // Not in the table: Material's defaults.
    EXPECT_EQ(m.jamming_angle_rad, defaults.jamming_angle_rad);
    EXPECT_EQ(m.jamming_factor, defaults.jamming_factor);
    EXPECT_EQ(m.wrapping_rest_angle_rad, defaults.wrapping_rest_angle_rad);
    EXPECT_EQ(m.stitch_length_stiffness_N, defaults.stitch_length_stiffness_N);
    EXPECT_EQ(m.loop_contact_stiffness_N, defaults.loop_contact_stiffness_N);
    EXPECT_EQ(m.friction_stiffness_N_per_m, defaults.friction_stiffness_N_per_m);
    EXPECT_EQ(m.gravity_m_per_s2, defaults.gravity_m_per_s2);
    EXPECT_EQ(m.validate(), "");
  }
}

// MODEL.md: k_b = B·π·R² (R in m) with the paper's B; the table's rounding
// to four digits must be consistent with that (B = 1e-3 for sweater, 3e-4 else).
TEST(Presets, BendingStiffnessIsBTimesPiRSquared) {
  const double B[] = {1e-3, 3e-4, 3e-4};
  for (int i = 0; i < 3; ++i) {
    const Preset p = preset(kTable[i].name);
    const double r = p.yarn_radius_m;
    EXPECT_NEAR(p.material.bending_stiffness_N_m2, B[i] * std::numbers::pi * r * r,
                1e-3 * p.material.bending_stiffness_N_m2)
        << kTable[i].name;
  }
}

TEST(Presets, UnknownNameListsTheKnownOnes) {
  try {
    preset("cardigan", "scene.toml", "material.preset");
    FAIL() << "no ConfigError";
  } catch (const ConfigError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("scene.toml"), std::string::npos) << what;
    EXPECT_NE(what.find("material.preset"), std::string::npos) << what;
    EXPECT_NE(what.find("cardigan"), std::string::npos) << what;
    EXPECT_NE(what.find("sweater, shirt, pullover"), std::string::npos) << what;
  }
  EXPECT_THROW(preset("Sweater"), ConfigError);
}

}  // namespace
}  // namespace knitcal
