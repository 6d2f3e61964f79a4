// knitcal simulate: run a scene (relax, hang) and write frames and solver
// statistics to HDF5.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <sstream>

#include "apps/commands.hpp"
#include "apps/common.hpp"
#include "sim/errors.hpp"
#include "sim/results.hpp"
#include "sim/scenes.hpp"
#include "sim/swatch_io.hpp"

namespace knitcal::app {

namespace {

struct SimulateFlags {
  std::string scene = "relax";
  std::string output;
  double duration_s = 0.1;
  double time_step_s = 1e-3;
  int frame_every = 10;
  double tolerance = 1e-6;
  int max_newton = 0;  // 0: per scene default
  int anchor_iterations = 1;
  bool consistent_friction = false;
  bool single_step = false;
  std::string linear_solver = "auto";
  std::string projection = "adaptive";
  double linear_forcing = NewtonOptions{}.linear_forcing;
};

std::string scene_config_toml(const SimulateFlags& f, const SimulatorOptions& o) {
  std::ostringstream s;
  s << "[simulate]\nscene = \"" << f.scene << "\"\nduration_s = " << f.duration_s
    << "\ntime_step_s = " << o.time_step << "\nframe_every = " << f.frame_every
    << "\ntolerance = " << o.newton.tolerance << "\nmax_newton_iterations = "
    << o.newton.max_iterations << "\nanchor_iterations = " << o.anchor_iterations
    << "\nconsistent_friction = " << (o.consistent_friction ? "true" : "false")
    << "\nsingle_step = " << (o.newton.single_step ? "true" : "false") << "\nlinear_solver = \""
    << f.linear_solver << "\"\nlinear_forcing = " << o.newton.linear_forcing << "\n";
  return s.str();
}

}  // namespace

void register_simulate(CLI::App& app) {
  auto* cmd = app.add_subcommand("simulate", "run a scene (relax, hang) and write frames, "
                                             "energies and solver statistics to HDF5");
  auto flags = std::make_shared<SwatchFlags>();
  auto sim = std::make_shared<SimulateFlags>();
  flags->add_to(*cmd);
  cmd->add_option("--scene", sim->scene, "relax (free, static) or hang (top row pinned, dynamic)");
  cmd->add_option("-o,--output", sim->output, "output HDF5 file");
  cmd->add_option("--duration", sim->duration_s, "simulated time for dynamic scenes, s");
  cmd->add_option("--dt", sim->time_step_s, "time step, s");
  cmd->add_option("--frame-every", sim->frame_every, "write a frame every N steps");
  cmd->add_option("--tolerance", sim->tolerance, "Newton tolerance on the force-scaled residual");
  cmd->add_option("--max-newton", sim->max_newton, "Newton iteration limit per solve (default 50 per time step, 2000 per static solve)");
  cmd->add_option("--anchor-iterations", sim->anchor_iterations,
                  "friction projections per step (>1 iterates to consistency)");
  cmd->add_flag("--consistent-friction", sim->consistent_friction,
                "solve stick and slip within each solve (exact friction consistency)");
  cmd->add_flag("--single-step", sim->single_step,
                "one linearised Newton step per time step (the paper's scheme)");
  cmd->add_option("--linear-solver", sim->linear_solver, "auto, cholesky, pcg or reuse");
  cmd->add_option("--projection", sim->projection, "PSD projection of term Hessians: adaptive, always, never, or shifted (exact Hessian, Levenberg–Marquardt shift)");
  cmd->add_option("--linear-forcing", sim->linear_forcing,
                  "iterative solves (pcg, reuse): CG's relative tolerance on a Newton step's first solve "
                  "(Eisenstat–Walker after it; 0: the solver's 1e-8)");
  cmd->callback([flags, sim] {
    set_selected([flags, sim] {
      using Clock = std::chrono::steady_clock;
      const auto t0 = Clock::now();
      const Scene scene = parse_scene(sim->scene, "--scene", "scene");
      check_outputs({{"-o", sim->output}}, flags->inputs());
      const SwatchSpec spec = flags->spec();
      Model model = build_model(build_swatch(spec), flags->material(),
                                flags->effects(scene_effects(scene)));
      if (scene == Scene::Hang) model.layout.prescribe_nodes(course_nodes(model.topology(), -1));

      SimulatorOptions opt;
      opt.time_step = sim->time_step_s;
      opt.anchor_iterations = sim->anchor_iterations;
      opt.consistent_friction = sim->consistent_friction;
      opt.newton.tolerance = sim->tolerance;
      opt.newton.single_step = sim->single_step;
      opt.newton.force_scale = characteristic_force(model);
      if (sim->max_newton > 0) {
        opt.newton.max_iterations = sim->max_newton;
        opt.static_max_iterations = sim->max_newton;
      }
      opt.newton.linear.kind = parse_linear_solver(sim->linear_solver, "--linear-solver", "linear_solver");
      opt.newton.projection = parse_projection(sim->projection, "--projection", "projection");
      check_linear_forcing(sim->linear_forcing);
      opt.newton.linear_forcing = sim->linear_forcing;
      if (!(sim->time_step_s > 0 && std::isfinite(sim->time_step_s)))
        throw ConfigError("--dt", "dt", std::to_string(sim->time_step_s), "must be a positive, finite time step in s");
      if (!(sim->duration_s > 0 && std::isfinite(sim->duration_s)))
        throw ConfigError("--duration", "duration", std::to_string(sim->duration_s), "must be positive and finite");
      if (sim->max_newton < 0)
        throw ConfigError("--max-newton", "max_newton", std::to_string(sim->max_newton), "must be ≥ 1 (0: the default)");
      if (sim->frame_every < 1)
        throw ConfigError("--frame-every", "frame_every", std::to_string(sim->frame_every), "must be ≥ 1");
      if (scene == Scene::Hang && !model.effects.inertia)
        throw ConfigError("--effects", "effects", model.effects.to_string(),
                          "the hang scene is dynamic and needs inertia");
      // Progress for long static solves: the residual falls towards the
      // tolerance, so the estimate of the time left extrapolates its log.
      auto last_progress = std::make_shared<Clock::time_point>(Clock::now());
      auto first_residual = std::make_shared<double>(-1.0);
      if (scene == Scene::Relax)
        opt.newton.on_iteration = [=, tol = opt.newton.tolerance](int it, double residual) {
          if (*first_residual < 0) *first_residual = residual;
          if (std::chrono::duration<double>(Clock::now() - *last_progress).count() < 2.0) return;
          *last_progress = Clock::now();
          const double elapsed = std::chrono::duration<double>(Clock::now() - t0).count();
          const double done = std::log(*first_residual / std::max(residual, 1e-300)) /
                              std::log(*first_residual / tol);
          if (done > 0.01)
            std::fprintf(stderr, "simulate: Newton iteration %d, residual %.2e (tolerance %.0e), %.0f s elapsed, about %.0f s left\n",
                         it, residual, tol, elapsed, elapsed * std::max(0.0, 1 - done) / done);
          else
            std::fprintf(stderr, "simulate: Newton iteration %d, residual %.2e (tolerance %.0e), %.0f s elapsed\n",
                         it, residual, tol, elapsed);
        };
      Simulator simulator(model, opt);
      simulator.layout_changed();

      std::unique_ptr<ResultWriter> out;
      if (!sim->output.empty())
        out = std::make_unique<ResultWriter>(
            sim->output, model, effective_config_toml(model) + "\n" + scene_config_toml(*sim, opt),
            "simulate " + sim->scene);
      if (out) out->add_frame(0.0, simulator.config, simulator.energy());

      const Vec3 size0 = loop_grid_extent(model.topology(), simulator.config);
      std::ostringstream figures;
      figures.precision(6);
      int steps = 0, retries = 0, newton_total = 0, newton_max = 0;
      double solve_wall = 0;
      bool converged = true;
      if (scene == Scene::Relax) {
        const StepStats st = simulator.solve_static();
        if (out) out->add_step(st);
        steps = 1;
        newton_total = newton_max = st.newton_iterations;
        solve_wall = st.wall_s;
        converged = st.converged;
        if (!st.converged)
          std::cerr << "knitcal: warning: relax did not converge (residual " << st.residual
                    << " after " << st.newton_iterations << " Newton iterations)\n";
        if (out) out->add_frame(0.0, simulator.config, simulator.energy());
      } else {
        auto last_report = Clock::now();
        const int total_steps = static_cast<int>(std::ceil(sim->duration_s / opt.time_step - 1e-9));
        while (simulator.time < sim->duration_s - 1e-12) {
          const double saved = simulator.options().time_step;
          simulator.options().time_step = std::min(saved, sim->duration_s - simulator.time);
          StepStats st;
          try {
            st = simulator.step();
          } catch (const NumericalError& e) {
            // A step that failed even at the smallest retry: keep what was
            // simulated (the frames so far, the last state, the step table),
            // marked incomplete, then stop with the message.
            if (out) {
              out->add_frame(simulator.time, simulator.config, simulator.energy());
              out->file().attr("/", "complete", std::int64_t{0});
              out->file().attr("/", "stop_reason", std::string(e.what()));
              out->finish();
            }
            std::ostringstream o;
            o << e.what() << " (stopped at t = " << simulator.time << " s after " << steps << " steps";
            if (out) o << "; " << sim->output << " holds the " << out->frames() << " frames up to there, marked complete = 0";
            o << ")";
            throw NumericalError(o.str());
          }
          simulator.options().time_step = saved;
          ++steps;
          retries += st.retries;
          newton_total += st.newton_iterations;
          newton_max = std::max(newton_max, st.newton_iterations);
          solve_wall += st.wall_s;
          if (out) {
            out->add_step(st);
            if (steps % sim->frame_every == 0) out->add_frame(simulator.time, simulator.config, simulator.energy());
          }
          const double since = std::chrono::duration<double>(Clock::now() - last_report).count();
          if (since > 2.0) {
            const double done = simulator.time / sim->duration_s;
            const double elapsed = std::chrono::duration<double>(Clock::now() - t0).count();
            std::fprintf(stderr, "simulate: t = %.4f / %.4f s (%.0f%%), %d steps, %.0f s elapsed, about %.0f s left\n",
                         simulator.time, sim->duration_s, 100 * done, steps, elapsed,
                         elapsed * (1 - done) / std::max(done, 1e-9));
            last_report = Clock::now();
          }
        }
        (void)total_steps;
        if (out && steps % sim->frame_every != 0)
          out->add_frame(simulator.time, simulator.config, simulator.energy());
      }
      const EnergyBreakdown e = simulator.energy();
      const Vec3 size1 = loop_grid_extent(model.topology(), simulator.config);
      if (out) {
        out->file().attr("/", "complete", std::int64_t{1});
        out->finish();
      }
      const double wall = std::chrono::duration<double>(Clock::now() - t0).count();
      const int dofs = model.layout.num_free();
      if (flags->json) {
        figures << "{\"scene\": \"" << sim->scene << "\", \"effects\": \"" << model.effects.to_string()
                << "\", \"dofs\": " << dofs << ", \"steps\": " << steps << ", \"retries\": " << retries
                << ", \"newton_iterations\": " << newton_total << ", \"max_newton_iterations\": " << newton_max
                << ", \"converged\": " << (converged ? "true" : "false")
                << ", \"energy_elastic_J\": " << e.elastic << ", \"energy_gravity_J\": " << e.gravity
                << ", \"energy_kinetic_J\": " << e.kinetic << ", \"width_m\": [" << size0.x() << ", " << size1.x()
                << "], \"height_m\": [" << size0.y() << ", " << size1.y() << "], \"thickness_m\": ["
                << size0.z() << ", " << size1.z() << "], \"solve_wall_s\": " << solve_wall
                << ", \"wall_s\": " << wall << "}";
        std::cout << figures.str() << std::endl;
      } else {
        std::printf("%s: %s %d × %d, %d free DoFs, effects %s\n", sim->scene.c_str(),
                    spec.pattern.name().c_str(), spec.courses, spec.wales, dofs,
                    model.effects.to_string().c_str());
        std::printf("  steps %d, retries %d, Newton iterations %d (max %d per step)%s\n", steps, retries,
                    newton_total, newton_max, converged ? "" : ", NOT converged");
        std::printf("  loop grid  width %.3f → %.3f mm, height %.3f → %.3f mm, thickness %.3f → %.3f mm\n",
                    1e3 * size0.x(), 1e3 * size1.x(), 1e3 * size0.y(), 1e3 * size1.y(),
                    1e3 * size0.z(), 1e3 * size1.z());
        std::printf("  energy: elastic %.4e J, gravity %.4e J, kinetic %.4e J\n", e.elastic, e.gravity, e.kinetic);
        std::printf("  wall %.2f s (solver %.2f s)\n", wall, solve_wall);
        if (out) std::printf("  wrote %s (%d frames)\n", sim->output.c_str(), out->frames());
      }
      return converged ? 0 : 3;
    });
  });
}

}  // namespace knitcal::app
