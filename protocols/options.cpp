// Protocol options: names, validation, the [protocol] TOML table and
// `--set key=value`. One table of keys drives all three, so a key that a
// file accepts is a key --set accepts, with the same checks.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>

#include <toml++/toml.h>

#include "protocols/protocol.hpp"
#include "sim/errors.hpp"
#include "sim/newton.hpp"
#include "sim/toml_util.hpp"

namespace knitcal {

ProtocolKind parse_protocol(const std::string& name, const std::string& source, const std::string& key) {
  if (name == "tensile") return ProtocolKind::Tensile;
  if (name == "shear") return ProtocolKind::Shear;
  if (name == "bend") return ProtocolKind::Bend;
  if (name == "release") return ProtocolKind::Release;
  if (name == "relax") return ProtocolKind::Relax;
  if (name == "swing") return ProtocolKind::Swing;
  throw ConfigError(source, key, name, "unknown protocol; known: tensile, shear, bend, release, relax, swing");
}

std::string to_string(ProtocolKind kind) {
  switch (kind) {
    case ProtocolKind::Tensile: return "tensile";
    case ProtocolKind::Shear: return "shear";
    case ProtocolKind::Bend: return "bend";
    case ProtocolKind::Release: return "release";
    case ProtocolKind::Relax: return "relax";
    case ProtocolKind::Swing: return "swing";
  }
  return "?";
}

Direction parse_direction(const std::string& name, const std::string& source, const std::string& key) {
  if (name == "course") return Direction::Course;
  if (name == "wale") return Direction::Wale;
  throw ConfigError(source, key, name, "unknown direction; known: course, wale");
}

std::string to_string(Direction d) { return d == Direction::Course ? "course" : "wale"; }

namespace {

using toml_util::format_double;

double parse_number(const std::string& text, const std::string& source, const std::string& key) {
  std::size_t used = 0;
  double v = 0;
  try {
    v = std::stod(text, &used);
  } catch (const std::exception&) {
    throw ConfigError(source, key, text, "expected a number");
  }
  if (used != text.size()) throw ConfigError(source, key, text, "expected a number");
  if (!std::isfinite(v)) throw ConfigError(source, key, text, "must be finite");
  return v;
}

int parse_int(const std::string& text, const std::string& source, const std::string& key) {
  const double v = parse_number(text, source, key);
  if (v != std::floor(v) || std::abs(v) > 1e9) throw ConfigError(source, key, text, "expected an integer");
  return static_cast<int>(v);
}

bool parse_bool(const std::string& text, const std::string& source, const std::string& key) {
  if (text == "true" || text == "1" || text == "on") return true;
  if (text == "false" || text == "0" || text == "off") return false;
  throw ConfigError(source, key, text, "expected true or false");
}

std::string unquote(const std::string& text) {
  if (text.size() >= 2 && text.front() == '"' && text.back() == '"') return text.substr(1, text.size() - 2);
  return text;
}

struct Key {
  std::string name;
  std::function<void(ProtocolOptions&, const std::string&, const std::string&)> set;  // (opts, text, source)
  std::function<std::string(const ProtocolOptions&)> get;                              // TOML value text
  // The TOML type a protocol file must give (--set text is parsed leniently):
  // 'n' a number, 'i' an integer, 'b' a boolean, 's' a string, 0 any.
  char type = 0;
};

#define KNITCAL_DOUBLE(key, field)                                                                  \
  Key{key,                                                                                          \
      [](ProtocolOptions& o, const std::string& t, const std::string& src) {                        \
        o.field = parse_number(t, src, key);                                                        \
      },                                                                                            \
      [](const ProtocolOptions& o) { return format_double(o.field); }, 'n'}
#define KNITCAL_INT(key, field)                                                                     \
  Key{key,                                                                                          \
      [](ProtocolOptions& o, const std::string& t, const std::string& src) {                        \
        o.field = parse_int(t, src, key);                                                           \
      },                                                                                            \
      [](const ProtocolOptions& o) { return std::to_string(o.field); }, 'i'}
#define KNITCAL_BOOL(key, field)                                                                    \
  Key{key,                                                                                          \
      [](ProtocolOptions& o, const std::string& t, const std::string& src) {                        \
        o.field = parse_bool(t, src, key);                                                          \
      },                                                                                            \
      [](const ProtocolOptions& o) { return std::string(o.field ? "true" : "false"); }, 'b'}

const std::vector<Key>& keys() {
  static const std::vector<Key> table = {
      Key{"protocol",
          [](ProtocolOptions& o, const std::string& t, const std::string& src) {
            o.kind = parse_protocol(unquote(t), src, "protocol");
          },
          [](const ProtocolOptions& o) { return toml_util::toml_string(to_string(o.kind)); }, 's'},
      Key{"direction",
          [](ProtocolOptions& o, const std::string& t, const std::string& src) {
            o.direction = parse_direction(unquote(t), src, "direction");
          },
          [](const ProtocolOptions& o) { return toml_util::toml_string(to_string(o.direction)); }, 's'},
      KNITCAL_DOUBLE("max_force_N_per_m", max_force_N_per_m),
      KNITCAL_DOUBLE("max_strain", max_strain),
      KNITCAL_BOOL("unload", unload),
      KNITCAL_BOOL("turn_at_max_strain", turn_at_max_strain),
      KNITCAL_INT("preconditioning_cycles", preconditioning_cycles),
      KNITCAL_DOUBLE("shear_angle_deg", shear_angle_deg),
      KNITCAL_DOUBLE("pretension_N_per_m", pretension_N_per_m),
      KNITCAL_BOOL("constant_pretension", constant_pretension),
      KNITCAL_DOUBLE("pretension_tolerance", pretension_tolerance),
      KNITCAL_DOUBLE("max_curvature_per_m", max_curvature_per_m),
      KNITCAL_DOUBLE("bend_gauge_m", bend_gauge_m),
      KNITCAL_DOUBLE("release_strain", release_strain),
      KNITCAL_DOUBLE("hold_s", hold_s),
      KNITCAL_DOUBLE("recovery_s", recovery_s),
      KNITCAL_DOUBLE("swing_amplitude_m", swing_amplitude_m),
      KNITCAL_DOUBLE("swing_s", swing_s),
      KNITCAL_INT("load_steps", load_steps),
      KNITCAL_INT("max_halvings", max_halvings),
      KNITCAL_DOUBLE("tolerance", tolerance),
      KNITCAL_INT("max_newton", max_newton),
      KNITCAL_INT("anchor_iterations", anchor_iterations),
      KNITCAL_BOOL("consistent_friction", consistent_friction),
      KNITCAL_DOUBLE("mount_tolerance_N_per_m", mount_tolerance_N_per_m),
      Key{"projection",
          [](ProtocolOptions& o, const std::string& t, const std::string& src) {
            parse_projection(unquote(t), src, "projection");
            o.projection = unquote(t);
          },
          [](const ProtocolOptions& o) { return toml_util::toml_string(o.projection); }},
      KNITCAL_DOUBLE("exact_below", exact_below),
      KNITCAL_INT("max_expansions", max_expansions),
      Key{"predictor",
          [](ProtocolOptions& o, const std::string& t, const std::string& src) {
            const std::string v = unquote(t);
            if (v != "tangent" && v != "affine")
              throw ConfigError(src, "predictor", v, "must be \"affine\" or \"tangent\"");
            o.predictor = v;
          },
          [](const ProtocolOptions& o) { return toml_util::toml_string(o.predictor); }},
      KNITCAL_INT("mount_flow_steps", mount_flow_steps),
      KNITCAL_DOUBLE("mount_flow_h0_s", mount_flow_h0_s),
      Key{"rate",
          [](ProtocolOptions& o, const std::string& t, const std::string& src) {
            const std::string u = unquote(t);
            if (u == "static" || u == "none") o.rate.reset();
            else o.rate = parse_number(t, src, "rate");
          },
          [](const ProtocolOptions& o) {
            return o.rate ? format_double(*o.rate) : std::string("\"static\"");
          }},
      KNITCAL_DOUBLE("dt", time_step_s),
      KNITCAL_BOOL("compensate", compensate),
      KNITCAL_INT("frames", frames),
      KNITCAL_BOOL("regimes", regimes),
      KNITCAL_BOOL("horizontal_rig", horizontal_rig),
      KNITCAL_DOUBLE("kes.max_force_N_per_m", kes.max_force_N_per_m),
      KNITCAL_DOUBLE("kes.g_from_deg", kes.g_from_deg),
      KNITCAL_DOUBLE("kes.g_to_deg", kes.g_to_deg),
      KNITCAL_DOUBLE("kes.hg_at_deg", kes.hg_at_deg),
      KNITCAL_DOUBLE("kes.hg5_at_deg", kes.hg5_at_deg),
      KNITCAL_DOUBLE("kes.b_from_per_m", kes.b_from_per_m),
      KNITCAL_DOUBLE("kes.b_to_per_m", kes.b_to_per_m),
      KNITCAL_DOUBLE("kes.hb_at_per_m", kes.hb_at_per_m),
  };
  return table;
}

std::string known_keys() {
  std::string s;
  for (const Key& k : keys()) s += (s.empty() ? "" : ", ") + k.name;
  return s;
}

void set_key(ProtocolOptions& o, const std::string& key, const std::string& text, const std::string& source) {
  for (const Key& k : keys())
    if (k.name == key) {
      k.set(o, text, source);
      // The tensile F_m is also the KES F_m unless that is set on its own.
      if (key == "kes.max_force_N_per_m") o.kes_max_force_set = true;
      if (key == "protocol") o.kind_set = true;
      if (key == "max_force_N_per_m" && !o.kes_max_force_set) o.kes.max_force_N_per_m = o.max_force_N_per_m;
      return;
    }
  throw ConfigError(source, key, text, "unknown protocol key; known: " + known_keys());
}

void read_table(ProtocolOptions& o, const toml::table& table, const std::string& prefix,
                const std::string& source) {
  for (const auto& [k, node] : table) {
    const std::string key = prefix + std::string(k.str());
    if (const toml::table* sub = node.as_table()) {
      read_table(o, *sub, key + ".", source);
      continue;
    }
    for (const Key& k : keys())
      if (k.name == key) {
        const char* expected = k.type == 'n' && !node.is_number()    ? "expected a number"
                               : k.type == 'i' && !node.is_integer() ? "expected an integer"
                               : k.type == 'b' && !node.is_boolean() ? "expected true or false"
                               : k.type == 's' && !node.is_string()  ? "expected a string"
                                                                     : nullptr;
        if (expected) throw ConfigError(source, key, toml_util::render(node), expected);
      }
    set_key(o, key, toml_util::render(node), source);
  }
}

}  // namespace

OptionProblem split_option_problem(const std::string& text) {
  const auto colon = text.find(": ");
  if (colon == std::string::npos) return {"", text};
  return {text.substr(0, colon), text.substr(colon + 2)};
}

std::string ProtocolOptions::validate() const {
  std::ostringstream o;
  auto positive = [&](const char* key, double v) {
    if (!(v > 0) && o.tellp() == 0) o << key << ": must be positive (got " << format_double(v) << ")";
  };
  positive("max_force_N_per_m", max_force_N_per_m);
  positive("max_strain", max_strain);
  positive("release_strain", release_strain);
  positive("dt", time_step_s);
  positive("tolerance", tolerance);
  positive("bend_gauge_m", bend_gauge_m);
  if (o.tellp() != 0) return o.str();
  // 10 = 1000 %: a knit's yarn runs straight long before (garter at 3 mm
  // loops and 10.5 mm of yarn per stitch: about 250 %).
  if (!(max_strain <= 10)) return "max_strain: must be at most 10 (got " + format_double(max_strain) + ")";
  if (!(release_strain <= 10)) return "release_strain: must be at most 10 (got " + format_double(release_strain) + ")";
  if (!(shear_angle_deg > 0 && shear_angle_deg < 45))
    return "shear_angle_deg: must be in (0, 45) degrees (got " + format_double(shear_angle_deg) + ")";
  if (!(pretension_N_per_m >= 0))
    return "pretension_N_per_m: must be ≥ 0 (got " + format_double(pretension_N_per_m) + ")";
  if (kind == ProtocolKind::Shear && constant_pretension && pretension_N_per_m == 0)
    return "pretension_N_per_m: 0 with constant_pretension = true leaves clamp B free along the pull, where a "
           "slack knit has no one place: give a pre-tension > 0 or constant_pretension = false (got 0)";
  if (!(pretension_tolerance > 0 && pretension_tolerance < 1))
    return "pretension_tolerance: must be in (0, 1), a fraction of pretension_N_per_m (got " +
           format_double(pretension_tolerance) + ")";
  if (!(max_curvature_per_m > 0 && max_curvature_per_m <= 2000))
    return "max_curvature_per_m: must be in (0, 2000] 1/m (got " + format_double(max_curvature_per_m) + ")";
  if (!(hold_s >= 0)) return "hold_s: must be ≥ 0 (got " + format_double(hold_s) + ")";
  if (!(recovery_s >= 0)) return "recovery_s: must be ≥ 0 (got " + format_double(recovery_s) + ")";
  if (load_steps < 2 || load_steps > 100000) return "load_steps: must be in [2, 100000] (got " + std::to_string(load_steps) + ")";
  if (max_halvings < 0 || max_halvings > 30)
    return "max_halvings: must be in [0, 30] (got " + std::to_string(max_halvings) + ")";
  if (max_newton < 1) return "max_newton: must be ≥ 1 (got " + std::to_string(max_newton) + ")";
  if (!(exact_below >= 0 && std::isfinite(exact_below)))
    return "exact_below: must be ≥ 0 and finite (got " + format_double(exact_below) + ")";
  if (max_expansions < 0 || max_expansions > 30)
    return "max_expansions: must be in [0, 30] (got " + std::to_string(max_expansions) + ")";
  if (mount_flow_steps < 0 || mount_flow_steps > 1000)
    return "mount_flow_steps: must be in [0, 1000] (got " + std::to_string(mount_flow_steps) + ")";
  if (!(mount_flow_h0_s > 0) || !std::isfinite(mount_flow_h0_s))
    return "mount_flow_h0_s: must be a positive finite time step in s (got " + format_double(mount_flow_h0_s) + ")";
  if (!(mount_tolerance_N_per_m >= 0))
    return "mount_tolerance_N_per_m: must be ≥ 0 (0: automatic) (got " + format_double(mount_tolerance_N_per_m) + ")";
  if (anchor_iterations < 1) return "anchor_iterations: must be ≥ 1 (got " + std::to_string(anchor_iterations) + ")";
  if (rate && !(*rate > 0)) return "rate: must be positive (got " + format_double(*rate) + ")";
  if (preconditioning_cycles < 0 || preconditioning_cycles > 100)
    return "preconditioning_cycles: must be in [0, 100] (got " + std::to_string(preconditioning_cycles) + ")";
  if (preconditioning_cycles > 0 && kind != ProtocolKind::Tensile)
    return "preconditioning_cycles: only the tensile protocol runs preconditioning cycles (got " +
           std::to_string(preconditioning_cycles) + " for " + to_string(kind) + ")";
  if (frames < 0) return "frames: must be ≥ 0 (got " + std::to_string(frames) + ")";
  if (!(swing_amplitude_m > 0 && swing_amplitude_m <= 0.1))
    return "swing_amplitude_m: must be in (0, 0.1] m (got " + format_double(swing_amplitude_m) + ")";
  if (!(swing_s > 0)) return "swing_s: must be positive (got " + format_double(swing_s) + ")";
  if (kind == ProtocolKind::Swing && rate)
    return "rate: the swing protocol deflects quasi-statically and swings freely; rate is not used";
  if (kind == ProtocolKind::Relax && rate)
    return "rate: the relax protocol is a static equilibrium; rate is not used";
  if (kind == ProtocolKind::Release && rate)
    return "rate: the release protocol loads quasi-statically and recovers dynamically; rate is not used";
  // KES keys are named as a protocol file or --set gives them (kes.…).
  if (const std::string p = kes.validate(); !p.empty()) return "kes." + p;
  return {};
}

ProtocolOptions parse_protocol_toml(const std::string& text, const std::string& source) {
  toml::table root;
  try {
    root = toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    std::ostringstream msg;
    msg << source << ":" << e.source().begin.line << ": " << e.description();
    throw InputError(msg.str());
  }
  ProtocolOptions o;
  const toml::table* table = root["protocol"].as_table();
  if (!table) throw ConfigError(source, "protocol", "", "missing [protocol] table");
  for (const auto& [k, node] : root)
    if (k.str() != "protocol")
      throw ConfigError(source, std::string(k.str()), "", "unknown table; a protocol file holds [protocol]");
  read_table(o, *table, "", source);
  if (const std::string problem = o.validate(); !problem.empty()) {
    const OptionProblem p = split_option_problem(problem);
    throw ConfigError(source, "protocol." + p.key, "", p.problem);
  }
  return o;
}

ProtocolOptions load_protocol_file(const std::string& path) {
  if (std::filesystem::is_directory(path)) throw InputError(path + ": is a folder, not a protocol file");
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot open protocol file");
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_protocol_toml(ss.str(), path);
}

void set_protocol_option(ProtocolOptions& options, const std::string& assignment) {
  const auto eq = assignment.find('=');
  if (eq == std::string::npos || eq == 0)
    throw ConfigError("--set", assignment, assignment, "expected key=value");
  set_key(options, assignment.substr(0, eq), assignment.substr(eq + 1), "--set");
}

std::string protocol_options_toml(const ProtocolOptions& options) {
  std::ostringstream s;
  s << "[protocol]\n";
  for (const Key& k : keys())
    if (k.name.rfind("kes.", 0) != 0) s << k.name << " = " << k.get(options) << "\n";
  s << "\n[protocol.kes]\n";
  for (const Key& k : keys())
    if (k.name.rfind("kes.", 0) == 0) s << k.name.substr(4) << " = " << k.get(options) << "\n";
  return s.str();
}

Effects protocol_effects(const ProtocolOptions& options) {
  Effects e = Effects::all();
  e.gravity = false;  // swatch tests are read without gravity (horizontal lab rigs: not along the pull)
  switch (options.kind) {
    case ProtocolKind::Relax:
      e.apply("-friction,-inertia");
      break;
    case ProtocolKind::Release:
      break;  // loads statically, recovers dynamically: inertia and damping on
    case ProtocolKind::Swing:
      e.gravity = true;  // the swatch hangs and swings under its weight
      break;
    case ProtocolKind::Tensile:
    case ProtocolKind::Shear:
    case ProtocolKind::Bend:
      if (!options.rate) e.apply("-inertia");  // −inertia removes damping too
      break;
  }
  return e;
}

}  // namespace knitcal
