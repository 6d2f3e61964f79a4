#include "apps/common.hpp"

#include <iostream>

#include "sim/errors.hpp"
#include "sim/presets.hpp"

namespace knitcal::app {

void SwatchFlags::add_to(CLI::App& cmd, bool with_effects) {
  cmd.add_option("--pattern", pattern,
                 "stockinette, garter, seed, rib1x1, rib2x2, ribKxK (default garter)");
  cmd.add_option("--courses", courses, "rows of loops (default 20)");
  cmd.add_option("--wales", wales, "columns of loops (default 20)");
  cmd.add_option("--preset", preset, "material and geometry preset: sweater, shirt, pullover");
  cmd.add_option("--material", material_file, "material TOML file ([material] table)");
  cmd.add_option("--swatch", swatch_file, "swatch TOML file ([swatch] table)");
  if (with_effects)
    cmd.add_option("--effects", effects_spec,
                   "effects to add/remove, e.g. '-sliding,+gravity', or a plain list");
  cmd.add_flag("--json", json, "print the figures as one JSON object on stdout");
}

SwatchSpec SwatchFlags::spec() const {
  SwatchSpec s;
  if (swatch_file) {
    s = load_swatch_file(*swatch_file);
  } else {
    const Preset p = knitcal::preset(preset.value_or("sweater"), "--preset", "preset");
    s.loop_width_m = p.loop_width_m;
    s.loop_height_m = p.loop_height_m;
    s.yarn_radius_m = p.yarn_radius_m;
  }
  if (pattern) s.pattern = parse_pattern(*pattern, "--pattern", "pattern");
  if (courses) s.courses = *courses;
  if (wales) s.wales = *wales;
  if (s.courses < 2) throw ConfigError("--courses", "courses", std::to_string(s.courses), "must be at least 2");
  if (s.wales < 2) throw ConfigError("--wales", "wales", std::to_string(s.wales), "must be at least 2");
  return s;
}

Material SwatchFlags::material() const {
  if (material_file && preset)
    throw ConfigError("--material", "material", *material_file,
                      "give either --material or --preset, not both");
  if (material_file) return load_material_file(*material_file);
  return knitcal::preset(preset.value_or("sweater"), "--preset", "preset").material;
}

Effects SwatchFlags::effects(const Effects& base) const {
  Effects e = base;
  if (effects_spec) e.apply(*effects_spec, "--effects", "effects");
  return e;
}

int guarded(const std::function<int()>& body) {
  try {
    return body();
  } catch (const InputError& e) {
    std::cerr << "knitcal: error: " << e.what() << "\n";
    return 2;
  } catch (const NumericalError& e) {
    std::cerr << "knitcal: numerical failure: " << e.what() << "\n";
    return 3;
  }
}

}  // namespace knitcal::app
