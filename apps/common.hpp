#pragma once
// Flags shared by every command that builds a swatch: --pattern, --courses,
// --wales, --preset / --material, --swatch, --effects.
#include <functional>
#include <optional>
#include <string>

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
};

// Runs a command body, turning knitcal errors into a message on stderr and
// exit code 2 (bad input) or 3 (numerical failure).
int guarded(const std::function<int()>& body);

}  // namespace knitcal::app
