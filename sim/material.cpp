// Yarn material parameters (MODEL.md §3) and their TOML format.
//
// File format: a [material] table whose keys are the field names of
// Material (units in the names), plus `name` (string) and `preset` (string).
// Without `preset` every numeric key is required; with it the preset is the
// base and every key overrides it. Integers are accepted for floats. Other
// top-level tables in the same file are ignored here (a scene file may hold
// [material] next to [swatch]); unknown keys inside [material] are errors.
#include "sim/material.hpp"

#include <numbers>
#include <vector>

#include "sim/errors.hpp"
#include "sim/presets.hpp"
#include "sim/toml_util.hpp"

namespace knitcal {
namespace {

using toml_util::FieldIssue;
using toml_util::format_double;

// The scalar fields in declaration order, with their TOML keys (= names).
struct ScalarField {
  std::string_view key;
  double Material::*member;
};

constexpr ScalarField kScalars[] = {
    {"linear_density_kg_per_m", &Material::linear_density_kg_per_m},
    {"youngs_modulus_Pa", &Material::youngs_modulus_Pa},
    {"bending_stiffness_N_m2", &Material::bending_stiffness_N_m2},
    {"jamming_angle_rad", &Material::jamming_angle_rad},
    {"jamming_factor", &Material::jamming_factor},
    {"wrapping_stiffness_N", &Material::wrapping_stiffness_N},
    {"wrapping_rest_angle_rad", &Material::wrapping_rest_angle_rad},
    {"stitch_length_stiffness_N", &Material::stitch_length_stiffness_N},
    {"loop_contact_stiffness_N", &Material::loop_contact_stiffness_N},
    {"friction_stiffness_N_per_m", &Material::friction_stiffness_N_per_m},
    {"friction_coefficient", &Material::friction_coefficient},
    {"rayleigh_alpha_per_s", &Material::rayleigh_alpha_per_s},
    {"rayleigh_beta_s", &Material::rayleigh_beta_s},
};
constexpr std::string_view kGravityKey = "gravity_m_per_s2";
// Optional in files (a model option added after the material format; a
// file without it, preset or not, keeps the default 0).
constexpr std::string_view kWrappingFloorKey = "wrapping_degenerate_floor";
constexpr std::string_view kYarnContactKey = "yarn_contact_stiffness_N";

std::optional<FieldIssue> first_issue(const Material& m) {
  for (const auto& f : kScalars) {
    const double x = m.*f.member;
    if (!std::isfinite(x)) return FieldIssue{std::string(f.key), "must be finite", format_double(x)};
  }
  for (int i = 0; i < 3; ++i) {
    if (!std::isfinite(m.gravity_m_per_s2[i]))
      return FieldIssue{std::string(kGravityKey) + "[" + std::to_string(i) + "]", "must be finite",
                        format_double(m.gravity_m_per_s2[i])};
    // About 100 g: past it the weight is a typo (the force scale overflows
    // long before a float does).
    if (std::abs(m.gravity_m_per_s2[i]) > 1e3)
      return FieldIssue{std::string(kGravityKey) + "[" + std::to_string(i) + "]",
                        "must be at most 1000 m/s² in magnitude", format_double(m.gravity_m_per_s2[i])};
  }
  auto check = [](std::string_view key, double x, bool ok, const char* problem) {
    return ok ? std::nullopt
              : std::optional<FieldIssue>(FieldIssue{std::string(key), problem, format_double(x)});
  };
  auto positive = [&](std::string_view key, double x) { return check(key, x, x > 0, "must be positive"); };
  auto non_negative = [&](std::string_view key, double x) {
    return check(key, x, x >= 0, "must be non-negative");
  };
  auto open_angle = [&](std::string_view key, double x) {
    return check(key, x, x > 0 && x < std::numbers::pi, "must lie in (0, π)");
  };
  const std::optional<FieldIssue> issues[] = {
      positive("linear_density_kg_per_m", m.linear_density_kg_per_m),
      positive("youngs_modulus_Pa", m.youngs_modulus_Pa),
      // 1e13 Pa: 50 times steel's; a yarn's is 1e6–1e10.
      check("youngs_modulus_Pa", m.youngs_modulus_Pa, m.youngs_modulus_Pa <= 1e13, "must be at most 1e13 Pa"),
      positive("bending_stiffness_N_m2", m.bending_stiffness_N_m2),
      open_angle("jamming_angle_rad", m.jamming_angle_rad),
      check("jamming_factor", m.jamming_factor, m.jamming_factor >= 1, "must be at least 1"),
      positive("wrapping_stiffness_N", m.wrapping_stiffness_N),
      open_angle("wrapping_rest_angle_rad", m.wrapping_rest_angle_rad),
      check(kWrappingFloorKey, m.wrapping_degenerate_floor,
            m.wrapping_degenerate_floor >= 0 && m.wrapping_degenerate_floor <= 1, "must lie in [0, 1]"),
      positive("stitch_length_stiffness_N", m.stitch_length_stiffness_N),
      positive("loop_contact_stiffness_N", m.loop_contact_stiffness_N),
      check(kYarnContactKey, m.yarn_contact_stiffness_N,
            m.yarn_contact_stiffness_N >= 0 && std::isfinite(m.yarn_contact_stiffness_N),
            "must be finite and non-negative"),
      positive("friction_stiffness_N_per_m", m.friction_stiffness_N_per_m),
      non_negative("friction_coefficient", m.friction_coefficient),
      non_negative("rayleigh_alpha_per_s", m.rayleigh_alpha_per_s),
      non_negative("rayleigh_beta_s", m.rayleigh_beta_s),
  };
  for (const auto& issue : issues)
    if (issue) return issue;
  return std::nullopt;
}

std::vector<std::string_view> known_keys() {
  std::vector<std::string_view> keys = {"name", "preset"};
  for (const auto& f : kScalars) keys.push_back(f.key);
  keys.push_back(kGravityKey);
  keys.push_back(kWrappingFloorKey);
  keys.push_back(kYarnContactKey);
  return keys;
}

}  // namespace

std::string Material::validate() const { return toml_util::describe(first_issue(*this)); }

std::string Material::to_toml() const {
  std::string out = "[material]\n";
  out += "name = " + toml_util::toml_string(name) + "\n";
  for (const auto& f : kScalars) out += std::string(f.key) + " = " + format_double(this->*f.member) + "\n";
  out += std::string(kGravityKey) + " = " + toml_util::format_vec3(gravity_m_per_s2) + "\n";
  out += std::string(kWrappingFloorKey) + " = " + format_double(wrapping_degenerate_floor) + "\n";
  out += std::string(kYarnContactKey) + " = " + format_double(yarn_contact_stiffness_N) + "\n";
  return out;
}

Material parse_material_toml(const std::string& text, const std::string& source) {
  const toml::table doc = toml_util::parse_document(text, source, "material");
  toml_util::TableReader r(toml_util::top_table(doc, source, "material"), source, "material");
  r.reject_unknown(known_keys());

  Material m;
  const auto preset_name = r.string("preset");
  if (preset_name) m = preset(*preset_name, source, r.full_key("preset")).material;
  if (auto name = r.string("name")) m.name = *name;
  for (const auto& f : kScalars) {
    if (auto x = r.number(f.key))
      m.*f.member = *x;
    else if (!preset_name)
      r.missing(f.key);
  }
  if (auto g = r.vec3(kGravityKey))
    m.gravity_m_per_s2 = *g;
  else if (!preset_name)
    r.missing(kGravityKey);
  if (auto x = r.number(kWrappingFloorKey)) m.wrapping_degenerate_floor = *x;
  if (auto x = r.number(kYarnContactKey)) m.yarn_contact_stiffness_N = *x;

  if (auto issue = first_issue(m)) {
    const toml::node* given = r.node(issue->field);
    r.fail(issue->field, given ? toml_util::render(*given) : issue->value, issue->problem);
  }
  return m;
}

Material load_material_file(const std::string& path) {
  return parse_material_toml(toml_util::read_text_file(path, "material"), path);
}

}  // namespace knitcal
