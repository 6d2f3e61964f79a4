#include "reports/report.hpp"

#include <stdlib.h>
#include <sys/stat.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <numeric>
#include <sstream>

#include "protocols/curve.hpp"
#include "reports/gnuplot.hpp"
#include "reports/render.hpp"
#include "sim/errors.hpp"

namespace knitcal {

namespace fs = std::filesystem;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// Line colours for energy terms (black: their sum).
const char* const kTermColours[10] = {"#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd",
                                      "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf"};

// ---------------------------------------------------------------------------
// Formatting.

std::string num(double v, int digits = 4) {
  if (!std::isfinite(v)) return std::isnan(v) ? "—" : (v > 0 ? "∞" : "−∞");
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return buf;
}

// Markdown table cell text: pipes escaped, newlines flattened.
std::string cell(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '|') out += "\\|";
    else if (c == '\n') out += ' ';
    else out += c;
  }
  return out;
}

// A file-name-safe version of a target or parameter name.
std::string safe_name(const std::string& s) {
  std::string out;
  for (char c : s) out += std::isalnum(static_cast<unsigned char>(c)) || c == '-' ? c : '_';
  return out.empty() ? "unnamed" : out;
}

void minmax(const std::vector<double>& v, double& lo, double& hi) {
  for (double x : v)
    if (std::isfinite(x)) {
      lo = std::min(lo, x);
      hi = std::max(hi, x);
    }
}

struct Range {
  double lo = std::numeric_limits<double>::infinity();
  double hi = -std::numeric_limits<double>::infinity();
  void add(const std::vector<double>& v) { minmax(v, lo, hi); }
  void add(double x) {
    if (std::isfinite(x)) {
      lo = std::min(lo, x);
      hi = std::max(hi, x);
    }
  }
  std::string gp(double pad = 0.05) const { return gp_range(lo, hi, pad); }
};

// An energy unit for values up to `max_abs` J: J, mJ, µJ, nJ.
std::pair<double, std::string> energy_unit(double max_abs) {
  if (max_abs >= 1) return {1, "J"};
  if (max_abs >= 1e-3) return {1e3, "mJ"};
  if (max_abs >= 1e-6) return {1e6, "µJ"};
  return {1e9, "nJ"};
}

// The energy each force term takes over [a, b] of the loading branch: its
// per-sample energy (CurveData::energies) interpolated linearly in x at the
// two ends (protocols' interpolate(), on the loading samples). Largest gain
// first; empty when the file holds no per-sample energies, or when an end
// lies outside the branch or the branch's x is not monotone (interpolate's
// NaN or InputError: then no term can be credited).
std::vector<std::pair<std::string, double>> energy_taken(const CurveData& c, double a, double b) {
  std::vector<std::pair<std::string, double>> out;
  for (const auto& [name, e] : c.energies) {
    Curve term;
    for (size_t i = 0; i < c.x.size(); ++i)
      if (c.branch[i] == 0) term.add(c.x[i], e[i]);
    double de;
    try {
      de = interpolate(term, Branch::Load, b) - interpolate(term, Branch::Load, a);
    } catch (const InputError&) {
      return {};
    }
    if (!std::isfinite(de)) return {};
    out.emplace_back(name, de);
  }
  std::stable_sort(out.begin(), out.end(), [](auto& p, auto& q) { return p.second > q.second; });
  return out;
}

// Samples of one branch as gnuplot blocks: every maximal run of consecutive
// samples on that branch is its own polyline (a shear or bending cycle
// loads twice, at +φ and −φ).
std::string branch_blocks(const CurveData& c, int branch) {
  std::ostringstream o;
  o.precision(10);
  bool open = false;
  for (size_t i = 0; i < c.x.size(); ++i) {
    if (c.branch[i] != branch) {
      if (open) o << "\n\n";
      open = false;
      continue;
    }
    // Start each run at the previous sample too, so the branches join up.
    if (!open && i > 0) o << c.x[i - 1] << " " << c.y[i - 1] << "\n";
    o << c.x[i] << " " << c.y[i] << "\n";
    open = true;
  }
  return o.str();
}

// ---------------------------------------------------------------------------
// The staging folder and the commit.

class Output {
 public:
  explicit Output(const std::string& dir) {
    std::string d = dir;
    while (d.size() > 1 && d.back() == '/') d.pop_back();
    if (d.empty()) throw InputError("report: empty output folder name");
    target_ = fs::absolute(d).lexically_normal();
    std::error_code ec;
    if (fs::exists(target_, ec) && !fs::is_directory(target_, ec))
      throw InputError(dir + ": cannot write the report there: it is a file, not a folder");
    existed_ = fs::is_directory(target_, ec);
    if (!existed_) {
      // Parent folders are created (mkdir -p); the report folder itself
      // appears only complete, by the final rename.
      fs::create_directories(target_.parent_path(), ec);
      if (ec || !fs::is_directory(target_.parent_path()))
        throw InputError(dir + ": cannot create the output folder '" +
                         target_.parent_path().string() + "': " +
                         (ec ? ec.message() : std::string("not a folder")));
    }
    std::string tmpl = existed_ ? (target_ / ".report.tmp-XXXXXX").string()
                                : target_.string() + ".tmp-XXXXXX";
    if (!::mkdtemp(tmpl.data()))
      throw InputError(dir + ": cannot write into the output folder '" +
                       (existed_ ? target_ : target_.parent_path()).string() +
                       "': " + std::strerror(errno));
    staging_ = tmpl;
    // mkdtemp makes the folder private (0700); the report gets the usual
    // permissions (0777 less the umask) since it is renamed into place.
    const mode_t mask = ::umask(0);
    ::umask(mask);
    fs::permissions(staging_, static_cast<fs::perms>(0777 & ~mask), ec);
  }
  ~Output() {
    if (!staging_.empty()) {
      std::error_code ec;
      fs::remove_all(staging_, ec);
    }
  }
  Output(const Output&) = delete;
  Output& operator=(const Output&) = delete;

