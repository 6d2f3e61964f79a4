// knitcal bench step: time implicit steps of a garter swatch hanging from its
// top row, all effects on, after it is in motion.
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <sstream>

#include "apps/commands.hpp"
#include "apps/common.hpp"
#include "sim/errors.hpp"
#include "sim/presets.hpp"
#include "sim/scenes.hpp"
#include "sim/simulator.hpp"

namespace knitcal::app {

namespace {

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

double mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0 : s / v.size();
}

double peak_rss_mb() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_maxrss / 1024.0;  // kB on Linux
}

std::vector<int> parse_int_list(const std::string& text, const std::string& key) {
  std::vector<int> out;
  std::stringstream ss(text);
  for (std::string item; std::getline(ss, item, ',');) {
    try {
      size_t used = 0;
      const int v = std::stoi(item, &used);
      if (used != item.size() || v < 4 || v > SwatchSpec::kMaxLoops) throw std::invalid_argument(item);
      out.push_back(v);
    } catch (const std::exception&) {
      throw ConfigError("--" + key, key, item, "expected a comma list of loop counts from 4 to " + std::to_string(SwatchSpec::kMaxLoops));
    }
  }
  if (out.empty()) throw ConfigError("--" + key, key, text, "empty list");
  return out;
}

}  // namespace

