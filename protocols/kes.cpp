// KES figures on curves (kes.hpp).
//
// Interpolation and integration go through curve.hpp's `interpolate` and
// `integrate` (GSL linear interpolants; exact on piecewise-linear data), on
// sub-curves cut out here: the tensile branches, and the four monotone legs
// of a shear or bending cycle. A figure the curve cannot give is NaN with the
// reason in `note`; nothing here throws for a curve that is merely too short
// or one-sided, so a partial simulated run still reports what it can.
#include "protocols/json.hpp"
#include "protocols/kes.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <limits>
#include <optional>

#include "sim/errors.hpp"

namespace knitcal {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Short text for notes and the table: 6 significant digits.
std::string short_number(double x) {
  if (std::isnan(x)) return "NaN";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", x);
  return buf;
}

// Units and the SI → KES factor of every figure: kes = si · to_kes.
struct FigureUnits {
  std::string_view name, units, kes_units;
  double to_kes;
};

constexpr FigureUnits kUnits[] = {
    {"EMT", "1", "%", 100.0},
    {"LT", "1", "", 1.0},
    {"WT", "N/m", "gf·cm/cm²", 1.0 / kGfPerCm_in_N_per_m},  // ∫F dε: a force per width
    {"RT", "%", "%", 1.0},
    {"G", "N/m/deg", "gf/cm·deg", 1.0 / kGfPerCm_in_N_per_m},
    {"2HG", "N/m", "gf/cm", 1.0 / kGfPerCm_in_N_per_m},
    {"2HG5", "N/m", "gf/cm", 1.0 / kGfPerCm_in_N_per_m},
    {"B", "N·m²/m", "gf·cm²/cm", 1.0 / kGfCm2PerCm_in_N_m2_per_m},
    {"2HB", "N·m/m", "gf·cm/cm", 1.0 / kGfCmPerCm_in_N_m_per_m},
};

const FigureUnits& units_of(const std::string& name) {
  for (const auto& u : kUnits)
    if (u.name == name) return u;
  std::string known;
  for (const auto& u : kUnits) known += (known.empty() ? "" : ", ") + std::string(u.name);
  throw InputError("unknown KES figure '" + name + "' (known: " + known + ")");
}

KesFigure figure(const std::string& name, double value, std::string note = {}) {
  const FigureUnits& u = units_of(name);
  KesFigure f;
  f.name = name;
  f.value = value;
  f.units = std::string(u.units);
  f.kes_value = to_kes_units(name, value);
  f.kes_units = std::string(u.kes_units);
  f.note = std::move(note);
  return f;
}

void check_inputs(const Curve& curve, const KesOptions& options, const char* kind) {
  if (const std::string p = curve.validate(); !p.empty())
    throw InputError(std::string("KES ") + kind + " figures: inconsistent curve: " + p);
  if (const std::string p = options.validate(); !p.empty())
    throw InputError(std::string("KES ") + kind + " figures: invalid options: " + p);
}

// Empty when x strictly increases along the curve, else where it does not.
std::string increasing_problem(const Curve& c) {
  for (size_t i = 1; i < c.size(); ++i)
    if (!(c.x[i] > c.x[i - 1]))
      return c.x_name + " does not increase from sample " + std::to_string(i - 1) + " (" +
             short_number(c.x[i - 1]) + ") to " + std::to_string(i) + " (" + short_number(c.x[i]) + ")";
  return {};
}

std::string decreasing_problem(const Curve& c) {
  for (size_t i = 1; i < c.size(); ++i)
    if (!(c.x[i] < c.x[i - 1]))
      return c.x_name + " does not decrease from sample " + std::to_string(i - 1) + " (" +
             short_number(c.x[i - 1]) + ") to " + std::to_string(i) + " (" + short_number(c.x[i]) + ")";
  return {};
}

// ---- Shear and bending cycles ------------------------------------------

// A monotone leg of a cycle: on one side of zero (side ±1), |x| increasing
// (loading, dir +1) or decreasing (unloading, dir −1).
struct Leg {
  int side = 0, dir = 0;
  Curve curve;  // every sample labelled Load: the label means nothing here
  double min_abs() const { return std::min(std::abs(curve.x.front()), std::abs(curve.x.back())); }
  double max_abs() const { return std::max(std::abs(curve.x.front()), std::abs(curve.x.back())); }
};

// Cuts the x sequence into legs. The branch column is not used: a cycle
// 0 → +φ → 0 → −φ → 0 is three monotone runs of x but four legs, since the
// run +φ → −φ unloads the positive side and loads the negative one. A step
// that crosses zero is split at the linearly interpolated zero, which then
// ends one leg and starts the next, so both legs reach |x| = 0 however
// coarse the sampling. A step that does not change |x| (a repeated sample
// of a measured curve, a hold, or the duplicated turning point of a loop)
// is skipped: the leg goes on if the next step keeps its direction, and a
// new leg starts from the repeated sample if it turns.
std::vector<Leg> cycle_legs(const Curve& c) {
  std::vector<double> xs, ys;
  for (size_t i = 0; i < c.size(); ++i) {
    if (i > 0 && c.x[i - 1] * c.x[i] < 0) {
      const double t = c.x[i - 1] / (c.x[i - 1] - c.x[i]);
      xs.push_back(0.0);
      ys.push_back(c.y[i - 1] + t * (c.y[i] - c.y[i - 1]));
    }
    xs.push_back(c.x[i]);
    ys.push_back(c.y[i]);
  }
  std::vector<Leg> legs;
  bool open = false;
  for (size_t i = 1; i < xs.size(); ++i) {
    const double mid = 0.5 * (xs[i - 1] + xs[i]);
    const double d = std::abs(xs[i]) - std::abs(xs[i - 1]);
    const int side = mid > 0 ? 1 : mid < 0 ? -1 : 0;
    const int dir = d > 0 ? 1 : d < 0 ? -1 : 0;
    if (side == 0) {
      open = false;
      continue;
    }
    if (dir == 0) continue;
    if (!open || legs.back().side != side || legs.back().dir != dir) {
      Leg leg;
      leg.side = side;
      leg.dir = dir;
      leg.curve.x_name = c.x_name;
      leg.curve.y_name = c.y_name;
      leg.curve.add(xs[i - 1], ys[i - 1]);
      legs.push_back(std::move(leg));
      open = true;
    }
    legs.back().curve.add(xs[i], ys[i]);
  }
  return legs;
}

// The leg of one kind reaching farthest from zero (the first of equals), so
// jitter near zero in measured data or a repeated cycle picks the full leg.
const Leg* find_leg(const std::vector<Leg>& legs, int side, int dir) {
  const Leg* best = nullptr;
  for (const auto& leg : legs)
    if (leg.side == side && leg.dir == dir && (!best || leg.max_abs() > best->max_abs())) best = &leg;
  return best;
}

const char* side_name(int side) { return side > 0 ? "positive" : "negative"; }

// One side's value, or why it is missing.
struct SideValue {
  std::optional<double> value;
  std::string problem;
};

// y of a leg at |x| = at on its side, or the problem.
std::optional<double> leg_value(const Leg* leg, int side, int dir, double at, const std::string& x_units,
                                std::string& problem) {
  const std::string what = std::string(dir > 0 ? "loading" : "unloading") + " leg at " +
                           side_name(side) + " x";
  if (!leg) {
    problem = "no " + what;
    return std::nullopt;
  }
  const double v = interpolate(leg->curve, Branch::Load, side * at);
  if (std::isnan(v)) {
    problem = "the " + what + " covers |x| " + short_number(leg->min_abs()) + "–" +
              short_number(leg->max_abs()) + " " + x_units + ", not " + short_number(at);
    return std::nullopt;
  }
  return v;
}

SideValue side_slope(const std::vector<Leg>& legs, int side, double from, double to,
                     const std::string& x_units) {
  SideValue r;
  const Leg* load = find_leg(legs, side, +1);
  const auto f1 = leg_value(load, side, +1, from, x_units, r.problem);
  if (!f1) return r;
  const auto f2 = leg_value(load, side, +1, to, x_units, r.problem);
  if (!f2) return r;
  // On the negative side both F and x change sign: the slope of F against x
  // is positive for an odd-symmetric curve, like the positive side's.
  r.value = (*f2 - *f1) / (side * to - side * from);
  return r;
}

// Loading minus unloading force at |x| = at, oriented so that a loop that
// dissipates energy is positive on either side: at +a the loading runs above
// the unloading, at −a below it.
SideValue side_hysteresis(const std::vector<Leg>& legs, int side, double at, const std::string& x_units) {
  SideValue r;
  const auto load = leg_value(find_leg(legs, side, +1), side, +1, at, x_units, r.problem);
  if (!load) return r;
  const auto unload = leg_value(find_leg(legs, side, -1), side, -1, at, x_units, r.problem);
  if (!unload) return r;
  r.value = side * (*load - *unload);
  return r;
}

// The ± mean, one side alone (noted), or NaN with both reasons.
KesFigure both_sides(const std::string& name, const SideValue& pos, const SideValue& neg,
                     const std::string& what) {
  if (pos.value && neg.value) return figure(name, 0.5 * (*pos.value + *neg.value));
  if (pos.value)
    return figure(name, *pos.value, "positive side only (" + neg.problem + ")");
  if (neg.value)
    return figure(name, *neg.value, "negative side only (" + pos.problem + ")");
  return figure(name, kNaN, "cannot give " + what + ": " + pos.problem + "; " + neg.problem);
}

std::vector<KesFigure> cycle_figures(const Curve& curve, const std::string& x_units,
                                     const std::string& slope_name, double from, double to,
                                     const std::vector<std::pair<std::string, double>>& widths) {
  const std::vector<Leg> legs = cycle_legs(curve);
  std::vector<KesFigure> out;
  const std::string range = short_number(from) + "–" + short_number(to) + " " + x_units;
  out.push_back(both_sides(slope_name, side_slope(legs, +1, from, to, x_units),
                           side_slope(legs, -1, from, to, x_units), "the slope over " + range));
  for (const auto& [name, at] : widths)
    out.push_back(both_sides(name, side_hysteresis(legs, +1, at, x_units),
                             side_hysteresis(legs, -1, at, x_units),
                             "the hysteresis at ±" + short_number(at) + " " + x_units));
  return out;
}

// ---- Output --------------------------------------------------------------

// Display width of UTF-8 text: its code points (the units hold ·, ², –).
size_t display_width(const std::string& s) {
  size_t n = 0;
  for (unsigned char c : s)
    if ((c & 0xC0) != 0x80) ++n;
  return n;
}

std::string pad(const std::string& s, size_t width, bool right) {
  const std::string fill(width > display_width(s) ? width - display_width(s) : 0, ' ');
  return right ? fill + s : s + fill;
}

std::string json_number(double x) { return std::isfinite(x) ? format_number(x) : "null"; }
std::string json_string(const std::string& s) { return json::string(s); }

}  // namespace

