#pragma once
// Flags shared by every command that builds a swatch: --pattern, --courses,
// --wales, --preset / --material, --swatch, --effects.
#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <CLI/CLI.hpp>

#include "sim/effects.hpp"
#include "sim/material.hpp"
#include "sim/swatch_spec.hpp"

namespace knitcal::app {

struct SwatchFlags {
  std::optional<std::string> pattern;
  std::optional<int> courses, wales;
  std::optional<std::string> preset, material_file, swatch_file, effects_spec;
  bool json = false;

  void add_to(CLI::App& cmd, bool with_effects = true);
  // The swatch spec, material and effects the flags describe (files first,
  // then flag overrides). Throws ConfigError / InputError.
  SwatchSpec spec() const;
  Material material() const;
  Effects effects(const Effects& base = Effects::all()) const;

  // The files the flags read (--swatch, --material), for check_outputs.
  std::vector<std::string> inputs() const;
};

// Checks, before any work, that every non-empty output path can be written
// and destroys nothing: its folder exists, it is not a folder, no two
// outputs are the same file, and none is one of the input files (which the
// run would otherwise overwrite). `outputs` pairs each path with the flag
// that gave it. Throws InputError naming the flag and the path.
void check_outputs(const std::vector<std::pair<std::string, std::string>>& outputs,
                   const std::vector<std::string>& inputs);

// Refuses a --linear-forcing value NewtonOptions would refuse, naming the
// flag (simulate, bench step).
void check_linear_forcing(double value);

// Runs a command body, turning knitcal errors into a message on stderr and
// exit code 2 (bad input) or 3 (numerical failure); any other exception is
// reported as an error (exit 2), not an abort.
int guarded(const std::function<int()>& body);

}  // namespace knitcal::app
