// A swatch's pattern, size and loop geometry, and its TOML format.
//
// File format: a [swatch] table with
//   preset                  optional string; base for the geometry keys
//   pattern                 string (parse_pattern); default "garter" with a preset
//   courses, wales          integers ≥ 2; default 20 with a preset
//   loop_width_m  | loop_width_mm     exactly one (or neither, with a preset)
//   loop_height_m | loop_height_mm    exactly one (or neither, with a preset)
//   yarn_radius_m | yarn_radius_mm    exactly one (or neither, with a preset)
//   yarn_length_per_stitch_m | _mm    optional, at most one
//   loop_shape = [[x,y,z] × 4]  or  loop_shape_file = "path"   optional, at most one;
//     the path is relative to the folder of the swatch file.
// Other top-level tables are ignored (a scene file may hold several);
// unknown keys inside [swatch] are errors.
#include "sim/swatch_spec.hpp"

#include <algorithm>
#include <climits>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <vector>

#include "sim/errors.hpp"
#include "sim/presets.hpp"
#include "sim/toml_util.hpp"

namespace knitcal {
namespace {

using toml_util::FieldIssue;
using toml_util::format_double;
using toml_util::format_vec3;

// Head nodes closer than this (in LoopShape's relative units) count as
// coincident: the contact segment between them would be degenerate.
constexpr double kCoincidentTolerance = 1e-9;

std::optional<FieldIssue> loop_shape_issue(const LoopShape& shape, const std::string& name) {
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 3; ++j)
      if (!std::isfinite(shape.head[i][j]))
        return FieldIssue{name + "[" + std::to_string(i) + "][" + std::to_string(j) + "]",
                          "must be finite", format_double(shape.head[i][j])};
  for (int first : {0, 2}) {
    const Vec3& a = shape.head[first];
    const Vec3& b = shape.head[first + 1];
    if ((a - b).norm() <= kCoincidentTolerance)
      return FieldIssue{name,
                        "H" + std::to_string(first + 1) + " and H" + std::to_string(first + 2) +
                            " coincide, so their stitch contact is degenerate",
                        format_vec3(a) + " and " + format_vec3(b)};
  }
  return std::nullopt;
}

std::optional<FieldIssue> positive_finite(const std::string& key, double x) {
  if (std::isfinite(x) && x > 0) return std::nullopt;
  return FieldIssue{key, "must be positive and finite", format_double(x)};
}

std::optional<FieldIssue> first_issue(const SwatchSpec& s) {
  if (s.pattern.kind == PatternKind::Rib && s.pattern.rib_k < 1)
    return FieldIssue{"pattern", "rib k must be at least 1", std::to_string(s.pattern.rib_k)};
  if (s.courses < 2) return FieldIssue{"courses", "must be at least 2", std::to_string(s.courses)};
  if (s.wales < 2) return FieldIssue{"wales", "must be at least 2", std::to_string(s.wales)};
  if (static_cast<long long>(s.courses) * s.wales > SwatchSpec::kMaxLoops)
    return FieldIssue{"courses", "courses × wales must be at most " + std::to_string(SwatchSpec::kMaxLoops) +
                                     " loops (wales = " + std::to_string(s.wales) + ")",
                      std::to_string(s.courses)};
  if (auto i = positive_finite("loop_width_m", s.loop_width_m)) return i;
  if (auto i = positive_finite("loop_height_m", s.loop_height_m)) return i;
  if (auto i = positive_finite("yarn_radius_m", s.yarn_radius_m)) return i;
  if (s.yarn_length_per_stitch_m)
    if (auto i = positive_finite("yarn_length_per_stitch_m", *s.yarn_length_per_stitch_m)) return i;
  return loop_shape_issue(s.loop_shape, "loop_shape");
}

// Physical bounds on the geometry a swatch file gives. They hold for the
// file, not for every SwatchSpec: rest-shape compensation may shrink the
// loops of a spec built from a valid file.
//
//  * A loop is at least kMinLoopSize across: no yarn is thinner than its
//    fibres (~10 µm), and a loop holds at least two yarn legs.
//  * The yarn's diameter 2r is at most the loop width and the loop height:
//    every part of the layout has a copy in the neighbouring wale one loop
//    width away and in the neighbouring course about one loop height away,
//    and centrelines closer than 2r are yarns inside each other.
//  * A stitch's yarn at least reaches the next wale (one loop width along
//    the course) and, to interlock with the course above, climbs about one
//    loop height and comes back down: even a yarn of no thickness needs
//    √(w² + (2h)²) per stitch.
constexpr double kMinLoopSize = 1e-5;  // m
struct GeometryIssue {
  std::string base;  // key without its _m / _mm
  std::string problem;
};
std::optional<GeometryIssue> geometry_issue(const SwatchSpec& s) {
  auto mm = [](double m) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.4g mm", m * 1e3);
    return std::string(buf);
  };
  for (const auto& [base, v] : {std::pair<const char*, double>{"loop_width", s.loop_width_m},
                                {"loop_height", s.loop_height_m}})
    if (v < kMinLoopSize)
      return GeometryIssue{base, "must be at least " + mm(kMinLoopSize) +
                                     " (a loop holds two yarn legs, and no yarn is thinner than its fibres)"};
  const double pitch = std::min(s.loop_width_m, s.loop_height_m);
  if (2 * s.yarn_radius_m > pitch * (1 + 1e-12))
    return GeometryIssue{
        "yarn_radius",
        "the yarn diameter " + mm(2 * s.yarn_radius_m) + " exceeds the loop " +
            (s.loop_width_m <= s.loop_height_m ? "width " + mm(s.loop_width_m) : "height " + mm(s.loop_height_m)) +
            ": neighbouring loops' yarns would lie inside each other; the radius must be at most " + mm(pitch / 2)};
  if (s.yarn_length_per_stitch_m) {
    const double least = std::hypot(s.loop_width_m, 2 * s.loop_height_m);
    if (*s.yarn_length_per_stitch_m < least)
      return GeometryIssue{"yarn_length_per_stitch",
                           "must be at least √(w² + (2h)²) = " + mm(least) + " for loops of " +
                               mm(s.loop_width_m) + " × " + mm(s.loop_height_m) +
                               " (a stitch's yarn reaches the next wale and climbs into the course above and "
                               "back)"};
  }
  return std::nullopt;
}