  // Path of a file in the staging folder.
  std::string path(const std::string& name) const { return (staging_ / name).string(); }

  void write_text(const std::string& name, const std::string& text) {
    std::ofstream out(staging_ / name, std::ios::binary);
    out << text;
    out.close();
    if (!out) throw InputError(target_.string() + ": cannot write " + name);
  }

  // Moves everything into place; `files` in order (report.md last).
  void commit(const std::vector<std::string>& files) {
    std::error_code ec;
    if (!existed_ && !fs::exists(target_, ec)) {
      fs::rename(staging_, target_, ec);
      if (!ec) {
        staging_.clear();
        return;
      }
    }
    fs::create_directories(target_, ec);
    for (const std::string& f : files) {
      fs::rename(staging_ / f, target_ / f, ec);
      if (ec)
        throw InputError(target_.string() + ": cannot move " + f + " into place: " + ec.message());
    }
  }

  std::string dir() const { return target_.string(); }

 private:
  fs::path target_, staging_;
  bool existed_ = false;
};

// ---------------------------------------------------------------------------
// The report being built: figures in order and the markdown text.

struct Builder {
  const ResultFile& rf;
  const ReportOptions& opt;
  Output& out;
  std::ostringstream md;
  std::vector<std::string> files;

  // Renders a figure (the callback fills it) as NAME.png and links it.
  template <class Fill>
  void figure(const std::string& name, const std::string& caption, int w, int h, Fill&& fill) {
    const std::string file = name + ".png";
    GnuplotFigure fig(out.path(file), w, h);
    fill(fig);
    fig.run();
    files.push_back(file);
    md << "![" << caption << "](" << file << ")\n\n";
  }
};

void header(Builder& b) {
  const ResultFile& rf = b.rf;
  auto& md = b.md;
  md << "# knitcal report: " << fs::path(rf.path()).filename().string() << "\n\n";
  md << "| | |\n|---|---|\n";
  md << "| file | `" << cell(rf.path()) << "` |\n";
  md << "| kind | " << to_string(rf.kind()) << " |\n";
  if (auto c = rf.attr_string("/", "command")) md << "| command | `" << cell(*c) << "` |\n";
  if (auto p = rf.attr_string("/", "protocol")) md << "| protocol | " << cell(*p) << " |\n";
  if (auto d = rf.attr_string("/", "direction")) md << "| direction | " << cell(*d) << " |\n";
  if (rf.has_model()) {
    const auto pattern = rf.attr_string("/topology", "pattern").value_or("?");
    const auto courses = rf.attr_number("/topology", "courses");
    const auto wales = rf.attr_number("/topology", "wales");
    md << "| swatch | " << cell(pattern);
    if (courses && wales) md << ", " << num(*courses) << " courses × " << num(*wales) << " wales";
    md << " |\n";
  }
  if (auto m = rf.attr_string("/parameters", "material")) md << "| material | " << cell(*m) << " |\n";
  if (auto r = rf.attr_number("/parameters", "yarn_radius"))
    md << "| yarn radius | " << num(*r * 1e3) << " mm |\n";
  if (auto e = rf.attr_string("/effects", "active")) md << "| effects | " << cell(*e) << " |\n";
  md << "| frames | " << rf.frame_count() << " |\n\n";
}

// ---------------------------------------------------------------------------
// Protocol runs.

