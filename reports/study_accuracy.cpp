// knitcal study accuracy: what the knobs that trade accuracy for time buy.
//
// Protocols (tensile, shear, bend): one knob at a time around a base setting
// (the load steps the commands use, tolerance 1e-6, 1 anchor iteration, a
// 5 × 5 swatch), each run's curve compared with a fine reference on the same
// swatch (twice the load steps, tolerance 1e-7). The
// swatch-size rows (same loop size, fewer or more loops, base settings) are
// compared with a fine reference one loop bigger than the base, the nearest
// we can afford to the "infinite fabric" the size knob approaches. Error:
// RMS of the difference at the reference's abscissae per branch and leg
// (reports/study.hpp, curve_difference), relative to the reference's max |y|.
//
// A "reference spread" row per protocol, three times the base's load steps
// at the reference's tolerance (hang: half the reference's time step),
// measures how finely the curve is determined at all: where it differs from the reference by more than 2 %, that
// difference is the bound a setting must meet to be recommended.
//
// Hang (dynamic, gravity, top course pinned): time step with converged
// Newton against the paper's one linearised step, compared with a 0.125 ms
// converged reference (quick: 0.5 ms): RMS over nodes of the position difference at the
// final time, relative to the swatch's size (the larger side of its initial
// bounding box).
//
// The recommended default of a protocol is the cheapest setting whose error
// is within kRecommendError of its reference, or within the reference
// spread where that is larger.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <sstream>

#include "protocols/protocol.hpp"
#include "reports/gnuplot.hpp"
#include "reports/study.hpp"
#include "sim/configuration.hpp"
#include "sim/errors.hpp"
#include "sim/presets.hpp"
#include "sim/scenes.hpp"
#include "sim/simulator.hpp"
#include "sim/swatch.hpp"

