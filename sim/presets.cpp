// The paper's Table 1 presets (MODEL.md §3). The paper gives bending as
// "kb = BπR²"; MODEL.md converts it to the rigidity k_b = EI numerically and
// those numbers are used here as they stand. ρ is not in the paper (5e-4 kg/m).
// Loop height equals loop width; every other field keeps Material's default.
#include "sim/presets.hpp"

#include "sim/errors.hpp"

namespace knitcal {
namespace {

struct PresetRow {
  const char* name;
  double loop_width_m;
  double yarn_radius_m;
  double bending_stiffness_N_m2;
  double rayleigh_alpha_per_s;
  double rayleigh_beta_s;
};

constexpr PresetRow kTable[] = {
    {"sweater", 3e-3, 0.75e-3, 1.767e-9, 10.0, 0.01},
    {"shirt", 1e-3, 0.25e-3, 5.890e-11, 2.0, 0.1},
    {"pullover", 6e-3, 1.5e-3, 2.121e-9, 5.0, 0.01},
};

Preset make(const PresetRow& row) {
  Preset p;
  p.material = Material{};
  p.material.name = row.name;
  p.material.linear_density_kg_per_m = 5e-4;
  p.material.youngs_modulus_Pa = 1e7;
  p.material.bending_stiffness_N_m2 = row.bending_stiffness_N_m2;
  p.material.wrapping_stiffness_N = 1e-2;
  p.material.friction_coefficient = 0.3;
  p.material.rayleigh_alpha_per_s = row.rayleigh_alpha_per_s;
  p.material.rayleigh_beta_s = row.rayleigh_beta_s;
  p.loop_width_m = row.loop_width_m;
  p.loop_height_m = row.loop_width_m;
  p.yarn_radius_m = row.yarn_radius_m;
  return p;
}

}  // namespace

Preset preset(const std::string& name, const std::string& source, const std::string& key) {
  for (const auto& row : kTable)
    if (name == row.name) return make(row);
  std::string known;
  for (const auto& n : preset_names()) known += (known.empty() ? "" : ", ") + n;
  throw ConfigError(source, key, name, "unknown preset; known presets: " + known);
}

std::vector<std::string> preset_names() {
  std::vector<std::string> names;
  for (const auto& row : kTable) names.emplace_back(row.name);
  return names;
}

SwatchSpec preset_swatch(const std::string& preset_name, const std::string& pattern, int courses,
                         int wales) {
  const Preset p = preset(preset_name);
  SwatchSpec s;
  s.pattern = parse_pattern(pattern);
  s.courses = courses;
  s.wales = wales;
  s.loop_width_m = p.loop_width_m;
  s.loop_height_m = p.loop_height_m;
  s.yarn_radius_m = p.yarn_radius_m;
  return s;
}

}  // namespace knitcal