void curve_section(Builder& b, const CurveData& c) {
  auto& md = b.md;
  const std::string protocol = b.rf.root_string("protocol");
  const std::string direction = b.rf.root_string("direction");
  md << "## Curve\n\n";
  size_t n_load = 0, n_unload = 0;
  for (int br : c.branch) (br == 1 ? n_unload : n_load)++;
  // A swing is a free decay against time: one branch, not a load cycle.
  const bool decay = c.x_name == "time_s";
  if (decay) md << c.x.size() << " samples of the free decay";
  else md << c.x.size() << " samples: " << n_load << " loading, " << n_unload << " unloading";
  if (!c.complete) md << ". **Incomplete run**: " << cell(c.stop_reason);
  md << ".\n\n";
  if (c.x.empty()) return;
  const auto regimes = b.rf.regimes();
  // The regime pieces' ends on the loading branch and the energy each term
  // takes over each, shared by the plot and the table.
  double edges[4] = {kNaN, kNaN, kNaN, kNaN};
  std::vector<std::pair<std::string, double>> taken[3];
  if (regimes) {
    for (size_t i = 0; i < c.x.size(); ++i)
      if (c.branch[i] == 0) {
        edges[0] = std::isnan(edges[0]) ? c.x[i] : std::min(edges[0], c.x[i]);
        edges[3] = std::isnan(edges[3]) ? c.x[i] : std::max(edges[3], c.x[i]);
      }
    edges[1] = regimes->breaks[0];
    edges[2] = regimes->breaks[1];
    for (int k = 0; k < 3; ++k) taken[k] = energy_taken(c, edges[k], edges[k + 1]);
  }
  b.figure("curve", decay ? "curve: free decay against time" : "curve: loading and unloading branches", 900, 600,
           [&](GnuplotFigure& fig) {
    Range xr, yr;
    xr.add(c.x);
    yr.add(c.y);
    auto& s = fig.script();
    std::string title = (protocol.empty() ? std::string("curve") : protocol) +
                        (direction.empty() ? "" : " (" + direction + ")");
    if (!c.complete) title += " — incomplete (the report gives why)";
    s << "set title " << gp_quote(title) << "\n"
      << "set xlabel " << gp_quote(column_label(c.x_name)) << "\n"
      << "set ylabel " << gp_quote(column_label(c.y_name)) << "\n"
      << "set xrange " << xr.gp() << "\nset yrange " << yr.gp(0.08) << "\n"
      << "set grid lc rgb '#dddddd'\nset key top left box opaque\n"
      << "set xzeroaxis lt -1 lw 0.5\n";
    std::vector<std::string> plots;
    if (n_load > 0)
      plots.push_back(fig.data("load.dat", branch_blocks(c, 0)) +
                      " using 1:2 with linespoints lw 2 pt 7 ps 0.8 lc rgb '#1f5fbf' title " +
                      (decay ? "'free decay'" : "'loading'"));
    if (n_unload > 0)
      plots.push_back(fig.data("unload.dat", branch_blocks(c, 1)) +
                      " using 1:2 with linespoints lw 2 dt 2 pt 6 ps 0.9 lc rgb '#d62728' title 'unloading'");
    if (regimes) {
      // Three fitted line pieces over the loading range, split at the breaks.
      std::vector<double> lx, ly;
      for (size_t i = 0; i < c.x.size(); ++i)
        if (c.branch[i] == 0) {
          lx.push_back(c.x[i]);
          ly.push_back(c.y[i]);
        }
      std::ostringstream d;
      d.precision(10);
      for (int k = 0; k < 3; ++k) {
        double icpt;
        if (!regimes->intercepts.empty()) {
          icpt = regimes->intercepts[k];
        } else {
          // Without intercepts: the line of that slope through the mean of the piece's samples.
          double sum = 0;
          int cnt = 0;
          for (size_t i = 0; i < lx.size(); ++i)
            if (lx[i] >= edges[k] && lx[i] <= edges[k + 1]) {
              sum += ly[i] - regimes->slopes[k] * lx[i];
              ++cnt;
            }
          icpt = cnt ? sum / cnt : 0;
        }
        for (double xx : {edges[k], edges[k + 1]}) d << xx << " " << icpt + regimes->slopes[k] * xx << "\n";
        d << "\n\n";
      }
      plots.push_back(fig.data("regimes.dat", d.str()) +
                      " using 1:2 with lines lw 3 lc rgb '#2ca02c' title 'three regimes (fit)'");
      // Each piece named by the term that takes the most energy over it.
      for (int k = 0; k < 3; ++k) {
        if (taken[k].empty() || !(taken[k].front().second > 0)) continue;
        s << "set label " << 10 + k << " " << gp_quote(taken[k].front().first) << " at first "
          << 0.5 * (edges[k] + edges[k + 1]) << ", graph 0.90 center tc rgb '#2ca02c'\n";
      }
      for (int k = 0; k < 2; ++k)
        s << "set arrow " << k + 1 << " from first " << regimes->breaks[k]
          << ", graph 0 to first " << regimes->breaks[k]
          << ", graph 1 nohead dt 3 lw 1.5 lc rgb '#2ca02c'\n"
          << "set label " << k + 1 << " " << gp_quote("break " + num(regimes->breaks[k], 3))
          << " at first " << regimes->breaks[k] << ", graph 0.97 offset 0.5,0 tc rgb '#2ca02c'\n";
    }
    s << "plot ";
    for (size_t i = 0; i < plots.size(); ++i) s << (i ? ", \\\n     " : "") << plots[i];
    s << "\n";
  });
  if (regimes) {
    double max_abs = 0;
    for (int k = 0; k < 3; ++k)
      for (const auto& t : taken[k]) max_abs = std::max(max_abs, std::abs(t.second));
    const bool with_energy = !taken[0].empty() && !taken[1].empty() && !taken[2].empty();
    const auto [scale, unit] = energy_unit(max_abs);
    md << "### Regimes (three-piece fit of the loading branch)\n\n"
       << "| piece | from | to | slope (" << cell(column_label(c.y_name)) << " per unit " << cell(c.x_name)
       << ") |" << (with_energy ? " energy taken by term (" + unit + "), largest first | dominant term |" : "")
       << "\n|---|---|---|---|" << (with_energy ? "---|---|" : "") << "\n";
    for (int k = 0; k < 3; ++k) {
      md << "| " << k + 1 << " | " << num(edges[k]) << " | " << num(edges[k + 1]) << " | "
         << num(regimes->slopes[k]) << " |";
      if (with_energy) {
        std::string list;
        for (const auto& [name, de] : taken[k]) {
          if (!list.empty()) list += ", ";
          list += name + " " + (de > 0 ? "+" : "") + num(de * scale, 3);
        }
        const bool gain = taken[k].front().second > 0;
        md << " " << cell(list) << " | " << (gain ? taken[k].front().first : "none (no term gains energy)") << " |";
      }
      md << "\n";
    }
    md << "\n";
    if (with_energy)
      md << "Energy taken: the change of each term's elastic energy over the piece, along the loading branch "
            "(the per-sample energies `/curve/energy_*`, interpolated at the piece's ends). Each piece is named "
            "by the term that takes the most: which force dominates that regime in this model.\n\n";
  }
}

void kes_section(Builder& b) {
  const auto kes = b.rf.kes();
  if (kes.empty()) return;
  auto& md = b.md;
  md << "## KES figures\n\n| figure | SI | SI units | KES | KES units | note |\n|---|---|---|---|---|---|\n";
  for (const KesEntry& e : kes)
    md << "| " << e.name << " | " << num(e.si) << " | " << cell(e.si_units) << " | " << num(e.kes)
       << " | " << cell(e.kes_units) << " | " << cell(e.note) << " |\n";
  md << "\n";
}

