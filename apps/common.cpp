#include "apps/common.hpp"

#include <exception>
#include <filesystem>
#include <iostream>
#include <new>

#include "sim/errors.hpp"
#include "sim/newton.hpp"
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
  if (static_cast<long long>(s.courses) * s.wales > SwatchSpec::kMaxLoops)
    throw ConfigError("--courses", "courses", std::to_string(s.courses),
                      "courses × wales must be at most " + std::to_string(SwatchSpec::kMaxLoops) +
                          " loops (wales = " + std::to_string(s.wales) + ")");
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

std::vector<std::string> SwatchFlags::inputs() const {
  std::vector<std::string> out;
  if (swatch_file) {
    out.push_back(*swatch_file);
    // The loop-shape file it names is read too. (A file that does not load
    // names no input here; spec() then reports it, before any output.)
    try {
      if (const SwatchSpec s = load_swatch_file(*swatch_file); !s.loop_shape_file.empty())
        out.push_back(s.loop_shape_file);
    } catch (const InputError&) {
    }
  }
  if (material_file) out.push_back(*material_file);
  return out;
}

namespace {

// Whether two paths name the same file (an existing one, or the same
// normalised path for one yet to be written).
bool same_file(const std::string& a, const std::string& b) {
  std::error_code ec, ea, eb;
  if (std::filesystem::equivalent(a, b, ec)) return true;
  const auto ca = std::filesystem::weakly_canonical(a, ea), cb = std::filesystem::weakly_canonical(b, eb);
  return !ea && !eb && ca == cb;
}

}  // namespace

void check_linear_forcing(double value) {
  NewtonOptions probe;
  probe.linear_forcing = value;
  const std::string e = probe.validate();  // "linear_forcing: problem (got value)"
  if (!e.empty()) throw ConfigError("--linear-forcing", "linear_forcing", "", e.substr(e.find(": ") + 2));
}

void check_outputs(const std::vector<std::pair<std::string, std::string>>& outputs,
                   const std::vector<std::string>& inputs) {
  for (size_t i = 0; i < outputs.size(); ++i) {
    const auto& [flag, path] = outputs[i];
    if (path.empty()) continue;
    const std::filesystem::path dir = std::filesystem::absolute(path).parent_path();
    if (!std::filesystem::is_directory(dir))
      throw InputError(flag + " " + path + ": cannot write: folder " + dir.string() + " does not exist");
    if (std::filesystem::is_directory(path))
      throw InputError(flag + " " + path + ": is a folder, not a file name");
    // Outputs are written under a temporary name and renamed into place,
    // which would replace a device or a pipe by a plain file.
    std::error_code ec;
    if (std::filesystem::exists(path, ec) && !std::filesystem::is_regular_file(path, ec))
      throw InputError(flag + " " + path +
                       ": exists and is not a regular file (a device, pipe or socket); knitcal writes its outputs "
                       "as new files and renames them into place, so name a file instead");
    for (const std::string& input : inputs)
      if (same_file(path, input))
        throw InputError(flag + " " + path + ": is also an input of this command; writing it would destroy " + input);
    for (size_t j = 0; j < i; ++j)
      if (!outputs[j].second.empty() && same_file(path, outputs[j].second))
        throw InputError(flag + " " + path + ": is also the " + outputs[j].first + " output");
  }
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
  } catch (const std::bad_alloc&) {
    std::cerr << "knitcal: error: out of memory (a smaller swatch or fewer frames needs less)\n";
    return 2;
  } catch (const std::exception& e) {
    // Anything else (a file-system failure, a library's error) is still an
    // error with a message and a non-zero exit, not an abort.
    std::cerr << "knitcal: error: " << e.what() << "\n";
    return 2;
  }
}

}  // namespace knitcal::app
