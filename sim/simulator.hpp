#pragma once
// Implicit dynamics and statics on a model (MODEL.md §4).
//
// Dynamics: backward Euler as minimisation of the incremental potential
//   Φ(q) = ‖q − q_n − h v_n‖²_M / (2h²) + (q − q_n)ᵀ D (q − q_n) / (2h) + V(q),
// with the mass matrix M evaluated at the start of the step (the
// velocity-quadratic inertial terms are dropped) and Rayleigh damping
// D = αM + βK, K the PSD-projected elastic Hessian at the start of the step.
// A step whose Newton solve fails is retried at h/2 (recursively), and the
// step size grows back after successes.
// Statics: minimise V(q) with the prescribed DoFs held at their values.
// Friction anchors are held during a solve and projected after it, with the
// normal compression lagged to the start of the step; optionally the
// projection is iterated to consistency within a step, or consistency is
// solved for exactly (consistent_friction).
#include <string>
#include <vector>

#include <Eigen/Core>

#include "sim/assembler.hpp"
#include "sim/linear_solver.hpp"
#include "sim/model.hpp"
#include "sim/newton.hpp"
#include "sim/solve_guide.hpp"

namespace knitcal {

struct SimulatorOptions {
  NewtonOptions newton;
  double time_step = 1e-3;   // s, nominal
  int max_halvings = 8;      // retries at h/2, h/4, ...
  // Newton iteration limit of a static solve: a load step from an unrelaxed
  // layout travels far (measured: 140–320 iterations on 4×4 to 5×5 swatches).
  int static_max_iterations = 2000;
  // Line-search expansions of a static solve (NewtonOptions::max_expansions;
  // time steps keep newton.max_expansions, 0 by default).
  int static_expansions = 4;
  int anchor_iterations = 1; // friction projections per step (>1: iterate to consistency)
  // Consistent friction: the solve itself decides stick or slip (each
  // anchor's spring capped at μN beyond the slip radius μN/k_f,
  // energies/friction.hpp), the exact fixed point that iterated projections
  // approach, in one solve; the anchors are projected after it as usual.
  // Off: the paper's scheme, anchors held during the solve.
  bool consistent_friction = false;
  double anchor_tolerance = 1e-9;  // m, stop iterating anchors below this change
  // Project the friction anchors after a static solve (false: the anchors
  // stay where they are, the state "right after" a sudden change such as a
  // clamp release, before any slip).
  bool project_static_anchors = true;
  std::string validate() const;
};

struct StepStats {
  double time = 0;       // s, at the end of the step
  double h = 0;          // s, the step actually taken
  int newton_iterations = 0;
  int line_search_steps = 0;
  int retries = 0;       // halvings needed before this step succeeded
  double residual = 0;
  double wall_s = 0, assembly_s = 0, solve_s = 0;
  int anchors_moved = 0;
  bool converged = false;
};

struct EnergyBreakdown {
  std::vector<std::pair<std::string, double>> terms;  // per energy family
  double elastic = 0, gravity = 0, friction = 0, kinetic = 0;
  double total() const { return elastic + gravity + kinetic; }
};

class Simulator {
 public:
  Simulator(Model& model, SimulatorOptions options);

  Model& model() { return model_; }
  Assembler& assembler() { return assembler_; }
  const SimulatorOptions& options() const { return options_; }
  SimulatorOptions& options() { return options_; }
  const LinearSolver& linear_solver() const { return solver_; }

  // Full configuration (positions and arc coordinates of every node) and the
  // velocity of every entry (prescribed entries: the velocity the scene sets).
  Eigen::VectorXd config;
  Eigen::VectorXd velocity;
  double time = 0;

  // Call after prescribing or releasing DoFs in model().layout.
  void layout_changed();
  // Re-finds the yarn-contact pairs at config (sim/yarn_contact.hpp) and
  // rebuilds the pattern when they changed; every static solve and time
  // step starts with it. No-op when yarn contact is off.
  void refresh_yarn_contacts();

  // One dynamic step of (at most) the nominal size, with retries. Prescribed
  // entries move by velocity·h during the step. Throws NumericalError when
  // even the smallest step fails.
  StepStats step();
  // Advances by `duration` in nominal steps; returns one record per step taken.
  std::vector<StepStats> advance(double duration);

  // Static equilibrium with the prescribed entries at their values in config.
  // Anchors are projected afterwards (iterated if anchor_iterations > 1).
  // When Newton fails, config and the anchors are rolled back to where they
  // were and the result says converged = false, so the caller can retry with
  // a smaller load step.
  StepStats solve_static();

  // Static solves append each equilibrium they reach to `record` and start
  // Newton from `follow`'s nearest recorded state (sim/solve_guide.hpp);
  // either may be null (the default: neither). Both must outlive the
  // solves. The counts say how many solves started from the guide and how
  // many of those fell back to their own warm start.
  void set_guide(const SolveGuide* follow, SolveGuide* record);
  int guided_solves() const { return guided_solves_; }
  int guide_fallbacks() const { return guide_fallbacks_; }

  // Relaxes along a continuous path towards a local minimum of V: `steps`
  // backward-Euler steps from rest, the velocity zeroed after each, so that
  // each step minimises V(q) + ‖q − q_n‖²_M / (2h²): an implicit gradient
  // flow in the mass metric (damping off, friction anchors held and not
  // projected; the caller's static solve projects them), h growing from h0 by
  // `growth` per step until the proximal term is negligible. A single
  // static Newton solve from far away lands in whichever basin its line
  // search happens to reach, so nearby parameters can settle in different
  // equilibria; the flow's path, and so its end, moves continuously with
  // them until the path crosses a basin boundary, which is rarer but not
  // ruled out (fit/README.md has the measured counts). Returns the summed
  // statistics; throws NumericalError when a step fails even after
  // max_halvings, InputError for h0 ≤ 0, growth < 1 or steps < 0.
  StepStats relax_flow(int steps, double h0, double growth);

  EnergyBreakdown energy();

  // Everything a static solve or a time step changes: positions,
  // velocities, time, the friction anchors and the adaptive step size's
  // state. restore() puts a snapshot back, so a load or time step can be
  // taken again from exactly where it started.
  struct Snapshot {
    Eigen::VectorXd config, velocity;
    double time = 0;
    std::vector<double> anchors;
    double h_current = 0;
    int successes_at_current = 0;
  };
  Snapshot snapshot() const;
  void restore(const Snapshot& s);
  // The friction anchors alone (empty without friction), in params() order.
  std::vector<double> anchors() const;
  void set_anchors(const std::vector<double>& anchors);

 private:
  bool try_step(double h, StepStats& stats);
  Model& model_;
  SimulatorOptions options_;
  Assembler assembler_;
  LinearSolver solver_;
  double h_current_;
  int successes_at_current_ = 0;
  const SolveGuide* follow_ = nullptr;
  SolveGuide* record_ = nullptr;
  int guide_cursor_ = 0;  // the last followed state
  int guide_failed_ = -1;  // the last state whose guided start failed
  int guided_solves_ = 0, guide_fallbacks_ = 0;
};

// A characteristic force of the model (N): the larger of one loop's bending
// force k_b/W, the wrapping stiffness k_w and a loop's weight, used to scale
// the Newton residual.
double characteristic_force(const Model& model);

}  // namespace knitcal