void release_section(Builder& b, const ReleaseData& r) {
  auto& md = b.md;
  md << "## Release and recovery\n\n| quantity | value |\n|---|---|\n"
     << "| residual strain at release | " << num(r.residual_strain_at_release) << " |\n"
     << "| residual strain after recovery | " << num(r.residual_strain_after_recovery) << " |\n"
     << "| mean sliding | " << num(r.mean_sliding_m * 1e3) << " mm of yarn |\n\n";
  if (r.time_s.empty()) return;
  b.figure("release", "strain against time after release", 900, 550, [&](GnuplotFigure& fig) {
    Range xr, yr;
    xr.add(r.time_s);
    yr.add(r.strain);
    yr.add(r.residual_strain_at_release);
    yr.add(r.residual_strain_after_recovery);
    yr.add(0.0);
    std::ostringstream d, m;
    d.precision(10);
    m.precision(10);
    for (size_t i = 0; i < r.time_s.size(); ++i) d << r.time_s[i] << " " << r.strain[i] << "\n";
    auto& s = fig.script();
    s << "set title 'strain after release'\nset xlabel 'time since release (s)'\n"
      << "set ylabel 'strain'\nset xrange " << xr.gp() << "\nset yrange " << yr.gp(0.1) << "\n"
      << "set grid lc rgb '#dddddd'\nset key top right box opaque\n";
    int tag = 1;
    auto mark = [&](double v, const std::string& what, const char* colour, double at_time) {
      if (!std::isfinite(v)) return;
      s << "set arrow " << tag << " from graph 0, first " << v << " to graph 1, first " << v
        << " nohead dt 2 lw 1.5 lc rgb '" << colour << "'\n"
        << "set label " << tag << " " << gp_quote(what + " " + num(v)) << " at graph 0.02, first " << v
        << " offset 0,0.8 tc rgb '" << colour << "'\n";
      ++tag;
      m << at_time << " " << v << "\n";
    };
    mark(r.residual_strain_at_release, "residual strain at release", "#d62728", r.time_s.front());
    mark(r.residual_strain_after_recovery, "after recovery", "#2ca02c", r.time_s.back());
    const std::string curve = fig.data("release.dat", d.str());
    s << "plot " << curve << " using 1:2 with lines lw 2 lc rgb '#1f5fbf' title 'strain'";
    if (!m.str().empty())
      s << ", \\\n     " << fig.data("marks.dat", m.str())
        << " using 1:2 with points pt 7 ps 1.6 lc rgb '#444444' title 'residual strains'";
    s << "\n";
  });
}

void relax_section(Builder& b, const RelaxData& r) {
  b.md << "## Relaxed loop size\n\n| quantity | value |\n|---|---|\n"
       << "| loop width | " << num(r.loop_width_m * 1e3) << " mm |\n"
       << "| loop height | " << num(r.loop_height_m * 1e3) << " mm |\n"
       << "| width shrinkage | " << num(r.width_shrinkage) << " |\n"
       << "| height shrinkage | " << num(r.height_shrinkage) << " |\n\n";
}

void run_status(Builder& b) {
  const ResultFile& rf = b.rf;
  std::vector<std::pair<std::string, std::string>> rows;
  if (auto c = rf.attr_number("/", "complete")) rows.push_back({"complete", *c != 0 ? "yes" : "no"});
  if (auto s = rf.attr_string("/", "stop_reason"); s && !s->empty()) rows.push_back({"stop reason", *s});
  if (auto n = rf.attr_number("/", "load_steps")) rows.push_back({"load steps", num(*n, 8)});
  if (auto n = rf.attr_number("/", "newton_iterations")) rows.push_back({"Newton iterations", num(*n, 8)});
  if (auto w = rf.attr_number("/", "wall_time")) rows.push_back({"wall time", num(*w, 3) + " s"});
  // Shear under a dead weight: how well the pre-tension was held.
  if (auto d = rf.attr_number("/curve", "pretension_max_deviation")) {
    const double misses = rf.attr_number("/curve", "pretension_misses").value_or(0);
    rows.push_back({"pre-tension held", "within " + num(*d, 3) + " N/m; " +
                                            num(rf.attr_number("/curve", "pretension_corrections").value_or(0), 8) +
                                            " corrections; " + num(misses, 8) +
                                            (misses == 1 ? " load step" : " load steps") + " outside the tolerance"});
  }
  if (auto g = rf.attr_number("/", "bend_gauge_m_effective"))
    rows.push_back({"free length bent", num(1e3 * *g, 3) + " mm"});
  if (rows.empty()) return;
  b.md << "## Run\n\n| | |\n|---|---|\n";
  for (const auto& [k, v] : rows) b.md << "| " << k << " | " << cell(v) << " |\n";
  b.md << "\n";
}

// ---------------------------------------------------------------------------
// Fits.