std::string loop_shape_array(const LoopShape& shape) {
  std::string out = "[\n";
  for (const auto& h : shape.head) out += "  " + format_vec3(h) + ",\n";
  return out + "]";
}

// A length given as `<base>_m` or `<base>_mm` (exactly one of them).
std::optional<double> read_length(const toml_util::TableReader& r, const std::string& base) {
  const std::string key_m = base + "_m", key_mm = base + "_mm";
  if (r.has(key_m) && r.has(key_mm))
    r.fail(key_mm, toml_util::render(*r.node(key_mm)),
           "give either '" + r.full_key(key_m) + "' or '" + r.full_key(key_mm) + "', not both");
  const std::string& key = r.has(key_mm) ? key_mm : key_m;
  const auto x = r.number(key);
  if (!x) return std::nullopt;
  if (!(*x > 0)) r.fail(key, toml_util::render(*r.node(key)), "must be positive");
  // Division (not × 1e-3) is correctly rounded: 3 mm reads as exactly 3e-3.
  return key == key_mm ? *x / 1000.0 : *x;
}

int read_count(const toml_util::TableReader& r, const std::string& key) {
  const auto n = r.integer(key);
  if (*n < 2 || *n > INT_MAX) r.fail(key, std::to_string(*n), "must be an integer ≥ 2");
  return static_cast<int>(*n);
}

const std::vector<std::string_view> kKnownKeys = {
    "preset",          "pattern",         "courses",
    "wales",           "loop_width_m",    "loop_width_mm",
    "loop_height_m",   "loop_height_mm",  "yarn_radius_m",
    "yarn_radius_mm",  "yarn_length_per_stitch_m", "yarn_length_per_stitch_mm",
    "loop_shape",      "loop_shape_file",
};

}  // namespace

std::string LoopShape::validate() const { return toml_util::describe(loop_shape_issue(*this, "head")); }

std::string SwatchSpec::validate() const { return toml_util::describe(first_issue(*this)); }

std::string SwatchSpec::to_toml() const {
  std::string out = "[swatch]\n";
  out += "pattern = " + toml_util::toml_string(pattern.name()) + "\n";
  out += "courses = " + std::to_string(courses) + "\n";
  out += "wales = " + std::to_string(wales) + "\n";
  out += "loop_width_m = " + format_double(loop_width_m) + "\n";
  out += "loop_height_m = " + format_double(loop_height_m) + "\n";
  out += "yarn_radius_m = " + format_double(yarn_radius_m) + "\n";
  if (yarn_length_per_stitch_m)
    out += "yarn_length_per_stitch_m = " + format_double(*yarn_length_per_stitch_m) + "\n";
  out += "loop_shape = " + loop_shape_array(loop_shape) + "\n";
  return out;
}

std::string loop_shape_to_toml(const LoopShape& shape) {
  return "# Loop shape: head nodes H1..H4; x in loop widths, y in loop heights, z in yarn radii.\n"
         "head = " +
         loop_shape_array(shape) + "\n";
}