std::string KesOptions::validate() const {
  auto issue = [](const char* key, double x, const std::string& problem) {
    return std::string(key) + ": " + problem + " (got " + format_number(x) + ")";
  };
  const std::pair<const char*, double> all[] = {
      {"max_force_N_per_m", max_force_N_per_m}, {"g_from_deg", g_from_deg},
      {"g_to_deg", g_to_deg},                   {"hg_at_deg", hg_at_deg},
      {"hg5_at_deg", hg5_at_deg},               {"b_from_per_m", b_from_per_m},
      {"b_to_per_m", b_to_per_m},               {"hb_at_per_m", hb_at_per_m},
  };
  for (const auto& [key, x] : all)
    if (!std::isfinite(x)) return issue(key, x, "must be finite");
  if (g_from_deg < 0) return issue("g_from_deg", g_from_deg, "must be non-negative");
  if (!(g_to_deg > g_from_deg))
    return issue("g_to_deg", g_to_deg, "must exceed g_from_deg = " + format_number(g_from_deg));
  if (!(hg_at_deg > 0)) return issue("hg_at_deg", hg_at_deg, "must be positive");
  if (!(hg5_at_deg > 0)) return issue("hg5_at_deg", hg5_at_deg, "must be positive");
  if (b_from_per_m < 0) return issue("b_from_per_m", b_from_per_m, "must be non-negative");
  if (!(b_to_per_m > b_from_per_m))
    return issue("b_to_per_m", b_to_per_m, "must exceed b_from_per_m = " + format_number(b_from_per_m));
  if (!(hb_at_per_m > 0)) return issue("hb_at_per_m", hb_at_per_m, "must be positive");
  return {};
}