void fit_section(Builder& b, const FitData& f) {
  auto& md = b.md;
  const size_t p = f.size();
  std::vector<std::pair<std::string, std::string>> status;
  if (f.converged) status.push_back({"converged", *f.converged ? "yes" : "**no**"});
  if (!f.message.empty()) status.push_back({"message", f.message});
  if (std::isfinite(f.final_cost)) status.push_back({"final cost", num(f.final_cost)});
  if (std::isfinite(f.residual_sigma)) status.push_back({"residual σ", num(f.residual_sigma)});
  if (std::isfinite(f.simulations)) status.push_back({"simulations", num(f.simulations, 8)});
  if (std::isfinite(f.wall)) status.push_back({"wall time", num(f.wall, 3) + " s"});
  if (!status.empty()) {
    md << "## Fit\n\n| | |\n|---|---|\n";
    for (const auto& [k, v] : status) md << "| " << k << " | " << cell(v) << " |\n";
    md << "\n";
  }
  md << "## Fit parameters\n\n";
  if (p > 0) {
    md << "| parameter | units | value | std | relative std | start | lower | upper | determined | std from |\n"
       << "|---|---|---|---|---|---|---|---|---|---|\n";
    for (size_t i = 0; i < p; ++i) {
      auto at = [&](const std::vector<double>& v) { return v.empty() ? kNaN : v[i]; };
      const double value = at(f.value), sd = at(f.std);
      md << "| " << cell(f.names[i]) << " | " << (f.units.empty() ? "" : cell(f.units[i])) << " | "
         << num(value, 5) << " | " << num(sd, 3) << " | "
         << (std::isfinite(sd) && value != 0 ? num(std::abs(sd / value), 2) : "—") << " | "
         << num(at(f.start)) << " | " << num(at(f.lower)) << " | " << num(at(f.upper)) << " | "
         << (f.determined.empty() ? "—" : f.determined[i] ? "yes" : "**no**") << " | "
         << (f.std_jacobian.empty() ? "—" : cell(f.std_jacobian[i])) << (!f.std_reliable.empty() && !f.std_reliable[i] ? " (**unreliable**: rough central differences)" : "") << " |\n";
    }
    md << "\n";
  }
  if (!f.correlation.empty() && p > 0) {
    md << "### Correlation\n\n|  |";
    for (size_t j = 0; j < p; ++j) md << " " << cell(f.names[j]) << " |";
    md << "\n|---|";
    for (size_t j = 0; j < p; ++j) md << "---|";
    md << "\n";
    for (size_t i = 0; i < p; ++i) {
      md << "| " << cell(f.names[i]) << " |";
      for (size_t j = 0; j < p; ++j) md << " " << num(f.correlation[i * p + j], 3) << " |";
      md << "\n";
    }
    md << "\n";
    const int side = static_cast<int>(std::clamp<size_t>(260 + 90 * p, 450, 1000));
    b.figure("correlation", "correlation matrix", side + 120, side, [&](GnuplotFigure& fig) {
      std::ostringstream d;
      d.precision(6);
      // Cell (i, j) at x = j, y = i, row 0 at the top.
      for (size_t i = 0; i < p; ++i)
        for (size_t j = 0; j < p; ++j) {
          const double v = f.correlation[i * p + j];
          d << j << " " << i << " " << (std::isfinite(v) ? v : 0) << " "
            << (std::isfinite(v) ? num(v, 2) : std::string("nan")) << "\n";
        }
      auto& s = fig.script();
      s << "set title 'parameter correlation'\nunset key\nset size ratio -1\n"
        << "set xrange [-0.5:" << p - 0.5 << "]\nset yrange [" << p - 0.5 << ":-0.5]\n"
        << "set cbrange [-1:1]\nset cblabel 'correlation'\n"
        << "set palette defined (-1 '#2166ac', 0 '#f7f7f7', 1 '#b2182b')\n"
        << "set style fill solid 1.0 noborder\nset tics scale 0\n";
      s << "set xtics (";
      for (size_t j = 0; j < p; ++j) s << (j ? ", " : "") << gp_quote(f.names[j]) << " " << j;
      s << ") rotate by -30\nset ytics (";
      for (size_t j = 0; j < p; ++j) s << (j ? ", " : "") << gp_quote(f.names[j]) << " " << j;
      s << ")\n";
      const std::string cells = fig.data("correlation.dat", d.str());
      s << "plot " << cells << " using 1:2:(0.5):(0.5):3 with boxxyerror fc palette, \\\n     "
        << cells << " using 1:2:4 with labels font ',12'\n";
    });
  }
  // Ceres records a step whose evaluation failed (outside the bounds, a
  // failed run) with the largest double as its cost: those stay off the plot.
  std::vector<double> plotted_iteration, plotted_cost;
  for (size_t i = 0; i < f.cost.size(); ++i)
    if (std::isfinite(f.cost[i]) && f.cost[i] < 1e300) {
      plotted_iteration.push_back(f.iteration[i]);
      plotted_cost.push_back(f.cost[i]);
    }
  if (!plotted_cost.empty()) {
    bool positive = true;
    for (double c : plotted_cost) positive = positive && c > 0;
    md << "## Convergence\n\n" << f.cost.size() << " iterations recorded; cost " << num(plotted_cost.front())
       << " → " << num(plotted_cost.back());
    if (!f.wall_s.empty()) md << ", " << num(f.wall_s.back(), 3) << " s wall";
    if (plotted_cost.size() < f.cost.size())
      md << "; " << f.cost.size() - plotted_cost.size() << " rejected steps whose evaluation failed are not plotted";
    md << ".\n\n";
    b.figure("cost", "cost per iteration", 900, 550, [&](GnuplotFigure& fig) {
      Range xr, yr;
      xr.add(plotted_iteration);
      yr.add(plotted_cost);
      std::ostringstream d;
      d.precision(10);
      for (size_t i = 0; i < plotted_cost.size(); ++i) d << plotted_iteration[i] << " " << plotted_cost[i] << "\n";
      auto& s = fig.script();
      s << "set title 'fit cost per iteration'\nset xlabel 'iteration'\nset ylabel 'cost'\n"
        << "set grid lc rgb '#dddddd'\nunset key\nset xrange " << xr.gp() << "\n";
      if (positive) {
        const double lo = yr.lo, hi = yr.hi;
        const double l10 = std::floor(std::log10(lo)), h10 = std::ceil(std::log10(hi));
        s << "set logscale y\nset format y '%.0e'\nset yrange [" << std::pow(10.0, l10) << ":"
          << std::pow(10.0, h10 > l10 ? h10 : l10 + 1) << "]\n";
      } else {
        s << "set yrange " << yr.gp() << "\n";
      }
      s << "plot " << fig.data("cost.dat", d.str())
        << " using 1:2 with linespoints lw 2 pt 7 lc rgb '#1f5fbf'\n";
    });
  }
  if (!f.targets.empty()) {
    md << "## Targets\n\n| target | samples | rms | relative rms |\n|---|---|---|---|\n";
    for (const FitTarget& t : f.targets)
      md << "| " << cell(t.name) << " | " << t.x.size() << " | " << num(t.rms) << " | "
         << num(t.relative_rms) << " |\n";
    md << "\n";
    for (const FitTarget& t : f.targets) {
      b.figure("target_" + safe_name(t.name), "target " + t.name + ": measured points, fitted curve",
               900, 600, [&](GnuplotFigure& fig) {
        Range xr, yr;
        xr.add(t.x);
        yr.add(t.y_target);
        yr.add(t.y_fit);
        std::ostringstream d;
        d.precision(10);
        for (size_t i = 0; i < t.x.size(); ++i)
          d << t.x[i] << " " << t.y_target[i] << " " << (t.y_fit.empty() ? kNaN : t.y_fit[i]) << "\n";
        auto& s = fig.script();
        std::string title = "target " + t.name;
        if (std::isfinite(t.rms)) title += ", rms " + num(t.rms, 3);
        if (std::isfinite(t.relative_rms)) title += " (" + num(100 * t.relative_rms, 3) + " %)";
        s << "set title " << gp_quote(title) << "\n"
          << "set xlabel " << gp_quote(column_label(t.x_name)) << "\n"
          << "set ylabel " << gp_quote(column_label(t.y_name)) << "\n"
          << "set xrange " << xr.gp() << "\nset yrange " << yr.gp(0.08) << "\n"
          << "set grid lc rgb '#dddddd'\nset key top left box opaque\nset datafile missing 'nan'\n";
        const std::string file = fig.data("target.dat", d.str());
        s << "plot " << file << " using 1:2 with points pt 7 ps 1.1 lc rgb '#333333' title 'target'";
        if (!t.y_fit.empty())
          s << ", \\\n     " << file << " using 1:3 with lines lw 2.5 lc rgb '#d62728' title 'fit'";
        s << "\n";
      });
    }
  }
}

