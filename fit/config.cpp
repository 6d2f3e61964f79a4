// The fit file (fit/fit.hpp): parameters, targets and their curves, [fit]
// options. Every check throws ConfigError naming the fit file, the key
// ("targets[1].curve", "parameters[0].lower") and the offending value.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <set>

#include "fit/fit.hpp"
#include "sim/errors.hpp"
#include "sim/hdf5_io.hpp"
#include "sim/toml_util.hpp"

namespace knitcal {

namespace {

using toml_util::format_double;
using toml_util::render;
using toml_util::TableReader;

struct ParameterInfo {
  const char* name;
  FitParameter id;
  bool log;
};
constexpr ParameterInfo kParameters[] = {
    {"k_b", FitParameter::BendingStiffness, true}, {"k_w", FitParameter::WrappingStiffness, true},
    {"mu", FitParameter::Friction, false},         {"alpha", FitParameter::Alpha, true},
    {"beta", FitParameter::Beta, true},            {"Y", FitParameter::Youngs, true},
    {"k_f", FitParameter::FrictionStiffness, true},
};

bool is_hdf5(const std::string& path) {
  const std::string ext = std::filesystem::path(path).extension().string();
  return ext == ".h5" || ext == ".hdf5";
}

// The units a protocol's simulated curve carries (curve.hpp column_units).
std::pair<std::string, std::string> expected_units(ProtocolKind kind, CurveData data) {
  if (data == CurveData::Recovery) return {"s", "1"};
  switch (kind) {
    case ProtocolKind::Tensile:
    case ProtocolKind::Release: return {"1", "N/m"};
    case ProtocolKind::Shear: return {"deg", "N/m"};
    case ProtocolKind::Bend: return {"1/m", "N·m/m"};
    case ProtocolKind::Swing: return {"s", "m"};
    case ProtocolKind::Relax: break;
  }
  return {"", ""};
}

std::string example_column(const std::string& unit) {
  if (unit == "1") return "strain";
  if (unit == "N/m") return "force_N_per_m";
  if (unit == "deg") return "shear_angle_deg";
  if (unit == "1/m") return "curvature_per_m";
  if (unit == "N·m/m") return "moment_N_m_per_m";
  if (unit == "s") return "time_s";
  return unit;
}

// Relative paths: the fit file's folder first, then the current folder.
std::string resolve(const std::string& path, const std::string& dir, const std::string& source,
                    const std::string& key) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path p(path);
  if (p.is_absolute()) {
    if (!fs::exists(p, ec)) throw ConfigError(source, key, path, "file not found");
    return path;
  }
  const fs::path in_dir = fs::path(dir) / p;
  if (!dir.empty() && fs::exists(in_dir, ec)) return in_dir.lexically_normal().string();
  if (fs::exists(p, ec)) return path;
  throw ConfigError(source, key, path,
                    "file not found (looked in " + (dir.empty() ? std::string(".") : dir) +
                        " and the current folder)");
}

// The problem an inner ConfigError states, without its "<source>: key
// '<key>': " head and " (got <value>)" tail: re-raised against the fit file
// (which gives its own key and value) the message says each once.
std::string problem_of(const ConfigError& e) {
  std::string s = e.what();
  const std::string head = e.source() + ": key '" + e.key() + "': ";
  if (s.compare(0, head.size(), head) == 0) s.erase(0, head.size());
  const std::string tail = " (got " + e.value() + ")";
  if (!e.value().empty() && s.size() >= tail.size() && s.compare(s.size() - tail.size(), tail.size(), tail) == 0)
    s.erase(s.size() - tail.size());
  return s;
}

// Applies one protocol key, reporting errors against the fit file.
void set_option(ProtocolOptions& o, const std::string& k, const std::string& v, const std::string& source,
                const std::string& key, std::set<std::string>& given) {
  try {
    set_protocol_option(o, k + "=" + v);
  } catch (const ConfigError& e) {
    throw ConfigError(source, key, k + "=" + v, problem_of(e));
  }
  given.insert(k);
}

void read_protocol_table(ProtocolOptions& o, const toml::table& t, const std::string& prefix,
                         const std::string& source, const std::string& key, std::set<std::string>& given) {
  for (const auto& [k, node] : t) {
    const std::string name = prefix + std::string(k.str());
    if (const toml::table* sub = node.as_table()) {
      read_protocol_table(o, *sub, name + ".", source, key, given);
      continue;
    }
    std::string text = render(node);
    if (const auto* s = node.as_string()) text = s->get();
    set_option(o, name, text, source, key + "." + name, given);
  }
}

TargetSpec read_target(const toml::table& table, int index, const std::string& source, const std::string& dir) {
  const std::string prefix = "targets[" + std::to_string(index) + "]";
  TableReader r(table, source, prefix);
  r.reject_unknown({"name", "curve", "protocol", "direction", "set", "effects", "x_column", "y_column", "data",
                    "branch", "weight", "scale", "x_min", "x_max", "force_headroom", "min_samples"});
  TargetSpec t;
  t.name = r.string("name").value_or("target" + std::to_string(index));
  if (t.name.empty() || t.name.find_first_of("/ ,") != std::string::npos)
    r.fail("name", t.name, "must be a non-empty name without '/', ',' or spaces");

  // Protocol: fit defaults first (loading only, few steps, no frames), then the file's keys.
  ProtocolOptions& o = t.protocol;
  o.frames = 0;
  o.load_steps = 10;
  o.unload = false;
  // A candidate far from the optimum may not solve at all: give up on a
  // load step sooner than a lab run would (the curve is then extrapolated).
  o.max_halvings = 4;
  std::set<std::string> given;
  const toml::node* pn = r.node("protocol");
  if (!pn) r.missing("protocol");
  if (const auto* s = pn->as_string()) {
    set_option(o, "protocol", s->get(), source, r.full_key("protocol"), given);
  } else if (const auto* tab = pn->as_table()) {
    read_protocol_table(o, *tab, "", source, r.full_key("protocol"), given);
    if (!given.count("protocol")) r.fail("protocol", render(*pn), "the protocol table must name `protocol`");
  } else {
    r.fail("protocol", render(*pn), "must be a protocol name or a [protocol]-style table");
  }
  if (auto d = r.string("direction")) set_option(o, "direction", *d, source, r.full_key("direction"), given);
  if (const toml::node* sn = r.node("set")) {
    const toml::array* arr = sn->as_array();
    if (!arr) r.fail("set", render(*sn), "must be an array of \"key=value\" strings");
    for (std::size_t i = 0; i < arr->size(); ++i) {
      const std::string key = r.full_key("set") + "[" + std::to_string(i) + "]";
      const auto* s = (*arr)[i].as_string();
      if (!s) throw ConfigError(source, key, render((*arr)[i]), "must be a \"key=value\" string");
      const std::string a = s->get();
      const auto eq = a.find('=');
      if (eq == std::string::npos || eq == 0) throw ConfigError(source, key, a, "expected key=value");
      set_option(o, a.substr(0, eq), a.substr(eq + 1), source, key, given);
    }
  }
  if (o.kind == ProtocolKind::Relax)
    r.fail("protocol", "relax", "the relax protocol has no curve to fit; use tensile, shear, bend, release or swing");

  const std::string data = r.string("data").value_or(o.kind == ProtocolKind::Release ? "recovery" : "force");
  if (data == "force") t.data = CurveData::Force;
  else if (data == "recovery") t.data = CurveData::Recovery;
  else r.fail("data", data, "must be \"force\" (the protocol curve) or \"recovery\" (release: time_s vs strain)");
  if (t.data == CurveData::Recovery && o.kind != ProtocolKind::Release)
    r.fail("data", data, "only the release protocol has a recovery curve");
  const std::string branch = r.string("branch").value_or("load");
  if (branch == "load") t.branch = Branch::Load;
  else if (branch == "unload") t.branch = Branch::Unload;
  else r.fail("branch", branch, "must be \"load\" or \"unload\"");
  if (t.branch == Branch::Unload && t.data == CurveData::Force && !given.count("unload")) o.unload = true;
  if (t.branch == Branch::Unload && !o.unload) r.fail("branch", branch, "an unloading target needs unload = true");

  t.effects = protocol_effects(o);
  if (auto e = r.string("effects")) t.effects.apply(*e, source, r.full_key("effects"));
  if (o.kind == ProtocolKind::Swing) {
    if (t.branch != Branch::Load) r.fail("branch", branch, "a swing curve has one branch (load)");
    if (!(t.effects.gravity && t.effects.inertia))
      r.fail("effects", t.effects.to_string(), "the swing protocol needs gravity and inertia");
  }

  // The curve.
  const auto curve = r.string("curve");
  if (!curve) r.missing("curve");
  t.curve_path = resolve(*curve, dir, source, r.full_key("curve"));
  const std::string xc = r.string("x_column").value_or(""), yc = r.string("y_column").value_or("");
  if (is_hdf5(t.curve_path) && (!xc.empty() || !yc.empty()))
    r.fail(xc.empty() ? "y_column" : "x_column", xc.empty() ? yc : xc,
           "an HDF5 target holds one curve; columns are for CSV files");
  const Curve c = read_target_curve(t.curve_path, t.data, xc, yc, source, r.full_key("curve"));
  t.x_name = c.x_name;
  t.y_name = c.y_name;
  const auto [ux, uy] = expected_units(o.kind, t.data);
  const std::string what = to_string(o.kind) + (t.data == CurveData::Recovery ? " recovery" : "");
  if (column_units(c.x_name) != ux)
    r.fail(xc.empty() ? "curve" : "x_column", c.x_name,
           "x column unit '" + column_units(c.x_name) + "' does not match the " + what + " curve's x unit '" + ux +
               "' (a column like " + example_column(ux) + ")");
  if (column_units(c.y_name) != uy)
    r.fail(yc.empty() ? "curve" : "y_column", c.y_name,
           "y column unit '" + column_units(c.y_name) + "' does not match the " + what + " curve's y unit '" + uy +
               "' (a column like " + example_column(uy) + ")");

  const auto x_min = r.number("x_min"), x_max = r.number("x_max");
  if (x_min && x_max && !(*x_min < *x_max)) r.fail("x_max", format_double(*x_max), "must exceed x_min");
  const Curve b = c.select(t.branch);
  for (size_t i = 0; i < b.size(); ++i) {
    if (x_min && b.x[i] < *x_min) continue;
    if (x_max && b.x[i] > *x_max) continue;
    t.x.push_back(b.x[i]);
    t.y.push_back(b.y[i]);
  }
  const int min_samples = static_cast<int>(r.integer("min_samples").value_or(3));
  if (min_samples < 2) r.fail("min_samples", std::to_string(min_samples), "must be at least 2");
  if (static_cast<int>(t.x.size()) < min_samples)
    r.fail("curve", t.curve_path,
           "too few samples on the " + branch + " branch in range: " + std::to_string(t.x.size()) + " (need " +
               std::to_string(min_samples) + ")");
  for (size_t i = 1; i < t.x.size(); ++i) {
    const bool up = t.branch == Branch::Load;
    if (up ? !(t.x[i] > t.x[i - 1]) : !(t.x[i] < t.x[i - 1]))
      r.fail("curve", t.curve_path + " sample " + std::to_string(i + 1) + ", x = " + format_double(t.x[i]),
             std::string("x must be strictly ") + (up ? "increasing" : "decreasing") + " on the " + branch +
                 " branch");
  }

  t.weight = r.number("weight").value_or(1.0);
  if (!(t.weight > 0)) r.fail("weight", format_double(t.weight), "must be positive");
  t.scale_kind = r.string("scale").value_or("rms");
  double ss = 0, mx = 0;
  for (double y : t.y) ss += y * y, mx = std::max(mx, std::abs(y));
  if (t.scale_kind == "rms" || t.scale_kind == "relative") t.scale = std::sqrt(ss / t.y.size());
  else if (t.scale_kind == "max") t.scale = mx;
  else r.fail("scale", t.scale_kind, "must be \"rms\", \"max\" or \"relative\"");
  if (t.scale_kind == "relative")
    for (double y : t.y) t.sample_scale.push_back(std::max(std::abs(y), 0.01 * mx));
  if (!(t.scale > 0)) r.fail("curve", t.curve_path, "the target's y is zero everywhere: no scale to fit against");

  // Drive the simulation over exactly the target's abscissa range.
  const double xmax = *std::max_element(t.x.begin(), t.x.end());
  const auto headroom = r.number("force_headroom");
  if (headroom && !(*headroom > 1)) r.fail("force_headroom", format_double(*headroom), "must exceed 1");
  if (o.kind == ProtocolKind::Tensile && t.data == CurveData::Force) {
    // A tensile run covers strains from 0 to max_strain only: a sample
    // outside would be fitted against an extrapolation of the simulated
    // curve. Below zero, a lab pull's own zero is allowed for: it is set by
    // hand where the force rises from the noise, and the pulls in
    // ../shared/data/real start between −1.2 % and 0 strain.
    constexpr double kZeroStrainSlack = 0.015;
    constexpr double kMaxStrain = 10;  // ProtocolOptions::validate's bound on max_strain
    const std::string target_name = "target \"" + t.name + "\": ";
    for (double x : t.x) {
      if (x > kMaxStrain)
        r.fail("curve", t.curve_path + ", strain " + format_double(x),
               target_name + "a tensile curve's strain must be at most " + format_double(kMaxStrain) +
                   " (1000 %, the protocol's limit); crop it with x_max");
      if (x < -kZeroStrainSlack)
        r.fail("curve", t.curve_path + ", strain " + format_double(x),
               target_name + "a tensile curve's strain must be ≥ 0 (within −" + format_double(kZeroStrainSlack) +
                   " of it, a lab pull's zero); crop it with x_min");
      if (given.count("max_strain") && x > o.max_strain * (1 + 1e-9))
        r.fail("curve", t.curve_path + ", strain " + format_double(x),
               target_name + "the curve goes beyond the protocol's max_strain = " + format_double(o.max_strain) +
                   ", where the run stops; crop it with x_max or raise max_strain");
    }
    // The run stops at max_strain = the target's largest strain. max_force
    // is "infinite" by default: then the load steps are a fixed strain grid
    // (no force-aimed steps, no overshoot retakes) and the residuals are
    // smooth in the parameters, which central differences need. The price:
    // the mount's zero-force search (tolerance 2e-3 · max_force) is skipped,
    // so the swatch is mounted at its layout equilibrium (the force at
    // strain 0 is then small but not zero). force_headroom = h instead sets
    // max_force = h · max |y| (a zero-force mount; a far too stiff candidate
    // then stops early and its curve is extrapolated).
    if (!given.count("max_strain")) o.max_strain = std::min(xmax * (1 + 1e-9), kMaxStrain);
    if (!given.count("max_force_N_per_m")) {
      o.max_force_N_per_m = headroom ? *headroom * mx : 1e9;
      if (!o.kes_max_force_set) o.kes.max_force_N_per_m = o.max_force_N_per_m;
      // On the fixed strain grid a cycle turns at max_strain (an unloading
      // target needs the unloading branch).
      if (!headroom && !given.count("turn_at_max_strain")) o.turn_at_max_strain = true;
    }
  }
  // Shear and bend cycle 0 → +max → 0 → −max → 0; with unload = false (the
  // fit's default) they run the first leg only, so a loading target that
  // reaches below zero needs the whole cycle.
  const double xmin = *std::min_element(t.x.begin(), t.x.end());
  if ((o.kind == ProtocolKind::Shear || o.kind == ProtocolKind::Bend) && t.branch == Branch::Load && xmin < 0) {
    if (given.count("unload") && !o.unload)
      r.fail("curve", t.curve_path + " (x down to " + format_double(xmin) + ")",
             "a " + to_string(o.kind) + " target below zero needs the cycle's negative leg: unload = true");
    o.unload = true;
  }
  const double xabs = std::max(std::abs(xmin), std::abs(xmax));
  if (o.kind == ProtocolKind::Shear && !given.count("shear_angle_deg")) o.shear_angle_deg = xabs;
  if (o.kind == ProtocolKind::Bend && !given.count("max_curvature_per_m")) o.max_curvature_per_m = xabs;
  if (t.data == CurveData::Recovery && !given.count("recovery_s")) o.recovery_s = xmax;
  if (o.kind == ProtocolKind::Swing && !given.count("swing_s")) o.swing_s = xmax;
  if (o.kind == ProtocolKind::Swing && !given.count("swing_amplitude_m")) {
    // The let-go deflection is the curve's value at time 0 (with its noise),
    // whatever x_min and x_max crop.
    size_t at0 = b.size();
    for (size_t i = 0; i < b.size() && at0 == b.size(); ++i)
      if (std::abs(b.x[i]) <= 1e-12) at0 = i;
    if (at0 == b.size())
      r.fail("set", "swing_amplitude_m",
             "not given, and the curve has no sample at time_s = 0 to take it from; give "
             "\"swing_amplitude_m=...\" in set");
    if (!(b.y[at0] > 0 && b.y[at0] <= 0.1))
      r.fail("curve", t.curve_path + " at time_s = 0, deflection_m = " + format_double(b.y[at0]),
             "the let-go deflection (the swing's amplitude when set gives none) must be in (0, 0.1] m");
    o.swing_amplitude_m = b.y[at0];
  }
  if (const std::string problem = o.validate(); !problem.empty()) {
    const OptionProblem p = split_option_problem(problem);
    r.fail("protocol." + p.key, "", p.problem);
  }
  return t;
}

}  // namespace