namespace knitcal {

namespace {

constexpr double kRecommendError = 0.02;  // 2 % of the reference's max |y| (hang: of the swatch size)
// The knob of the row that measures a protocol's reference spread (a second
// fine discretisation compared with the reference); never recommended.
constexpr const char* kSpreadKnob = "reference spread";

struct Setting {
  std::string knob;   // "load_steps", "tolerance", "anchor_iterations", "consistent_friction", "size", "dt", "reference"
  std::string value;  // as shown
  std::vector<std::string> sets;  // protocol: key=value over the base; hang: dt=, single_step=, tolerance=
  int size = 5;
  int reference = 0;  // index of the reference setting it is compared with (itself for a reference)
  bool is_reference = false;
};

struct Row {
  std::string protocol;
  Setting setting;
  double wall_s = NAN;
  double error_rms = NAN, error_max = NAN;
  int paired = 0;
  bool complete = false;
  std::string note;
};

struct ProtocolPlan {
  std::string protocol;
  std::vector<std::string> base;  // base key=value
  std::vector<Setting> settings;  // references first
  double weight;                  // seconds of a base run (estimate)
};

// A protocol's reference spread: the error of its complete spread row
// (NaN if it has none).
double reference_spread(const std::vector<Row>& rows) {
  double spread = NAN;
  for (const Row& r : rows)
    if (r.setting.knob == kSpreadKnob && r.complete) spread = r.error_rms;
  return spread;
}

// Tics at 1, 2, 3 and 5 times the powers of ten inside [lo, hi] of a log axis,
// so that a range narrower than a decade still gets labelled tics.
std::string log_tics(const std::string& axis, double lo, double hi) {
  if (!(lo > 0) || !(hi > lo) || !std::isfinite(hi)) return "";
  std::ostringstream o;
  o << "set " << axis << "tics (";
  bool first = true;
  for (int k = static_cast<int>(std::floor(std::log10(lo))); k <= static_cast<int>(std::ceil(std::log10(hi))); ++k)
    for (double m : {1.0, 2.0, 3.0, 5.0}) {
      const double v = m * std::pow(10.0, k);
      if (v < lo || v > hi) continue;
      o << (first ? "" : ", ") << "\"" << v << "\" " << v;
      first = false;
    }
  o << ")\n";
  return first ? "" : o.str();
}

std::string label(const Setting& s) {
  if (s.is_reference) return "reference " + s.value;
  return s.knob + "=" + s.value;
}

// Hang at one setting: final configuration and wall time.
struct HangRun {
  Eigen::VectorXd config;
  double wall_s = 0;
  bool ok = true;
  std::string note;
  int steps = 0, newton = 0;
  double size_m = 0;
};

HangRun run_hang(int n, double duration, double dt, bool single_step, double tolerance,
                 const std::function<void(double)>& progress) {
  const auto t0 = std::chrono::steady_clock::now();
  HangRun out;
  const SwatchSpec spec = preset_swatch("sweater", "garter", n, n);
  Model model = build_model(build_swatch(spec), preset("sweater").material, scene_effects(Scene::Hang));
  model.layout.prescribe_nodes(course_nodes(model.topology(), -1));
  SimulatorOptions opt;
  opt.time_step = dt;
  opt.newton.tolerance = tolerance;
  opt.newton.single_step = single_step;
  opt.newton.force_scale = characteristic_force(model);
  Simulator sim(model, opt);
  sim.layout_changed();
  const Vec3 e0 = extent(sim.config, static_cast<int>(model.topology().nodes.size()));
  out.size_m = std::max(e0.x(), e0.y());
  try {
    while (sim.time < duration - 1e-12) {
      sim.options().time_step = std::min(dt, duration - sim.time);
      const StepStats st = sim.step();
      ++out.steps;
      out.newton += st.newton_iterations;
      if (!sim.config.allFinite()) {
        out.ok = false;
        out.note = "non-finite state";
        break;
      }
      if (progress) progress(sim.time / duration);
    }
  } catch (const NumericalError& e) {
    out.ok = false;
    out.note = std::string("failed: ") + e.what();
  }
  out.config = sim.config;
  out.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

double rms_position_error(const Eigen::VectorXd& a, const Eigen::VectorXd& b, double size_m) {
  const int nodes = static_cast<int>(std::min(a.size(), b.size()) / kNodeStride);
  double sum2 = 0;
  for (int k = 0; k < nodes; ++k) sum2 += (node_position(a, k) - node_position(b, k)).squaredNorm();
  return std::sqrt(sum2 / std::max(nodes, 1)) / size_m;
}

std::vector<ProtocolPlan> make_plans(bool quick) {
  // Base load steps: those `bench protocols` and the study brief use (tensile
  // 15 at F_m = 5 N/m, shear 8, bend 6); quick: a few per leg on 4 × 4.
  const int n = quick ? 4 : 5;
  std::vector<ProtocolPlan> plans;
  auto protocol_plan = [&](const std::string& name, std::vector<std::string> base, int ls, double weight) {
    ProtocolPlan p{name, std::move(base), {}, weight};
    p.base.push_back("load_steps=" + std::to_string(ls));
    // The reference refines the discretisation only: 1e-8 made Newton fail
    // near round-off and the protocol halve its load steps (a quick shear
    // reference took 151 load steps), and 3 anchor iterations change the
    // friction model's answer rather than refine it, so they are a knob row
    // compared with this reference instead.
    const std::vector<std::string> fine = {"load_steps=" + std::to_string(2 * ls), "tolerance=1e-7"};
    // References: 0 on the base swatch, 1 one loop bigger (size rows).
    p.settings.push_back({"reference", std::to_string(n) + "x" + std::to_string(n), fine, n, 0, true});
    if (!quick)
      p.settings.push_back({"reference", std::to_string(n + 1) + "x" + std::to_string(n + 1), fine, n + 1, 1, true});
    // A second fine discretisation (three times the base's load steps): its
    // difference from the reference is how finely the protocol's curve is
    // determined at all. On a path that converges under refinement it is
    // small; here friction (anchors projected per load step) and snapping
    // between neighbouring equilibria make it large, and no setting can be
    // told apart from the reference by less than it.
    p.settings.push_back({kSpreadKnob, "ls" + std::to_string(3 * ls) + " tol1e-7",
                          {"load_steps=" + std::to_string(3 * ls), "tolerance=1e-7"}, n, 0, false});
    p.settings.push_back({"base", "ls" + std::to_string(ls) + " tol1e-6 anchors1", {}, n, 0, false});
    std::vector<int> fewer = quick ? std::vector<int>{ls / 2} : std::vector<int>{ls / 4, ls / 2};
    for (int l : fewer)
      if (l >= 2) p.settings.push_back({"load_steps", std::to_string(l), {"load_steps=" + std::to_string(l)}, n, 0, false});
    for (const char* tol : quick ? std::vector<const char*>{} : std::vector<const char*>{"1e-3", "1e-4"})
      p.settings.push_back({"tolerance", tol, {std::string("tolerance=") + tol}, n, 0, false});
    p.settings.push_back({"anchor_iterations", "3", {"anchor_iterations=3"}, n, 0, false});
    if (!quick) {
      // Friction solved to consistency within each solve: like the anchor
      // iterations, a different friction answer, shown with its cost.
      p.settings.push_back({"consistent_friction", "true", {"consistent_friction=true"}, n, 0, false});
      for (int s : {n - 1, n, n + 1})
        p.settings.push_back({"size", std::to_string(s) + "x" + std::to_string(s), {}, s, 1, false});
    }
    plans.push_back(p);
  };
  protocol_plan("tensile", {"protocol=tensile", "max_force_N_per_m=5"}, quick ? 4 : 15, 8);
  protocol_plan("shear", {"protocol=shear"}, quick ? 3 : 8, 6);
  protocol_plan("bend", {"protocol=bend", "max_curvature_per_m=150"}, quick ? 4 : 6, 4);
  // Hang: sets are dt (ms), single_step, tolerance.
  ProtocolPlan h{"hang", {}, {}, 6};
  const int hn = quick ? 4 : 5;
  h.settings.push_back({"reference", "dt0.125ms Newton tol1e-8", {"dt=0.125", "single_step=0", "tolerance=1e-8"}, hn, 0, true});
  if (quick) h.settings[0].sets[0] = "dt=0.5";
  if (quick) h.settings[0].value = "dt0.5ms Newton tol1e-8";
  // Its spread: half the reference's step.
  const double h_spread = quick ? 0.25 : 0.0625;
  h.settings.push_back({kSpreadKnob, (quick ? "dt0.25ms" : "dt0.0625ms") + std::string(" Newton tol1e-8"),
                        {"dt=" + std::to_string(h_spread), "single_step=0", "tolerance=1e-8"}, hn, 0, false});
  const std::vector<double> dts = quick ? std::vector<double>{2} : std::vector<double>{4, 2, 1, 0.5, 0.25};
  for (double dt : dts) {
    char v[32];
    std::snprintf(v, sizeof v, "%gms", dt);
    h.settings.push_back({"dt Newton", v, {"dt=" + std::to_string(dt), "single_step=0", "tolerance=1e-6"}, hn, 0, false});
  }
  for (double dt : quick ? std::vector<double>{1} : std::vector<double>{2, 1, 0.5, 0.25}) {
    char v[32];
    std::snprintf(v, sizeof v, "%gms", dt);
    h.settings.push_back({"dt single-step", v, {"dt=" + std::to_string(dt), "single_step=1", "tolerance=1e-6"}, hn, 0, false});
  }
  plans.push_back(h);
  return plans;
}

double get_set(const std::vector<std::string>& sets, const std::string& key) {
  for (const std::string& s : sets)
    if (s.rfind(key + "=", 0) == 0) return std::stod(s.substr(key.size() + 1));
  return NAN;
}

// Estimated relative cost of a setting, for the progress estimate: load
// steps over the base's, times the swatch area.
double cost(const ProtocolPlan& p, const Setting& s, double base_ls, int base_n) {
  double f = 1;
  const double ls = get_set(s.sets, "load_steps");
  if (std::isfinite(ls)) f *= ls / base_ls;
  if (s.is_reference) f *= 1.6;  // tighter tolerance, more anchor iterations
  const double dt = get_set(s.sets, "dt");
  if (std::isfinite(dt)) f = 1.0 / dt;
  return p.weight * f * s.size * s.size / (base_n * base_n);
}

// A labelled point of a log–log scatter.
struct Labelled {
  double t, e;
  std::string text;
};

// Where each point's label goes so that no two overlap, in the plot's pixels
// (log axes over [xlo, xhi] × [ylo, yhi], about 540 × 500 px of plot area left
// of the key; 9-point labels ≈ 6 px per character and 13 px high). A label
// starts beside its point, on its left when it would run past the right edge,
// and moves up a line at a time past the labels already placed. Returns, per
// point, the y (in data units) to anchor its label at and whether it is on
// the left; the points themselves stay where they are.
std::vector<std::pair<double, bool>> place_labels(const std::vector<Labelled>& points, double xlo, double xhi,
                                                  double ylo, double yhi) {
  const double px_x = 540 / std::log10(std::max(xhi / xlo, 1.0001));
  const double px_y = 500 / std::log10(std::max(yhi / ylo, 1.0001));
  const double right_edge = std::log10(xhi) * px_x;
  struct Box {
    double x0, x1, y0, y1;
  };
  std::vector<Box> placed;
  std::vector<std::pair<double, bool>> out;
  for (const Labelled& l : points) {
    const double width = 6.0 * l.text.size(), px = std::log10(l.t) * px_x;
    const bool left = px + 8 + width > right_edge;
    const double x0 = left ? px - 8 - width : px + 8, x1 = x0 + width;
    double y0 = std::log10(l.e) * px_y;
    for (bool moved = true; moved;) {
      moved = false;
      for (const Box& b : placed)
        if (x0 < b.x1 && b.x0 < x1 && y0 < b.y1 && b.y0 < y0 + 13) {
          y0 = b.y1;
          moved = true;
        }
    }
    placed.push_back({x0, x1, y0, y0 + 13});
    out.emplace_back(std::pow(10.0, y0 / px_y), left);
  }
  return out;
}

void pareto_plot(StudyOutput& out, const std::string& protocol, const std::vector<Row>& rows,
                 const std::string& x_note) {
  const std::string name = "accuracy_" + protocol + ".png";
  GnuplotFigure fig(out.temp_path(name), 900, 620);
  std::ostringstream pts, pts_left, front;
  double tmin = INFINITY, tmax = 0, emin = INFINITY, emax = 0;
  std::vector<Labelled> labelled;
  // Errors of exactly 0 (a knob that changed nothing) are shown at a floor
  // of 1e-6 so that they stay on the log axis.
  // Drawn as a line: the floor under which settings cannot be told apart
  // (a log axis: only a positive spread).
  double spread = reference_spread(rows);
  if (!(spread > 0)) spread = NAN;
  for (const Row& r : rows) {
    if (r.setting.is_reference || r.setting.knob == kSpreadKnob || !std::isfinite(r.error_rms) ||
        !std::isfinite(r.wall_s))
      continue;
    const double e = std::max(r.error_rms, 1e-6), t = std::max(r.wall_s, 1e-3);
    labelled.push_back({t, e, label(r.setting)});
    tmin = std::min(tmin, t);
    tmax = std::max(tmax, t);
    emin = std::min(emin, e);
    emax = std::max(emax, e);
  }
  if (labelled.empty()) {
    pts << "1 1 \"no finite errors\" 1\n";
    tmin = emin = 0.5;
    tmax = emax = 2;
  }
  const double ylo = std::min({emin, kRecommendError, std::isfinite(spread) ? spread : 1.0}) / 3;
  const double yhi = std::max({emax, kRecommendError, std::isfinite(spread) ? spread : 0.0}) * 3;
  const auto anchors = place_labels(labelled, tmin / 1.6, tmax * 1.6, ylo, yhi);
  for (size_t i = 0; i < labelled.size(); ++i)
    (anchors[i].second ? pts_left : pts) << labelled[i].t << " " << labelled[i].e << " \"" << labelled[i].text
                                         << "\" " << anchors[i].first << "\n";
  // The Pareto front: by time, keep each point that beats every cheaper one.
  std::vector<Labelled> by_time = labelled;
  std::stable_sort(by_time.begin(), by_time.end(),
                   [](const Labelled& a, const Labelled& b) { return a.t < b.t || (a.t == b.t && a.e < b.e); });
  double best = INFINITY;
  for (const Labelled& l : by_time)
    if (l.e < best) {
      front << l.t << " " << l.e << "\n";
      best = l.e;
    }
  if (front.str().empty()) front << tmin << " " << emin << "\n";
  const std::string d_pts = fig.data("points.dat", pts.str());
  const std::string d_left = pts_left.str().empty() ? "" : fig.data("points_left.dat", pts_left.str());
  const std::string d_front = fig.data("front.dat", front.str());
  auto& s = fig.script();
  s << "set title " << gp_quote("accuracy vs time: " + protocol + " (" + x_note + ")") << "\n"
    << "set logscale xy\n"
    << "set xlabel 'wall time, s'\nset ylabel " << gp_quote("RMS error / reference") << "\n"
    << "set xrange [" << tmin / 1.6 << ":" << tmax * 1.6 << "]\n"
    << log_tics("x", tmin / 1.6, tmax * 1.6)
    << "set yrange [" << ylo << ":" << yhi << "]\n"
    << "set grid\nset key outside right top vertical\n"
    << "plot " << d_front << " using 1:2 with lines lw 2 lc rgb '#1f77b4' title 'Pareto front', "
    << d_pts << " using 1:2 with points pt 7 ps 1.4 lc rgb '#d62728' title 'settings', "
    << d_pts << " using 1:4:3 with labels offset char 1,0.6 left font ',9' notitle, "
    << (d_left.empty() ? "" : d_left + " using 1:2 with points pt 7 ps 1.4 lc rgb '#d62728' notitle, " + d_left +
                                  " using 1:4:3 with labels offset char -1,0.6 right font ',9' notitle, ")
    << kRecommendError << " with lines dt 2 lc rgb '#555555' title '" << 100 * kRecommendError << " %'";
  if (std::isfinite(spread))
    s << ", " << spread << " with lines dt 4 lw 2 lc rgb '#2ca02c' title "
      << gp_quote("reference spread " + study_number(100 * spread, "%.2g") + " %");
  s << "\n";
  fig.run();
}

}  // namespace

StudyResult run_accuracy_study(const StudyOptions& options) {
  StudyOutput out(options.output_dir);
  const std::vector<ProtocolPlan> plans = make_plans(options.quick);
  double total = 0;
  std::vector<std::vector<double>> costs;
  for (const ProtocolPlan& p : plans) {
    const double base_ls = p.protocol == "hang" ? 1 : get_set(p.base, "load_steps");
    costs.emplace_back();
    for (const Setting& s : p.settings) {
      costs.back().push_back(cost(p, s, base_ls, p.settings[0].size));
      total += costs.back().back();
    }
  }
  StudyProgress progress("accuracy", total, options.progress);
  double done = 0;
  const Material material = preset("sweater").material;
  std::vector<Row> rows;
  std::map<std::string, std::string> recommended;
  StudyResult result;
  for (size_t pi = 0; pi < plans.size(); ++pi) {
    const ProtocolPlan& p = plans[pi];
    std::vector<Row> prow;
    std::vector<ProtocolResult> refs(2);
    std::vector<HangRun> href(1);
    for (size_t si = 0; si < p.settings.size(); ++si) {
      const Setting& s = p.settings[si];
      const std::string what = p.protocol + " " + label(s);
      const double w = costs[pi][si];
      auto report = [&](double fraction) { progress.update(done + w * fraction, what); };
      Row row;
      row.protocol = p.protocol;
      row.setting = s;
      if (p.protocol == "hang") {
        const double duration = options.quick ? 0.01 : 0.05;
        const HangRun h = run_hang(s.size, duration, 1e-3 * get_set(s.sets, "dt"), get_set(s.sets, "single_step") > 0,
                                   get_set(s.sets, "tolerance"), report);
        row.wall_s = h.wall_s;
        row.complete = h.ok;
        row.note = h.note;
        if (s.is_reference) {
          href[0] = h;
          row.error_rms = row.error_max = 0;
        } else if (h.ok && href[0].ok) {
          row.error_rms = rms_position_error(h.config, href[0].config, href[0].size_m);
        }
        row.note += (row.note.empty() ? "" : "; ") + std::to_string(h.steps) + " steps, " + std::to_string(h.newton) +
                    " Newton iterations";
      } else {
        ProtocolOptions o;
        for (const std::string& kv : p.base) set_protocol_option(o, kv);
        for (const std::string& kv : s.sets) set_protocol_option(o, kv);
        const SwatchSpec spec = preset_swatch("sweater", "garter", s.size, s.size);
        ProtocolResult r;
        try {
          r = run_protocol(spec, material, protocol_effects(o), o,
                           [&](double f, const std::string&) { report(f); });
          row.complete = r.complete;
          if (!r.complete) row.note = "incomplete: " + r.stop_reason;
        } catch (const NumericalError& e) {
          row.note = std::string("failed: ") + e.what();
        }
        row.wall_s = r.wall_s;
        if (s.is_reference) {
          refs[s.reference] = r;
          row.error_rms = row.error_max = 0;
          row.paired = static_cast<int>(r.curve.size());
        } else if (!r.curve.empty() && !refs[s.reference].curve.empty()) {
          const CurveDifference d = curve_difference(r.curve, refs[s.reference].curve);
          row.error_rms = d.rms;
          row.error_max = d.max;
          row.paired = d.paired;
        }
        row.note += (row.note.empty() ? "" : "; ") + std::to_string(r.load_steps) + " load steps, " +
                    std::to_string(r.newton_iterations) + " Newton iterations";
      }
      done += w;
      progress.update(done, what + " done", true);
      prow.push_back(row);
    }
    // Recommendation: the cheapest non-reference setting within the error
    // bound, among those compared with the base-swatch reference (size rows
    // get their own line).
    // The bound is 2 %, or the protocol's reference spread where that is
    // larger: a setting closer to the reference than a second fine
    // discretisation is as good as the reference can tell (the size rows,
    // against a bigger swatch's reference, get the same bound).
    const double spread = reference_spread(prow);
    const double bound = std::isfinite(spread) ? std::max(kRecommendError, spread) : kRecommendError;
    // The reference itself is a candidate too, its error being the spread
    // (its distance from the other fine discretisation): where no cheaper
    // setting comes within the bound, the reference's settings are the
    // recommendation.
    for (int ref : {0, 1}) {
      const Row* best = nullptr;
      double best_error = NAN;
      for (const Row& r : prow) {
        if (r.setting.knob == kSpreadKnob || r.setting.reference != ref || !r.complete) continue;
        const double e = r.setting.is_reference ? (ref == 0 ? spread : NAN) : r.error_rms;
        if (std::isfinite(e) && e <= bound && (!best || r.wall_s < best->wall_s)) {
          best = &r;
          best_error = e;
        }
      }
      bool any = false;
      for (const Row& r : prow) any = any || (!r.setting.is_reference && r.setting.reference == ref);
      if (!any) continue;
      const std::string key = p.protocol + (ref == 1 ? " (swatch size)" : "");
      const std::string why =
          bound > kRecommendError
              ? "the reference spread, " + study_number(100 * bound, "%.2g") +
                    " %: the curve is not determined more finely than that"
              : study_number(100 * kRecommendError, "%g") + " %";
      // A recommended reference is named by its settings, which is what a
      // user would set.
      std::string name = best ? label(best->setting) : "";
      if (best && best->setting.is_reference) {
        name += " (";
        for (size_t k = 0; k < best->setting.sets.size(); ++k) name += (k ? ", " : "") + best->setting.sets[k];
        name += ")";
      }
      recommended[key] = best ? name + ": error " + study_number(100 * best_error, "%.2g") +
                                    " %, " + study_number(best->wall_s, "%.2f") + " s (bound " + why + ")"
                              : "none within " + why;
    }
    pareto_plot(out, p.protocol, prow,
                p.protocol == "hang" ? "RMS node position error at the final time / swatch size"
                                     : "RMS curve error / reference max |y|");
    rows.insert(rows.end(), prow.begin(), prow.end());
  }

  std::ostringstream csv, md;
  csv << "protocol,knob,value,swatch,reference,complete,wall_s,error_rms,error_max,paired_samples,note\n";
  md << "# Accuracy against time\n\n"
     << "Garter swatches with the sweater preset" << (options.quick ? " (quick version)" : "") << ". "
     << "Protocols: each knob varied alone around the base setting and compared with a fine reference on the "
        "same swatch (twice the load steps, tolerance 1e-7, 1 anchor iteration); the swatch-size rows (same "
        "loop size, base settings) are compared with a fine reference one loop bigger than the base swatch. "
        "Error: RMS (max) of the curve difference at the reference's abscissae per branch and leg, relative to the "
        "reference's max |y|. Hang (top course pinned, gravity, dynamic, "
     << (options.quick ? "0.01" : "0.05")
     << " s): RMS node position difference at the final time from the converged reference, relative to the "
        "swatch size.\n\n"
     << "| protocol | knob | value | swatch | time, s | error RMS (max) | note |\n|---|---|---|---|---|---|---|\n";
  for (const Row& r : rows) {
    const std::string sw = std::to_string(r.setting.size) + "x" + std::to_string(r.setting.size);
    csv << r.protocol << "," << csv_cell(r.setting.knob) << "," << csv_cell(r.setting.value) << "," << sw << ","
        << (r.setting.is_reference ? "self" : r.setting.reference == 1 ? "bigger swatch" : "same swatch") << ","
        << (r.complete ? 1 : 0) << "," << json_number(r.wall_s) << "," << json_number(r.error_rms) << ","
        << json_number(r.error_max) << "," << r.paired << "," << csv_cell(r.note) << "\n";
    md << "| " << r.protocol << " | " << r.setting.knob << " | " << r.setting.value << " | " << sw << " | "
       << study_number(r.wall_s, "%.2f") << " | " << study_number(100 * r.error_rms, "%.3g") << " %"
       << (std::isfinite(r.error_max) ? " (" + study_number(100 * r.error_max, "%.3g") + " %)" : std::string())
       << " | " << r.note << " |\n";
    std::ostringstream j;
    j << "{\"study\": \"accuracy\", \"protocol\": " << json_string(r.protocol) << ", \"knob\": "
      << json_string(r.setting.knob) << ", \"value\": " << json_string(r.setting.value) << ", \"swatch\": "
      << json_string(sw) << ", \"reference\": "
      << json_string(r.setting.is_reference ? "self" : r.setting.reference == 1 ? "bigger swatch" : "same swatch")
      << ", \"complete\": " << (r.complete ? "true" : "false") << ", \"wall_s\": " << json_number(r.wall_s)
      << ", \"error_rms\": " << json_number(r.error_rms) << ", \"error_max\": " << json_number(r.error_max)
      << ", \"paired_samples\": " << r.paired << ", \"note\": " << json_string(r.note) << "}";
    result.json_rows.push_back(j.str());
  }
  md << "\n## Recommended defaults\n\nThe cheapest setting within " << 100 * kRecommendError
     << " % RMS of its reference, or within the protocol's reference spread (the row `" << kSpreadKnob
     << "`: three times the base's load steps against the reference's two; hang: half the reference's time "
        "step) where that is larger. The reference is a candidate too, with the spread as its error.\n\n";
  for (const auto& [k, v] : recommended) md << "- " << k << ": " << v << "\n";
  md << "\nPlots: ";
  for (const ProtocolPlan& p : plans) md << "accuracy_" << p.protocol << ".png ";
  md << "\n\nTotal " << study_number(progress.elapsed_s(), "%.0f") << " s.\n";
  out.write("accuracy.csv", csv.str());
  out.write("accuracy.md", md.str());
  result.markdown = md.str();
  result.files = out.commit();
  result.wall_s = progress.elapsed_s();
  return result;
}

}  // namespace knitcal