// ---------------------------------------------------------------------------
// Simulations.

void energy_section(Builder& b, const EnergyData& e) {
  if (e.time.empty() || e.columns.empty()) return;
  auto& md = b.md;
  const size_t nf = e.time.size();
  std::vector<double> total(nf, 0.0);
  double max_abs = 0;
  for (const auto& col : e.values)
    for (size_t f = 0; f < nf; ++f) {
      total[f] += col[f];
      max_abs = std::max(max_abs, std::abs(col[f]));
    }
  for (double t : total) max_abs = std::max(max_abs, std::abs(t));
  const auto [scale, unit] = energy_unit(max_abs);
  Range tr;
  tr.add(e.time);
  // A static solve writes its frames at t = 0: plot against the frame index.
  const bool by_frame = !(tr.hi > tr.lo);
  md << "## Energy\n\n| term | first frame (" << unit << ") | last frame (" << unit << ") |\n|---|---|---|\n";
  for (size_t k = 0; k < e.columns.size(); ++k)
    md << "| " << cell(e.columns[k]) << " | " << num(scale * e.values[k].front()) << " | "
       << num(scale * e.values[k].back()) << " |\n";
  md << "| sum of the terms | " << num(scale * total.front()) << " | " << num(scale * total.back()) << " |\n\n";
  b.figure("energy", "energy per term", 1000, 600, [&](GnuplotFigure& fig) {
    std::ostringstream d;
    d.precision(10);
    Range yr;
    for (size_t f = 0; f < nf; ++f) {
      d << (by_frame ? static_cast<double>(f) : e.time[f]);
      for (const auto& col : e.values) {
        d << " " << scale * col[f];
        yr.add(scale * col[f]);
      }
      d << " " << scale * total[f] << "\n";
      yr.add(scale * total[f]);
    }
    Range xr;
    for (size_t f = 0; f < nf; ++f) xr.add(by_frame ? static_cast<double>(f) : e.time[f]);
    auto& s = fig.script();
    s << "set title 'energy per term'\nset xlabel " << gp_quote(by_frame ? "frame" : "time (s)") << "\n"
      << "set ylabel " << gp_quote("energy (" + unit + ")") << "\n"
      << "set xrange " << xr.gp() << "\nset yrange " << yr.gp(0.08) << "\n"
      << "set grid lc rgb '#dddddd'\nset key outside right top box\nset xzeroaxis lt -1 lw 0.5\n";
    const std::string file = fig.data("energy.dat", d.str());
    const char* style = nf > 1 ? "linespoints" : "points";
    s << "plot ";
    for (size_t k = 0; k < e.columns.size(); ++k)
      s << (k ? ", \\\n     " : "") << file << " using 1:" << k + 2 << " with " << style
        << " lw 2 pt " << (k % 6) + 4 << " ps 0.8 lc rgb '" << kTermColours[k % 10]
        << "' title " << gp_quote(e.columns[k]);
    s << ", \\\n     " << file << " using 1:" << e.columns.size() + 2 << " with " << style
      << " lw 3 lc rgb 'black' pt 7 ps 0.8 title 'sum of the terms'\n";
  });
}