void register_bench(CLI::App& app) {
  auto* bench = app.add_subcommand("bench", "benchmarks (not tests)");
  auto* step = bench->add_subcommand(
      "step", "µs per DoF per implicit step of a hanging garter swatch, all effects on");
  auto loops = std::make_shared<std::string>("1000,10000,56000");
  auto warmup = std::make_shared<int>(10);
  auto timed = std::make_shared<int>(5);
  auto schemes = std::make_shared<std::string>("newton,linearised");
  auto solver = std::make_shared<std::string>("auto");
  auto json = std::make_shared<bool>(false);
  auto reuse_iterations = std::make_shared<int>(LinearSolverOptions{}.reuse_max_iterations);
  auto projection = std::make_shared<std::string>("adaptive");
  auto forcing = std::make_shared<double>(NewtonOptions{}.linear_forcing);
  step->add_option("--loops", *loops, "comma list of approximate loop counts");
  step->add_option("--warmup", *warmup, "untimed steps first, so the swatch is in motion");
  step->add_option("--steps", *timed, "timed steps per size and scheme (the median is reported)");
  step->add_option("--schemes", *schemes, "newton (converged) and/or linearised (one step)");
  step->add_option("--linear-solver", *solver, "auto, cholesky, pcg or reuse");
  step->add_option("--projection", *projection, "PSD projection of term Hessians: adaptive, always, never, or shifted (exact Hessian, Levenberg–Marquardt shift)");
  step->add_option("--reuse-iterations", *reuse_iterations,
                   "reuse: CG iterations after which the current matrix is factorised");
  step->add_option("--linear-forcing", *forcing,
                   "CG's relative tolerance on a Newton step's first solve (Eisenstat–Walker after it; 0: the "
                   "solver's 1e-8)");
  step->add_flag("--json", *json, "one JSON object per size and scheme on stdout");
  register_bench_protocols(*bench);
  bench->require_subcommand(1);
  step->callback([=] {
    set_selected([=] {
      const std::vector<int> sizes = parse_int_list(*loops, "loops");
      std::vector<std::string> scheme_list;
      {
        std::stringstream ss(*schemes);
        for (std::string s; std::getline(ss, s, ',');) {
          if (s != "newton" && s != "linearised")
            throw ConfigError("--schemes", "schemes", s, "expected newton and/or linearised");
          scheme_list.push_back(s);
        }
      }
      if (scheme_list.empty()) throw ConfigError("--schemes", "schemes", *schemes, "expected newton and/or linearised");
      if (*warmup < 0) throw ConfigError("--warmup", "warmup", std::to_string(*warmup), "must be ≥ 0");
      if (*timed < 1) throw ConfigError("--steps", "steps", std::to_string(*timed), "need ≥ 1 timed step");
      const Preset p = preset("sweater");
      // Every option checked before the table's header is printed.
      const Projection projection_kind = parse_projection(*projection, "--projection", "projection");
      LinearSolverOptions linear;
      linear.kind = parse_linear_solver(*solver, "--linear-solver", "linear_solver");
      linear.reuse_max_iterations = *reuse_iterations;
      if (const std::string e = linear.validate(); !e.empty())
        throw ConfigError("--reuse-iterations", "reuse_iterations", std::to_string(*reuse_iterations), e);
      check_linear_forcing(*forcing);
      if (!*json)
        std::printf("%8s %9s %-10s %14s %8s %10s %10s %10s %8s %-8s %s %s %s\n", "loops", "dofs", "scheme",
                    "us/dof/step", "newton", "assembly", "solve", "step", "rss_MB", "solver",
                    "factorisations/timed", "linear_its", "mean_step");
      for (int n : sizes) {
        const int side = std::max(2, static_cast<int>(std::lround(std::sqrt(double(n)))));
        const SwatchSpec spec = preset_swatch(
            "sweater", "garter", side, std::max(2, static_cast<int>(std::lround(double(n) / side))));
        for (const std::string& scheme : scheme_list) {
          Model model = build_model(build_swatch(spec), p.material, Effects::all());
          model.layout.prescribe_nodes(course_nodes(model.topology(), -1));
          SimulatorOptions opt;
          opt.time_step = 1e-3;
          opt.newton.force_scale = characteristic_force(model);
          opt.newton.single_step = scheme == "linearised";
          opt.newton.projection = projection_kind;
          opt.newton.linear = linear;
          opt.newton.linear_forcing = *forcing;
          Simulator sim(model, opt);
          sim.layout_changed();
          // Progress on stderr after every step (a step of the sweater size
          // takes a minute): the time left assumes the remaining steps of
          // this size and scheme cost what the last one did.
          const int total = *warmup + *timed;
          auto progress = [&](int done, double last_s) {
            std::fprintf(stderr, "bench step: %d loops, %s: step %d/%d (%s), last %.1f s, about %.0f s left\n",
                         spec.courses * spec.wales, scheme.c_str(), done, total,
                         done <= *warmup ? "warm-up" : "timed", last_s, last_s * (total - done));
          };
          for (int i = 0; i < *warmup; ++i) progress(i + 1, sim.step().wall_s);
          std::vector<double> wall, assembly, solve, newton, linear;
          const long factorizations_before = sim.linear_solver().factorizations();
          for (int i = 0; i < *timed; ++i) {
            const long linear_before = sim.linear_solver().total_iterations();
            const StepStats st = sim.step();
            linear.push_back(sim.linear_solver().total_iterations() - linear_before);
            wall.push_back(st.wall_s);
            assembly.push_back(st.assembly_s);
            solve.push_back(st.solve_s);
            newton.push_back(st.newton_iterations);
            progress(*warmup + i + 1, st.wall_s);
          }
          const long factorizations = sim.linear_solver().factorizations() - factorizations_before;
          const int dofs = model.layout.num_free();
          const double us = 1e6 * median(wall) / dofs;
          const int loops_built = spec.courses * spec.wales;
          if (*json) {
            std::printf("{\"loops\": %d, \"dofs\": %d, \"scheme\": \"%s\", \"us_per_dof_step\": %.4g, "
                        "\"newton_iterations\": %.3g, \"assembly_s\": %.4g, \"solve_s\": %.4g, "
                        "\"step_s\": %.4g, \"peak_rss_mb\": %.1f, \"linear_solver\": \"%s\", "
                        "\"factorizations\": %ld, \"timed_steps\": %d, \"linear_iterations\": %.3g, \"mean_step_s\": %.4g}\n",
                        loops_built, dofs, scheme.c_str(), us, median(newton), median(assembly),
                        median(solve), median(wall), peak_rss_mb(),
                        to_string(sim.linear_solver().kind_used()).c_str(), factorizations, *timed, median(linear), mean(wall));
          } else {
            std::printf("%8d %9d %-10s %14.3f %8.1f %10.4f %10.4f %10.4f %8.1f %-8s %4ld/%d %6.0f %9.4f\n", loops_built,
                        dofs, scheme.c_str(), us, median(newton), median(assembly), median(solve),
                        median(wall), peak_rss_mb(), to_string(sim.linear_solver().kind_used()).c_str(),
                        factorizations, *timed, median(linear), mean(wall));
          }
          std::fflush(stdout);
        }
      }
      return 0;
    });
  });
}

}  // namespace knitcal::app
