#pragma once
// The paper's Table 1 presets (MODEL.md §3): sweater, shirt, pullover.
#include <string>
#include <vector>

#include "sim/material.hpp"
#include "sim/swatch_spec.hpp"

namespace knitcal {

struct Preset {
  Material material;
  double loop_width_m;
  double loop_height_m;
  double yarn_radius_m;
};

// Throws ConfigError(source, key, name, ...) for an unknown name.
Preset preset(const std::string& name, const std::string& source = "preset",
              const std::string& key = "preset");
std::vector<std::string> preset_names();

// A swatch with a preset's geometry (loop width, height, yarn radius).
SwatchSpec preset_swatch(const std::string& preset_name, const std::string& pattern, int courses,
                         int wales);

}  // namespace knitcal