void steps_section(Builder& b) {
  const ResultFile& rf = b.rf;
  if (!rf.h5().exists("/steps/newton_iterations")) return;
  const auto newton = rf.h5().read_ints("/steps/newton_iterations");
  std::vector<std::int32_t> retries, converged;
  if (rf.h5().exists("/steps/retries")) retries = rf.h5().read_ints("/steps/retries");
  if (rf.h5().exists("/steps/converged")) converged = rf.h5().read_ints("/steps/converged");
  double wall = 0;
  if (rf.h5().exists("/steps/wall_time"))
    for (double w : rf.h5().read_doubles("/steps/wall_time")) wall += w;
  const long long total = std::accumulate(newton.begin(), newton.end(), 0LL);
  const int max_it = newton.empty() ? 0 : *std::max_element(newton.begin(), newton.end());
  const long long n_retries = std::accumulate(retries.begin(), retries.end(), 0LL);
  const long long n_failed = static_cast<long long>(std::count(converged.begin(), converged.end(), 0));
  b.md << "## Solver\n\n| | |\n|---|---|\n| steps | " << newton.size() << " |\n"
       << "| Newton iterations | " << total << " (max " << max_it << " per step) |\n"
       << "| retries | " << n_retries << " |\n| steps not converged | " << n_failed << " |\n"
       << "| solver wall time | " << num(wall, 3) << " s |\n\n";
}

// A protocol run's solves (/solves): where its Newton iterations went.
void solves_section(Builder& b, const std::optional<CurveData>& curve) {
  const ResultFile& rf = b.rf;
  if (!rf.h5().exists("/solves/newton_iterations")) return;
  const auto newton = rf.h5().read_ints("/solves/newton_iterations");
  const auto sample = rf.h5().read_ints("/solves/sample");
  const auto dynamic = rf.h5().read_ints("/solves/dynamic");
  const auto converged = rf.h5().read_ints("/solves/converged");
  const auto restored = rf.h5().read_ints("/solves/restored");
  const auto backtracks = rf.h5().read_ints("/solves/line_search_steps");
  const auto wall = rf.h5().read_doubles("/solves/wall_s");
  const size_t n = newton.size();
  bool same_length = wall.size() == n;
  for (const auto* v : {&sample, &dynamic, &converged, &restored, &backtracks}) same_length &= v->size() == n;
  if (!same_length) throw InputError(rf.path() + ": the /solves datasets differ in length");
  // Counts and times are of this run's own solves; restored ones were
  // solved by an earlier run.
  long long own = 0, halvings = 0;
  int n_dynamic = 0, n_failed = 0, n_restored = 0;
  std::optional<size_t> most;
  double seconds = 0;
  for (size_t i = 0; i < n; ++i) {
    if (restored[i]) {
      ++n_restored;
      continue;
    }
    n_dynamic += dynamic[i] ? 1 : 0;
    own += newton[i];
    seconds += wall[i];
    halvings += backtracks[i];
    n_failed += converged[i] ? 0 : 1;
    if (!most || newton[i] > newton[*most]) most = i;
  }
  if (!most) return;  // nothing solved in this run
  auto x_of = [&](size_t i) -> double {
    if (!curve || curve->x.empty()) return kNaN;
    return curve->x[std::min<size_t>(static_cast<size_t>(std::max(sample[i], 0)), curve->x.size() - 1)];
  };
  b.md << "## Solves\n\n| | |\n|---|---|\n| solves | " << n - n_restored << " (" << n - n_restored - n_dynamic << " static, " << n_dynamic
       << " time steps) |\n| Newton iterations | " << own << " (max " << newton[*most] << " in one solve, solve "
       << *most + 1 << ", before the sample at x = " << num(x_of(*most)) << ") |\n"
       << "| line-search halvings | " << halvings << " |\n| solves not converged (retried smaller) | " << n_failed
       << " |\n";
  if (n_restored > 0)
    b.md << "| solves restored from an earlier run (in no other row) | " << n_restored << " |\n";
  b.md << "| solver wall time | " << num(seconds, 3) << " s |\n\n";
  b.figure("solves", "Newton iterations per solve", 900, 500, [&](GnuplotFigure& fig) {
    std::ostringstream kept, fresh;
    for (size_t i = 0; i < n; ++i)
      (restored[i] ? kept : fresh) << i + 1 << " " << std::max(newton[i], 1) << "\n";
    auto& s = fig.script();
    s << "set title 'Newton iterations per solve, in the order taken'\nset xlabel 'solve'\n"
      << "set ylabel 'Newton iterations'\nset logscale y\nset grid lc rgb '#dddddd'\n"
      << "set xrange [0:" << n + 1 << "]\nset key top right\n";
    std::vector<std::string> plots;
    plots.push_back(fig.data("solves.dat", fresh.str()) +
                    " using 1:2 with impulses lw 2 lc rgb '#1f5fbf' title 'solved'");
    if (n_restored > 0)
      plots.push_back(fig.data("restored.dat", kept.str()) +
                      " using 1:2 with impulses lw 2 lc rgb '#bbbbbb' title 'restored'");
    s << "plot ";
    for (size_t i = 0; i < plots.size(); ++i) s << (i ? ", \\\n     " : "") << plots[i];
    s << "\n";
  });
}

// ---------------------------------------------------------------------------
// Swatch pictures.

std::string frame_caption(const FrameInfo& f) {
  std::string s = "frame " + std::to_string(f.index);
  if (f.group == "/state") s = "the stored state";
  if (!f.label.empty() && f.group != "/state") s += " \"" + f.label + "\"";
  if (std::isfinite(f.time)) s += ", t = " + num(f.time) + " s";
  if (std::isfinite(f.x)) s += ", curve x = " + num(f.x);
  return s;
}

