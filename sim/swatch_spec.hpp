#pragma once
// A swatch: pattern, size, loop geometry, yarn radius, loop shape; and its TOML format.
#include <array>
#include <optional>
#include <string>

#include "sim/pattern.hpp"
#include "sim/types.hpp"

namespace knitcal {

// Relative positions of a loop's four head nodes H1..H4 (MODEL.md §2), for
// the case where the stitch above is a knit: x in units of loop width, y in
// units of loop height (relative to the loop's base), z in units of yarn
// radius. A purl stitch above mirrors z. Data, so that rest-shape
// compensation can replace it.
struct LoopShape {
  std::array<Vec3, 4> head = {Vec3(-0.125, 0.875, -0.5), Vec3(-0.375, 1.125, 0.5),
                              Vec3(0.375, 1.125, 0.5), Vec3(0.125, 0.875, -0.5)};
  std::string validate() const;
};

struct SwatchSpec {
  // The most loops (courses × wales) a swatch may have: about 20 M unknowns,
  // several times what this machine's memory holds (the 56 K-loop sweater
  // takes 5 GB), so a larger count is a typo, not a run.
  static constexpr long long kMaxLoops = 1000000;
  Pattern pattern;
  int courses = 20;  // rows of loops (wale direction)
  int wales = 20;    // columns of loops (course direction)
  double loop_width_m = 3e-3;   // course spacing
  double loop_height_m = 3e-3;  // wale spacing
  double yarn_radius_m = 0.75e-3;
  // When set, the material lengths of a loop's segments are scaled to sum to it.
  std::optional<double> yarn_length_per_stitch_m;
  LoopShape loop_shape;
  // The file loop_shape was read from (loop_shape_file, resolved), or empty:
  // an input that a command's outputs must not overwrite.
  std::string loop_shape_file;

  std::string validate() const;
  std::string to_toml() const;
};

// Reads a [swatch] table (keys: pattern, courses, wales, loop_width_m or
// loop_width_mm, loop_height_m or loop_height_mm, yarn_radius_m or
// yarn_radius_mm, optional yarn_length_per_stitch_m / _mm, optional
// loop_shape = [[x,y,z] × 4] or loop_shape_file = "path"). A key
// `preset = "NAME"` takes the preset's geometry as the base. Errors throw
// ConfigError naming the file, key and value.
SwatchSpec load_swatch_file(const std::string& path);
SwatchSpec parse_swatch_toml(const std::string& text, const std::string& source);

// Reads a loop-shape file: a TOML file with `head = [[x,y,z] × 4]` in the
// units of LoopShape (written by the relax protocol).
LoopShape load_loop_shape_file(const std::string& path);
// The text of such a file (`head = [...]`, full precision); round-trips.
std::string loop_shape_to_toml(const LoopShape& shape);

}  // namespace knitcal