std::vector<KesFigure> tensile_figures(const Curve& curve, const KesOptions& options) {
  check_inputs(curve, options, "tensile");
  const Curve load = curve.select(Branch::Load);
  auto all_nan = [](const std::string& why) {
    return std::vector<KesFigure>{figure("EMT", kNaN, why), figure("LT", kNaN, why),
                                  figure("WT", kNaN, why), figure("RT", kNaN, why)};
  };
  if (load.size() < 2) return all_nan("fewer than 2 loading samples");
  if (const std::string p = increasing_problem(load); !p.empty())
    return all_nan("the loading branch is not monotone: " + p);

  // F_m and ε_m: where the loading force first reaches F_m, by inverse linear
  // interpolation on that segment (the force need not be monotone, so GSL's
  // x → y interpolant cannot be inverted as a whole). A curve that stops
  // short of F_m gives its figures at its maximum force, flagged.
  double fm = options.max_force_N_per_m, em = kNaN;
  std::string flag;
  size_t first = load.size();
  if (fm > 0)
    for (size_t i = 0; i < load.size() && first == load.size(); ++i)
      if (load.y[i] >= fm) first = i;
  if (first == 0)
    return all_nan("the first loading sample already has F = " + short_number(load.y[0]) +
                   " N/m ≥ F_m = " + short_number(fm) + " N/m");
  if (first < load.size()) {
    const size_t i = first;
    const double t = (fm - load.y[i - 1]) / (load.y[i] - load.y[i - 1]);
    em = load.x[i - 1] + t * (load.x[i] - load.x[i - 1]);
  } else {
    size_t imax = 0;
    for (size_t i = 1; i < load.size(); ++i)
      if (load.y[i] > load.y[imax]) imax = i;
    if (fm > 0)
      flag = "F_m = " + short_number(fm) + " N/m not reached: figures at the maximum force " +
             short_number(load.y[imax]) + " N/m (strain " + short_number(load.x[imax]) + ")";
    fm = load.y[imax];
    em = load.x[imax];
    if (!(fm > 0)) return all_nan("the loading force is never positive");
  }

  // WT from the first loading sample (zero extension in a protocol run; the
  // force is ~0 below it in measured data). A specimen carries no
  // compression (it buckles; a KES tester reads zero force there), so WT,
  // like WT′ below, counts only the tensile force: a lossless curve that
  // starts in compression then still gives RT = 100 %.
  Curve load_tensile = load;
  for (double& y : load_tensile.y) y = std::max(y, 0.0);
  const double wt = integrate(load_tensile, Branch::Load, load.x.front(), em);
  std::vector<KesFigure> out;
  out.push_back(figure("EMT", em, flag));
  if (em > 0)
    out.push_back(figure("LT", wt / (0.5 * fm * em), flag));
  else
    out.push_back(figure("LT", kNaN, "ε_m = " + short_number(em) + " is not positive"));
  out.push_back(figure("WT", wt, flag));

  // RT: the unloading branch, starting at the turning point. A protocol
  // writes the last loaded state once, as loading; the unloading path starts
  // there, so it is put in front of the unloading samples (else the first
  // unloading step's area would be lost).
  Curve unload = curve.select(Branch::Unload);
  if (unload.empty()) {
    out.push_back(figure("RT", kNaN, "no unloading branch"));
    return out;
  }
  size_t first_unload = 0;
  while (curve.branch[first_unload] != Branch::Unload) ++first_unload;
  if (first_unload > 0 && curve.branch[first_unload - 1] == Branch::Load &&
      curve.x[first_unload - 1] > curve.x[first_unload]) {
    Curve with_turn;
    with_turn.x_name = unload.x_name;
    with_turn.y_name = unload.y_name;
    with_turn.add(curve.x[first_unload - 1], curve.y[first_unload - 1], Branch::Unload);
    for (size_t i = 0; i < unload.size(); ++i) with_turn.add(unload.x[i], unload.y[i], Branch::Unload);
    unload = std::move(with_turn);
  }
  if (unload.size() < 2) {
    out.push_back(figure("RT", kNaN, "the unloading branch has a single sample"));
    return out;
  }
  if (const std::string p = decreasing_problem(unload); !p.empty()) {
    out.push_back(figure("RT", kNaN, "the unloading branch does not return monotonically: " + p));
    return out;
  }
  // WT′ from ε_m (or where unloading starts, if below) back to its end.
  const double top = std::min(em, unload.x.front());
  const double end = unload.x.back();
  if (!(top > end)) {
    out.push_back(figure("RT", kNaN, "the unloading branch lies entirely above ε_m = " + short_number(em)));
    return out;
  }
  // The recovered work, too, counts only the tensile force.
  Curve tensile_part = unload;
  for (double& y : tensile_part.y) y = std::max(y, 0.0);
  const double wt_back = integrate(tensile_part, Branch::Unload, end, top);
  if (!(wt > 0))
    out.push_back(figure("RT", kNaN, "WT = " + short_number(wt) + " N/m is not positive"));
  else
    out.push_back(figure("RT", 100.0 * wt_back / wt, flag));
  return out;
}