FitParameter parse_fit_parameter(const std::string& name, const std::string& source, const std::string& key) {
  for (const auto& p : kParameters)
    if (name == p.name) return p.id;
  throw ConfigError(source, key, name, "unknown parameter; known: k_b, k_w, mu, alpha, beta, Y, k_f");
}

std::string to_string(FitParameter id) {
  for (const auto& p : kParameters)
    if (p.id == id) return p.name;
  return "?";
}

double get_parameter(const Material& m, FitParameter p) {
  switch (p) {
    case FitParameter::BendingStiffness: return m.bending_stiffness_N_m2;
    case FitParameter::WrappingStiffness: return m.wrapping_stiffness_N;
    case FitParameter::Friction: return m.friction_coefficient;
    case FitParameter::Alpha: return m.rayleigh_alpha_per_s;
    case FitParameter::Beta: return m.rayleigh_beta_s;
    case FitParameter::Youngs: return m.youngs_modulus_Pa;
    case FitParameter::FrictionStiffness: return m.friction_stiffness_N_per_m;
  }
  return 0;
}

void set_parameter(Material& m, FitParameter p, double v) {
  switch (p) {
    case FitParameter::BendingStiffness: m.bending_stiffness_N_m2 = v; break;
    case FitParameter::WrappingStiffness: m.wrapping_stiffness_N = v; break;
    case FitParameter::Friction: m.friction_coefficient = v; break;
    case FitParameter::Alpha: m.rayleigh_alpha_per_s = v; break;
    case FitParameter::Beta: m.rayleigh_beta_s = v; break;
    case FitParameter::Youngs: m.youngs_modulus_Pa = v; break;
    case FitParameter::FrictionStiffness: m.friction_stiffness_N_per_m = v; break;
  }
}