void swatch_section(Builder& b, int deformed) {
  const ResultFile& rf = b.rf;
  if (!rf.has_model() || rf.frame_count() == 0) return;
  const ResultTopology topo = rf.topology();
  const double radius = rf.yarn_radius();
  const FrameState rest_state = rf.rest();
  const int rest_index = rf.rest_frame();
  std::vector<std::pair<std::string, FrameState>> shown;
  shown.emplace_back("rest", rf.frame(rest_index));
  if (deformed != rest_index) shown.emplace_back("deformed", rf.frame(deformed));
  SmoothingOptions smooth;
  smooth.samples_per_segment = b.opt.samples_per_segment;
  std::vector<Centrelines> lines;
  double z_lo = std::numeric_limits<double>::infinity(), z_hi = -z_lo;
  for (const auto& [role, st] : shown) {
    if (st.x.size() != rest_state.x.size())
      throw InputError(rf.path() + ": " + st.info.group + " has " + std::to_string(st.x.size()) +
                       " nodes, /state " + std::to_string(rest_state.x.size()));
    lines.push_back(smooth_centrelines(topo, rest_state.x, st.x, radius, smooth));
    Vec3 lo, hi;
    bounds(lines.back(), lo, hi);
    z_lo = std::min(z_lo, lo.z() - radius);
    z_hi = std::max(z_hi, hi.z() + radius);
  }
  auto& md = b.md;
  md << "## Swatch\n\nYarn centrelines smoothed for rendering: at each stitch contact the two "
        "yarns are pulled apart by ±R along the fabric normal, then Catmull–Rom interpolated "
        "(" << smooth.samples_per_segment << " points per segment); R = " << num(radius * 1e3)
     << " mm. Colour: z (the same scale in every picture).\n\n";
  for (size_t i = 0; i < shown.size(); ++i) {
    const auto& [role, st] = shown[i];
    // What the second picture is: the protocol's "extreme" frame, the frame
    // asked for, or the last frame (a simulation's largest deformation).
    std::string heading = "Rest";
    if (role != "rest")
      heading = b.opt.frame ? "Selected frame"
                : st.info.label == "extreme" ? "Largest deformation"
                                             : "Largest deformation (last frame)";
    std::string what = heading;
    what[0] = static_cast<char>(std::tolower(static_cast<unsigned char>(what[0])));
    what += ", " + frame_caption(st.info);
    md << "### " << heading << ": " << frame_caption(st.info) << "\n\n";
    SwatchPicture pic;
    pic.title = what;
    pic.z_min = z_lo;
    pic.z_max = z_hi;
    const std::string xy = "swatch_" + role + ".png";
    render_swatch_xy(lines[i], radius, b.out.path(xy), pic);
    b.files.push_back(xy);
    md << "![" << what << ", x–y view](" << xy << ")\n\n";
    if (b.opt.view_3d) {
      const std::string v3 = "swatch_" + role + "_3d.png";
      render_swatch_3d(lines[i], radius, b.out.path(v3), pic);
      b.files.push_back(v3);
      md << "![" << what << ", 3-D view](" << v3 << ")\n\n";
    }
  }
}

}  // namespace

std::string column_label(const std::string& c) {
  static const std::pair<const char*, const char*> known[] = {
      {"strain", "strain"},
      {"force_N_per_m", "force per width (N/m)"},
      {"shear_angle_deg", "shear angle (deg)"},
      {"curvature_per_m", "curvature (1/m)"},
      {"moment_N_m_per_m", "moment per width (N·m/m)"},
      {"time_s", "time (s)"},
      {"deflection_m", "deflection (m)"},
  };
  for (const auto& [name, label] : known)
    if (c == name) return label;
  return c;
}

ReportSummary write_report(const std::string& h5_path, const std::string& out_dir,
                           const ReportOptions& options) {
  // Everything that can be checked is checked before the output is touched.
  const ResultFile rf = ResultFile::open(h5_path);
  int deformed = rf.frame_count() > 0 ? rf.extreme_frame() : -1;
  if (options.frame) {
    if (*options.frame < 0 || *options.frame >= rf.frame_count())
      rf.frame(*options.frame);  // throws the out-of-range message
    deformed = *options.frame;
  }
  if (options.samples_per_segment < 1 || options.samples_per_segment > 100)
    throw InputError("report: samples per segment must be 1..100 (got " +
                     std::to_string(options.samples_per_segment) + ")");
  find_gnuplot();

  Output out(out_dir);
  Builder b{rf, options, out, {}, {}};
  header(b);
  switch (rf.kind()) {
    case ResultKind::Protocol: {
      run_status(b);
      const auto c = rf.curve();
      if (c) curve_section(b, *c);
      kes_section(b);
      if (auto r = rf.release()) release_section(b, *r);
      if (auto r = rf.relax()) relax_section(b, *r);
      solves_section(b, c);
      break;
    }
    case ResultKind::Fit: {
      if (auto f = rf.fit()) fit_section(b, *f);
      else b.md << "The file has no /fit group.\n\n";
      break;
    }
    case ResultKind::Simulate: {
      if (auto e = rf.energy()) energy_section(b, *e);
      steps_section(b);
      break;
    }
    case ResultKind::Swatch:
      break;
  }
  if (deformed >= 0 && options.swatch) swatch_section(b, deformed);
  b.files.push_back("report.md");
  out.write_text("report.md", b.md.str());
  out.commit(b.files);

  ReportSummary summary;
  summary.dir = out.dir();
  summary.kind = rf.kind();
  summary.files = b.files;
  return summary;
}

}  // namespace knitcal