SwatchSpec parse_swatch_toml(const std::string& text, const std::string& source) {
  const toml::table doc = toml_util::parse_document(text, source, "swatch");
  toml_util::TableReader r(toml_util::top_table(doc, source, "swatch"), source, "swatch");
  r.reject_unknown(kKnownKeys);

  SwatchSpec s;
  const auto preset_name = r.string("preset");
  if (preset_name) {
    const Preset p = preset(*preset_name, source, r.full_key("preset"));
    s.loop_width_m = p.loop_width_m;
    s.loop_height_m = p.loop_height_m;
    s.yarn_radius_m = p.yarn_radius_m;
    s.pattern = Pattern{PatternKind::Garter, 1};
    s.courses = 20;
    s.wales = 20;
  }
  auto required = [&](std::string_view key) {
    if (!preset_name) r.missing(key);
  };
  auto required_length = [&](const std::string& base) {
    if (!preset_name)
      r.fail(base + "_m", "",
             "required key is missing (give '" + r.full_key(base + "_m") + "' or '" +
                 r.full_key(base + "_mm") + "', or a preset)");
  };

  if (auto name = r.string("pattern"))
    s.pattern = parse_pattern(*name, source, r.full_key("pattern"));
  else
    required("pattern");
  if (r.has("courses")) s.courses = read_count(r, "courses"); else required("courses");
  if (r.has("wales")) s.wales = read_count(r, "wales"); else required("wales");
  if (auto x = read_length(r, "loop_width")) s.loop_width_m = *x; else required_length("loop_width");
  if (auto x = read_length(r, "loop_height")) s.loop_height_m = *x; else required_length("loop_height");
  if (auto x = read_length(r, "yarn_radius")) s.yarn_radius_m = *x; else required_length("yarn_radius");
  s.yarn_length_per_stitch_m = read_length(r, "yarn_length_per_stitch");

  if (r.has("loop_shape") && r.has("loop_shape_file"))
    r.fail("loop_shape_file", toml_util::render(*r.node("loop_shape_file")),
           "give either '" + r.full_key("loop_shape") + "' or '" + r.full_key("loop_shape_file") +
               "', not both");
  if (auto head = r.vec3x4("loop_shape")) {
    s.loop_shape.head = *head;
    if (auto issue = loop_shape_issue(s.loop_shape, "loop_shape"))
      r.fail(issue->field, issue->value, issue->problem);
  }
  if (auto file = r.string("loop_shape_file")) {
    namespace fs = std::filesystem;
    const fs::path resolved = fs::path(source).parent_path() / fs::path(*file);
    std::error_code ec;
    if (!fs::is_regular_file(resolved, ec))
      r.fail("loop_shape_file", toml_util::toml_string(*file),
             "no loop-shape file at '" + resolved.string() +
                 "' (the path is relative to the swatch file's folder)");
    s.loop_shape = load_loop_shape_file(resolved.string());
    s.loop_shape_file = resolved.string();
  }

  if (auto issue = first_issue(s)) {
    const toml::node* given = r.node(issue->field);
    r.fail(issue->field, given ? toml_util::render(*given) : issue->value, issue->problem);
  }
  if (auto issue = geometry_issue(s)) {
    // The key the file gave (_mm or _m), else the preset's value in m.
    const std::string key = issue->base + (r.has(issue->base + "_mm") ? "_mm" : "_m");
    std::string value;
    if (const toml::node* given = r.node(key)) value = toml_util::render(*given);
    else if (issue->base == "loop_width") value = format_double(s.loop_width_m) + " (the preset's)";
    else if (issue->base == "loop_height") value = format_double(s.loop_height_m) + " (the preset's)";
    else value = format_double(s.yarn_radius_m) + " (the preset's)";
    r.fail(key, value, issue->problem);
  }
  return s;
}

SwatchSpec load_swatch_file(const std::string& path) {
  return parse_swatch_toml(toml_util::read_text_file(path, "swatch"), path);
}

LoopShape load_loop_shape_file(const std::string& path) {
  const std::string text = toml_util::read_text_file(path, "head");
  const toml::table doc = toml_util::parse_document(text, path, "head");
  toml_util::TableReader r(doc, path, "");
  r.reject_unknown({"head"});
  LoopShape shape;
  if (auto head = r.vec3x4("head"))
    shape.head = *head;
  else
    r.missing("head");
  if (auto issue = loop_shape_issue(shape, "head")) r.fail(issue->field, issue->value, issue->problem);
  return shape;
}

}  // namespace knitcal