Curve read_target_curve(const std::string& path, CurveData data, const std::string& x_column,
                        const std::string& y_column, const std::string& source, const std::string& key) {
  Curve c;
  if (is_hdf5(path)) {
    try {
      const h5::File f = h5::File::open(path);
      if (data == CurveData::Recovery) {
        if (!f.exists("/release/time_s"))
          throw ConfigError(source, key, path, "no /release group: not the result of `knitcal run release`");
        c.x = f.read_doubles("/release/time_s");
        c.y = f.read_doubles("/release/strain");
        c.x_name = "time_s";
        c.y_name = "strain";
        c.branch.assign(c.x.size(), Branch::Load);
      } else {
        if (!f.exists("/curve/x")) throw ConfigError(source, key, path, "no /curve group: not a `knitcal run` result");
        c.x = f.read_doubles("/curve/x");
        c.y = f.read_doubles("/curve/y");
        c.x_name = f.read_attr_string("/curve", "x_name");
        c.y_name = f.read_attr_string("/curve", "y_name");
        for (int b : f.read_ints("/curve/branch")) c.branch.push_back(b == 1 ? Branch::Unload : Branch::Load);
      }
    } catch (const ConfigError&) {
      throw;
    } catch (const InputError& e) {
      throw ConfigError(source, key, path, e.what());
    }
    if (const std::string problem = c.validate(); !problem.empty()) throw ConfigError(source, key, path, problem);
    for (size_t i = 0; i < c.size(); ++i)
      if (!std::isfinite(c.x[i]) || !std::isfinite(c.y[i]))
        throw ConfigError(source, key, path + " sample " + std::to_string(i + 1), "x and y must be finite");
    return c;
  }
  if (data == CurveData::Recovery && x_column.empty() && y_column.empty()) {
    // A CSV recovery curve: time_s then strain by default.
  }
  CsvReadOptions o;
  o.x_column = x_column;
  o.y_column = y_column;
  o.min_samples = 2;
  o.require_monotone = true;
  try {
    return read_curve_csv(path, o);
  } catch (const ConfigError& e) {
    // The CSV reader names the file, row or column and value: the fit file
    // and its key go in front, the CSV's place and value in the one "got".
    std::string where = path;
    if (e.key() != "file") where += ", " + e.key();
    if (!e.value().empty() && e.value() != path) where += ": " + e.value();
    throw ConfigError(source, key, where, problem_of(e));
  }
}