std::vector<KesFigure> shear_figures(const Curve& curve, const KesOptions& options) {
  check_inputs(curve, options, "shear");
  return cycle_figures(curve, "deg", "G", options.g_from_deg, options.g_to_deg,
                       {{"2HG", options.hg_at_deg}, {"2HG5", options.hg5_at_deg}});
}

std::vector<KesFigure> bending_figures(const Curve& curve, const KesOptions& options) {
  check_inputs(curve, options, "bending");
  return cycle_figures(curve, "1/m", "B", options.b_from_per_m, options.b_to_per_m,
                       {{"2HB", options.hb_at_per_m}});
}

double to_kes_units(const std::string& name, double value_si) {
  return value_si * units_of(name).to_kes;
}

double from_kes_units(const std::string& name, double kes_value) {
  return kes_value / units_of(name).to_kes;
}

std::string kes_table_text(const std::vector<KesFigure>& figures) {
  std::vector<std::vector<std::string>> rows = {{"figure", "value", "units", "KES value", "KES units", "note"}};
  for (const auto& f : figures)
    rows.push_back({f.name, short_number(f.value), f.units, short_number(f.kes_value), f.kes_units, f.note});
  std::vector<size_t> width(rows[0].size(), 0);
  for (const auto& r : rows)
    for (size_t c = 0; c < r.size(); ++c) width[c] = std::max(width[c], display_width(r[c]));
  std::string out;
  for (const auto& r : rows) {
    std::string line;
    for (size_t c = 0; c < r.size(); ++c) {
      const bool numeric = c == 1 || c == 3;
      const bool last = c + 1 == r.size();
      line += (c ? "  " : "") + (last ? r[c] : pad(r[c], width[c], numeric));
    }
    while (!line.empty() && line.back() == ' ') line.pop_back();
    out += line + "\n";
  }
  return out;
}

std::string kes_json(const std::vector<KesFigure>& figures) {
  std::string out = "{";
  for (size_t i = 0; i < figures.size(); ++i) {
    const auto& f = figures[i];
    out += (i ? ", " : "") + json_string(f.name) + ": {\"value\": " + json_number(f.value) +
           ", \"units\": " + json_string(f.units) + ", \"kes_value\": " + json_number(f.kes_value) +
           ", \"kes_units\": " + json_string(f.kes_units) + ", \"note\": " + json_string(f.note) + "}";
  }
  return out + "}";
}

}  // namespace knitcal
