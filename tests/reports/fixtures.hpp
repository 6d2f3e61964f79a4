#pragma once
// Result files for the report tests: a real short simulation (library
// calls, as `knitcal simulate --scene hang` does), and synthetic protocol and
// fit files written with h5::File in the layouts protocols/output.cpp and the
// fit stage write, so every kind of plot can be exercised in milliseconds.
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "sim/configuration.hpp"
#include "sim/hdf5_io.hpp"
#include "sim/model.hpp"
#include "sim/presets.hpp"
#include "sim/results.hpp"
#include "sim/scenes.hpp"
#include "sim/simulator.hpp"
#include "sim/swatch.hpp"
#include "sim/swatch_io.hpp"

namespace knitcal::testing {

namespace fs = std::filesystem;

// A fresh folder under the system temp dir, removed at the end of the test.
struct TempDir {
  fs::path path;
  TempDir() {
    std::string tmpl = (fs::temp_directory_path() / "knitcal-reports-XXXXXX").string();
    if (!::mkdtemp(tmpl.data())) throw std::runtime_error("mkdtemp failed");
    path = tmpl;
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
  std::string operator/(const std::string& name) const { return (path / name).string(); }
};

inline Model small_model(int courses = 4, int wales = 4, const std::string& pattern = "garter") {
  return build_model(build_swatch(preset_swatch("sweater", pattern, courses, wales)),
                     preset("sweater").material, scene_effects(Scene::Hang));
}

// `knitcal simulate --scene hang` on a small swatch: frames at 0 and every
// `frame_every` steps of 1 ms.
inline void write_simulation(const std::string& path, int courses = 4, int wales = 4, int steps = 4,
                             int frame_every = 2) {
  Model model = small_model(courses, wales);
  model.layout.prescribe_nodes(course_nodes(model.topology(), -1));
  SimulatorOptions opt;
  opt.time_step = 1e-3;
  opt.newton.force_scale = characteristic_force(model);
  Simulator sim(model, opt);
  sim.layout_changed();
  ResultWriter out(path, model, effective_config_toml(model), "simulate hang");
  out.add_frame(0.0, sim.config, sim.energy());
  for (int i = 1; i <= steps; ++i) {
    out.add_step(sim.step());
    if (i % frame_every == 0) out.add_frame(sim.time, sim.config, sim.energy());
  }
  out.finish();
}

// A frame group as ResultWriter / write_protocol_result write it.
inline void write_frame(h5::File& f, int index, const Eigen::VectorXd& config, const std::string& label,
                        double curve_x) {
  char name[32];
  std::snprintf(name, sizeof name, "/frames/%06d", index);
  f.create_group(name);
  const std::uint64_t n = static_cast<std::uint64_t>(config.size() / kNodeStride);
  std::vector<double> x(3 * n), s(2 * n);
  for (std::uint64_t k = 0; k < n; ++k) {
    for (int d = 0; d < 3; ++d) x[3 * k + d] = config[kNodeStride * k + d];
    for (int d = 0; d < 2; ++d) s[2 * k + d] = config[kNodeStride * k + 3 + d];
  }
  f.write(std::string(name) + "/x", x, {n, 3}, "m");
  f.write(std::string(name) + "/s", s, {n, 2}, "m");
  f.attr(name, "label", label);
  f.attr(name, "curve_x", curve_x);
}

// The layout stretched by (1 + strain) along y about its lowest node.
inline Eigen::VectorXd stretched(const Model& model, double strain) {
  Eigen::VectorXd c = model.swatch.config;
  const int n = static_cast<int>(c.size() / kNodeStride);
  double y0 = 1e300;
  for (int i = 0; i < n; ++i) y0 = std::min(y0, c[x_index(i) + 1]);
  for (int i = 0; i < n; ++i) c[x_index(i) + 1] = y0 + (1 + strain) * (c[x_index(i) + 1] - y0);
  return c;
}

enum class SyntheticProtocol { Tensile, RibTensile, Shear, Release };

// A protocol result file: model groups, /curve, /kes, frames "start",
// "extreme", "end"; /regimes for the rib, /release for a release run.
// `short_solves`: the release's /solves/wall_s one row short (a malformed file).
inline void write_protocol(const std::string& path, SyntheticProtocol kind, bool short_solves = false) {
  const bool rib = kind == SyntheticProtocol::RibTensile;
  const Model model = small_model(4, rib ? 6 : 4, rib ? "rib1x1" : "garter");
  h5::File f = h5::File::create(path);
  write_model(f, model, model.swatch.config, effective_config_toml(model));
  const char* name = kind == SyntheticProtocol::Shear ? "shear"
                     : kind == SyntheticProtocol::Release ? "release" : "tensile";
  f.attr("/", "command", std::string("run ") + name);
  f.attr("/", "kind", std::string("protocol"));
  f.attr("/", "protocol", std::string(name));
  f.attr("/", "direction", std::string(rib ? "course" : "wale"));
  f.attr("/", "complete", static_cast<std::int64_t>(1));
  f.attr("/", "stop_reason", std::string());
  f.attr("/", "load_steps", static_cast<std::int64_t>(40));
  f.attr("/", "newton_iterations", static_cast<std::int64_t>(321));
  f.attr("/", "wall_time", 1.5, "s");

  std::vector<double> x, y;
  std::vector<std::int32_t> branch;
  double extreme = 0;
  if (kind == SyntheticProtocol::Shear) {
    // 0 → +8° → 0 → −8° → 0, force with a hysteresis of 0.4 N/m.
    auto leg = [&](double from, double to, int b) {
      for (int i = 1; i <= 20; ++i) {
        const double a = from + (to - from) * i / 20.0;
        // Loading lies further from zero than unloading on either side.
        const double sign = (b == 0 ? 1.0 : -1.0) * (from + to >= 0 ? 1.0 : -1.0);
        x.push_back(a);
        y.push_back(0.8 * a + 0.2 * sign);
        branch.push_back(b);
      }
    };
    x.push_back(0);
    y.push_back(0);
    branch.push_back(0);
    leg(0, 8, 0);
    leg(8, 0, 1);
    leg(0, -8, 0);
    leg(-8, 0, 1);
    extreme = 8;
  } else {
    // Loading up to F_m then unloading: three regimes for the rib.
    const double em = rib ? 0.9 : 0.4;
    for (int i = 0; i <= 30; ++i) {
      const double e = em * i / 30.0;
      double F = rib ? (e < 0.3 ? 5 * e : e < 0.6 ? 1.5 + 40 * (e - 0.3) : 13.5 + 150 * (e - 0.6))
                     : 300 * e * e * e + 5 * e;
      x.push_back(e);
      y.push_back(F);
      branch.push_back(0);
    }
    for (int i = 29; i >= 0; --i) {
      const double e = em * i / 30.0;
      x.push_back(e);
      y.push_back(0.6 * (rib ? (e < 0.3 ? 5 * e : e < 0.6 ? 1.5 + 40 * (e - 0.3) : 13.5 + 150 * (e - 0.6))
                             : 300 * e * e * e + 5 * e) * (e / em));
      branch.push_back(1);
    }
    extreme = em;
  }
  const std::uint64_t n = x.size();
  f.create_group("/curve");
  f.write("/curve/x", x, {n});
  f.write("/curve/y", y, {n}, "N/m");
  f.write("/curve/branch", branch, {n});
  f.attr("/curve", "x_name", std::string(kind == SyntheticProtocol::Shear ? "shear_angle_deg" : "strain"));
  f.attr("/curve", "y_name", std::string("force_N_per_m"));
  f.attr("/curve", "complete", static_cast<std::int64_t>(1));
  f.attr("/curve", "stop_reason", std::string());
  if (kind == SyntheticProtocol::Shear) {
    f.attr("/curve", "pretension_corrections", static_cast<std::int64_t>(12));
    f.attr("/curve", "pretension_misses", static_cast<std::int64_t>(1));
    f.attr("/curve", "pretension_max_deviation", 0.25, "N/m");
  }
  if (rib) {
    // Per-sample term energies, one term gaining in each regime: wrapping
    // on [0, 0.3] (+0.6 µJ), bending on [0.3, 0.6] (+0.9 µJ), stretch past
    // 0.6 (+1.5 µJ by 0.9).
    std::vector<double> wrapping, bending, stretch;
    for (double e : x) {
      wrapping.push_back(2e-6 * std::min(e, 0.3));
      bending.push_back(3e-6 * std::clamp(e - 0.3, 0.0, 0.3));
      stretch.push_back(5e-6 * std::max(e - 0.6, 0.0));
    }
    f.write("/curve/energy_stretch", stretch, {n}, "J");
    f.write("/curve/energy_bending", bending, {n}, "J");
    f.write("/curve/energy_wrapping", wrapping, {n}, "J");
  }

  f.create_group("/kes");
  auto kes = [&](const std::string& k, double si, const std::string& u, double kv, const std::string& ku) {
    f.attr("/kes", k, si, u);
    f.attr("/kes", k + "_units", u);
    f.attr("/kes", k + "_kes", kv, ku);
    f.attr("/kes", k + "_kes_units", ku);
  };
  if (kind == SyntheticProtocol::Shear) {
    kes("G", 0.8, "N/m/deg", 0.8158, "gf/cm·deg");
    kes("2HG", 0.4, "N/m", 0.4079, "gf/cm");
    kes("2HG5", 0.4, "N/m", 0.4079, "gf/cm");
  } else {
    kes("EMT", extreme, "1", 100 * extreme, "%");
    kes("LT", 0.61, "1", 0.61, "");
    kes("WT", 4.2, "N/m", 4.28, "gf·cm/cm²");
    kes("RT", std::nan(""), "%", std::nan(""), "%");
    f.attr("/kes", "RT_note", std::string("no unloading branch"));
  }
  if (rib) {
    f.create_group("/regimes");
    f.write("/regimes/breaks", std::vector<double>{0.3, 0.6}, {2}, "1");
    f.write("/regimes/slopes", std::vector<double>{5, 40, 150}, {3}, "N/m");
    f.write("/regimes/intercepts", std::vector<double>{0, 1.5 - 12, 13.5 - 90}, {3}, "N/m");
  }
  if (kind == SyntheticProtocol::Release) {
    std::vector<double> t, e;
    for (int i = 0; i <= 50; ++i) {
      t.push_back(0.01 * i);
      e.push_back(0.05 + 0.1 * std::exp(-t.back() / 0.08));
    }
    f.create_group("/release");
    f.write("/release/time_s", t, {t.size()}, "s");
    f.write("/release/strain", e, {e.size()}, "1");
    f.attr("/release", "residual_strain_at_release", e.front(), "1");
    f.attr("/release", "residual_strain_after_recovery", e.back(), "1");
    f.attr("/release", "mean_sliding_m", 1.7e-4, "m");
    // Its solves: the mount and a stretch step restored from an earlier run,
    // three hold steps, a failed static solve and the one after release.
    f.create_group("/solves");
    const std::uint64_t m = 7;
    f.write("/solves/sample", std::vector<std::int32_t>{0, 1, 2, 2, 2, 2, 2}, {m});
    f.write("/solves/dynamic", std::vector<std::int32_t>{0, 0, 1, 1, 1, 0, 0}, {m});
    f.write("/solves/converged", std::vector<std::int32_t>{1, 1, 1, 1, 1, 0, 1}, {m});
    f.write("/solves/restored", std::vector<std::int32_t>{1, 1, 0, 0, 0, 0, 0}, {m});
    f.write("/solves/newton_iterations", std::vector<std::int32_t>{40, 12, 3, 3, 3, 25, 7}, {m});
    f.write("/solves/line_search_steps", std::vector<std::int32_t>{5, 1, 0, 0, 0, 9, 2}, {m});
    f.write("/solves/residual", std::vector<double>{1e-7, 1e-7, 2e-7, 3e-7, 1e-7, 0.4, 5e-7}, {m}, "1");
    std::vector<double> wall{0.4, 0.1, 0.02, 0.02, 0.02, 0.3, 0.05};
    if (short_solves) wall.pop_back();
    f.write("/solves/wall_s", wall, {wall.size()}, "s");
  }
  f.create_group("/frames");
  write_frame(f, 0, model.swatch.config, "start", 0);
  write_frame(f, 1, stretched(model, kind == SyntheticProtocol::Shear ? 0.05 : extreme), "extreme", extreme);
  write_frame(f, 2, stretched(model, 0.02), "end", 0);
  f.attr("/frames", "count", static_cast<std::int64_t>(3));
  f.commit();
}

// A fit result as fit/output.cpp writes it: three parameters (one
// undetermined), history, two targets.
inline void write_fit(const std::string& path) {
  h5::File f = h5::File::create(path);
  f.attr("/", "format", std::string("knitcal"));
  f.attr("/", "kind", std::string("fit"));
  f.attr("/", "command", std::string("fit"));
  f.create_group("/fit");
  f.attr("/fit", "names", std::string("k_b,k_w,mu"));
  f.attr("/fit", "units", std::string("N·m²,N,1"));
  f.attr("/fit", "converged", static_cast<std::int64_t>(1));
  f.attr("/fit", "message", std::string("Function tolerance reached."));
  f.attr("/fit", "cost", 5.081e-3);
  f.attr("/fit", "residual_sigma", 0.021);
  f.attr("/fit", "simulations", static_cast<std::int64_t>(96));
  f.attr("/fit", "wall_s", 9.6, "s");
  f.write("/fit/value", std::vector<double>{1.8e-9, 0.012, 0.31}, {3});
  f.write("/fit/std", std::vector<double>{0.1e-9, 0.004, 0.2}, {3});
  f.write("/fit/start", std::vector<double>{1.0e-9, 0.01, 0.3}, {3});
  f.write("/fit/lower", std::vector<double>{1e-11, 1e-4, 0}, {3});
  f.write("/fit/upper", std::vector<double>{1e-7, 1, 2}, {3});
  f.write("/fit/correlation", std::vector<double>{1, 0.85, -0.2, 0.85, 1, 0.1, -0.2, 0.1, 1}, {3, 3});
  f.write("/fit/determined", std::vector<std::int32_t>{1, 1, 0}, {3});
  f.attr("/fit", "std_jacobian", std::string("analytic,analytic+central,central"));
  f.write("/fit/std_reliable", std::vector<std::int32_t>{1, 0, 1}, {3});
  f.create_group("/history");
  std::vector<std::int32_t> it;  // int32, as fit/output.cpp writes it
  std::vector<double> cost, wall;
  for (int i = 0; i < 12; ++i) {
    it.push_back(i);
    // Iteration 5: a step whose evaluation failed (outside the bounds);
    // Ceres records its cost as the largest double.
    cost.push_back(i == 5 ? std::numeric_limits<double>::max() : 3.0 * std::exp(-0.6 * i) + 1e-3);
    wall.push_back(0.8 * (i + 1));
  }
  f.write("/history/iteration", it, {it.size()});
  f.write("/history/cost", cost, {cost.size()});
  f.write("/history/wall_s", wall, {wall.size()}, "s");
  auto target = [&](const std::string& name, const std::string& x_name, const std::string& y_name,
                    double scale) {
    const std::string g = "/targets/" + name;
    f.create_group(g);
    std::vector<double> x, yt, yf;
    for (int i = 0; i <= 15; ++i) {
      x.push_back(0.4 * i / 15.0);
      yf.push_back(scale * (300 * std::pow(x.back(), 3) + 5 * x.back()));
      yt.push_back(yf.back() * (1 + 0.05 * std::sin(7.0 * i)));
    }
    f.write(g + "/x", x, {x.size()});
    f.write(g + "/y_target", yt, {yt.size()});
    f.write(g + "/y_fit", yf, {yf.size()});
    f.attr(g, "x_name", x_name);
    f.attr(g, "y_name", y_name);
    f.attr(g, "rms", 0.12 * scale);
    f.attr(g, "relative_rms", 0.031);
  };
  target("tensile_wale", "strain", "force_N_per_m", 1.0);
  target("tensile_course", "strain", "force_N_per_m", 0.5);
  f.commit();
}

inline long long file_size(const std::string& path) {
  std::error_code ec;
  return fs::exists(path, ec) ? static_cast<long long>(fs::file_size(path, ec)) : -1;
}

// Names in a folder (not recursive), sorted.
inline std::vector<std::string> listing(const fs::path& dir) {
  std::vector<std::string> out;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) out.push_back(e.path().filename().string());
  std::sort(out.begin(), out.end());
  return out;
}

// Figures and report folders are kept for inspection when
// KNITCAL_KEEP_REPORTS names a folder: copies go to KNITCAL_KEEP_REPORTS/NAME.
inline void keep(const std::string& dir, const std::string& name) {
  const char* keep_dir = std::getenv("KNITCAL_KEEP_REPORTS");
  if (!keep_dir || !*keep_dir) return;
  std::error_code ec;
  const fs::path to = fs::path(keep_dir) / name;
  fs::remove_all(to, ec);
  fs::create_directories(to.parent_path(), ec);
  fs::copy(dir, to, fs::copy_options::recursive, ec);
}

}  // namespace knitcal::testing