FitProblem parse_fit_toml(const std::string& text, const std::string& source, const std::string& dir) {
  const toml::table doc = toml_util::parse_document(text, source, "fit");
  for (const auto& [k, v] : doc) {
    const std::string name(k.str());
    if (name != "swatch" && name != "material" && name != "parameters" && name != "targets" && name != "fit")
      throw ConfigError(source, name, render(v),
                        "unknown table; a fit file holds [swatch], [material], [[parameters]], [[targets]], [fit]");
  }
  FitProblem pb;
  pb.source = source;
  pb.swatch = parse_swatch_toml(text, source);
  pb.material = parse_material_toml(text, source);

  // [fit]
  if (const toml::node* fn = doc.get("fit")) {
    if (!fn->is_table()) throw ConfigError(source, "fit", render(*fn), "must be a table");
    TableReader r(*fn->as_table(), source, "fit");
    r.reject_unknown({"loss", "loss_scale", "max_iterations", "jacobian", "lm_damping", "tolerance", "fd_step",
                     "threads", "edm_tolerance", "covariance_jacobian", "guided_differences"});
    FitOptions& o = pb.options;
    o.loss = r.string("loss").value_or("none");
    if (o.loss != "none" && o.loss != "huber" && o.loss != "cauchy")
      r.fail("loss", o.loss, "must be \"none\", \"huber\" or \"cauchy\"");
    o.loss_scale = r.number("loss_scale").value_or(1.0);
    if (!(o.loss_scale > 0)) r.fail("loss_scale", format_double(o.loss_scale), "must be positive");
    o.max_iterations = static_cast<int>(r.integer("max_iterations").value_or(30));
    if (o.max_iterations < 0 || o.max_iterations > 10000)
      r.fail("max_iterations", std::to_string(o.max_iterations), "must be in [0, 10000]");
    o.jacobian = r.string("jacobian").value_or("central");
    if (o.jacobian != "central" && o.jacobian != "analytic")
      r.fail("jacobian", o.jacobian, "must be \"central\" or \"analytic\"");
    o.covariance_jacobian = r.string("covariance_jacobian").value_or("auto");
    if (o.covariance_jacobian != "auto" && o.covariance_jacobian != "fit")
      r.fail("covariance_jacobian", o.covariance_jacobian, "must be \"auto\" or \"fit\"");
    o.lm_damping = r.string("lm_damping").value_or("marquardt");
    if (o.lm_damping != "marquardt" && o.lm_damping != "levenberg")
      r.fail("lm_damping", o.lm_damping, "must be \"marquardt\" or \"levenberg\"");
    o.tolerance = r.number("tolerance").value_or(1e-5);
    if (!(o.tolerance > 0 && o.tolerance < 1)) r.fail("tolerance", format_double(o.tolerance), "must be in (0, 1)");
    o.fd_step = r.number("fd_step").value_or(1e-2);
    if (!(o.fd_step > 0 && o.fd_step <= 0.5)) r.fail("fd_step", format_double(o.fd_step), "must be in (0, 0.5]");
    if (const toml::node* gn = r.node("guided_differences")) {
      if (!gn->is_boolean()) r.fail("guided_differences", render(*gn), "must be true or false");
      o.guided_differences = gn->as_boolean()->get();
      if (o.guided_differences && o.jacobian == "analytic")
        r.fail("guided_differences", "true",
               "guides central differences; with jacobian = \"analytic\" there are none to guide");
    }
    o.threads = static_cast<int>(r.integer("threads").value_or(2));
    if (o.threads < 1 || o.threads > 256) r.fail("threads", std::to_string(o.threads), "must be in [1, 256]");
    o.edm_tolerance = r.number("edm_tolerance").value_or(1e-2);
    if (!(o.edm_tolerance >= 0 && o.edm_tolerance < 1))
      r.fail("edm_tolerance", format_double(o.edm_tolerance), "must be in [0, 1) (0: off)");
  }

  // [[parameters]]
  const toml::node* pn = doc.get("parameters");
  if (!pn) throw ConfigError(source, "parameters", "", "missing [[parameters]]: nothing to fit");
  const toml::array* params = pn->as_array();
  if (!params || !params->is_array_of_tables())
    throw ConfigError(source, "parameters", render(*pn), "must be an array of tables ([[parameters]])");
  if (params->empty()) throw ConfigError(source, "parameters", "[]", "nothing to fit");
  for (std::size_t i = 0; i < params->size(); ++i) {
    TableReader r(*(*params)[i].as_table(), source, "parameters[" + std::to_string(i) + "]");
    r.reject_unknown({"name", "lower", "upper", "start", "log"});
    ParameterSpec p;
    const auto name = r.string("name");
    if (!name) r.missing("name");
    p.name = *name;
    p.id = parse_fit_parameter(p.name, source, r.full_key("name"));
    for (const auto& q : pb.parameters)
      if (q.id == p.id) r.fail("name", p.name, "parameter listed twice");
    for (const auto& info : kParameters)
      if (info.id == p.id) p.log = info.log;
    if (const toml::node* ln = r.node("log")) {
      if (!ln->is_boolean()) r.fail("log", render(*ln), "must be true or false");
      p.log = ln->as_boolean()->get();
    }
    const auto lower = r.number("lower"), upper = r.number("upper");
    if (!lower) r.missing("lower");
    if (!upper) r.missing("upper");
    p.lower = *lower;
    p.upper = *upper;
    if (!(p.lower < p.upper))
      r.fail("upper", format_double(p.upper), "must exceed lower (" + format_double(p.lower) + ")");
    if (p.log && !(p.lower > 0))
      r.fail("lower", format_double(p.lower), "must be positive for a log parameter (or set log = false)");
    if (p.id == FitParameter::Friction && p.lower < 0) r.fail("lower", format_double(p.lower), "μ must be ≥ 0");
    // The fit may try any value between the bounds (log = false: down to
    // the lower bound itself): each must be a valid material, checked here
    // rather than when a step first reaches it.
    for (const auto& [key, v] : {std::pair<const char*, double>{"lower", p.lower}, {"upper", p.upper}}) {
      Material m = pb.material;
      set_parameter(m, p.id, v);
      std::string problem = m.validate();
      if (problem.empty()) continue;
      if (const auto got = problem.rfind(" (got "); got != std::string::npos) problem.erase(got);
      r.fail(key, format_double(v),
             p.name + " sets the material's " + problem + ", and the fit may try values up to this bound" +
                 (p.log ? "" : " (log = false)"));
    }
    const auto start = r.number("start");
    p.start = start ? *start : get_parameter(pb.material, p.id);
    if (!(p.start >= p.lower && p.start <= p.upper))
      r.fail(start ? "start" : "lower", format_double(p.start),
             std::string(start ? "start" : "the start from [material]") + " lies outside [" +
                 format_double(p.lower) + ", " + format_double(p.upper) + "]");
    set_parameter(pb.material, p.id, p.start);
    pb.parameters.push_back(p);
  }
  if (const std::string problem = pb.material.validate(); !problem.empty())
    throw ConfigError(source, "material", "", problem);

  // [[targets]]
  const toml::node* tn = doc.get("targets");
  if (!tn) throw ConfigError(source, "targets", "", "missing [[targets]]: nothing to fit to");
  const toml::array* targets = tn->as_array();
  if (!targets || !targets->is_array_of_tables() || targets->empty())
    throw ConfigError(source, "targets", render(*tn), "must be a non-empty array of tables ([[targets]])");
  for (std::size_t i = 0; i < targets->size(); ++i) {
    TargetSpec t = read_target(*(*targets)[i].as_table(), static_cast<int>(i), source, dir);
    for (const auto& u : pb.targets)
      if (u.name == t.name)
        throw ConfigError(source, "targets[" + std::to_string(i) + "].name", t.name, "target name used twice");
    pb.targets.push_back(std::move(t));
  }
  if (pb.options.jacobian == "analytic")
    if (const std::string problem = analytic_jacobian_problem(pb); !problem.empty())
      throw ConfigError(source, "fit.jacobian", "analytic", problem);
  size_t m = 0;
  for (const auto& t : pb.targets) m += t.x.size();
  if (m < pb.parameters.size())
    throw ConfigError(source, "targets", std::to_string(m) + " samples",
                      "fewer target samples than parameters (" + std::to_string(pb.parameters.size()) + ")");
  return pb;
}

FitProblem load_fit_file(const std::string& path) {
  const std::string text = toml_util::read_text_file(path, "fit");
  std::string dir = std::filesystem::path(path).parent_path().string();
  return parse_fit_toml(text, path, dir);
}

}  // namespace knitcal
