#pragma once
// Newton's method for the minimisation problems of statics and implicit
// time stepping (MODEL.md §4): per-term PSD-projected Hessians, a sparse
// solve, backtracking (Armijo) line search on the objective, convergence on
// a force-scaled residual ‖∇Φ‖∞ / force_scale. A failure (NaN, no descent,
// no progress) is reported, never hidden.
#include <functional>
#include <string>

#include <Eigen/Sparse>

#include "sim/linear_solver.hpp"
#include "sim/types.hpp"

namespace knitcal {

// Φ(q) over free DoFs. eval() returns Φ (+inf where undefined) and fills the
// gradient and the Hessian (lower triangle) when asked.
class Objective {
 public:
  virtual ~Objective() = default;
  virtual double eval(const Eigen::VectorXd& q, Need need, Eigen::VectorXd* gradient,
                      const Eigen::SparseMatrix<double>** hessian) = 0;
  // Whether Hessians are PSD-projected per term.
  virtual void set_projection(bool project) = 0;
};

// How Newton uses per-term PSD projection: always; never; or adaptive —
// projected far from equilibrium (robust descent), the exact Hessian once the
// residual is below `exact_below` (quadratic convergence), falling back to the
// projected one whenever the exact one is not positive definite.
// Shifted: the exact Hessian with a Levenberg–Marquardt diagonal shift
// λ·|diag H| that grows where the Hessian is indefinite or a step has to be
// cut back, and shrinks after full steps (no PSD projection at all).
enum class Projection { Always, Never, Adaptive, Shifted };
Projection parse_projection(const std::string& name, const std::string& source,
                            const std::string& key);

struct NewtonOptions {
  int max_iterations = 50;
  double tolerance = 1e-6;   // on ‖∇Φ‖∞ / force_scale
  double force_scale = 1.0;  // N
  Projection projection = Projection::Adaptive;
  double exact_below = 1e-2;  // residual (force-scaled) where Adaptive switches
  int max_backtracks = 40;
  double armijo = 1e-4;
  // Line-search expansion: after an accepted full step, keep doubling the
  // step while Φ keeps falling, at most this many times (0: never). On a
  // flat valley, where the projected Hessian overestimates the curvature,
  // full steps fall short; on quasi-static knit protocols it saves 12–39 %
  // of Newton iterations (README, "Simulating").
  int max_expansions = 0;
  // The paper's cheap scheme: one linearised step (no line search unless the
  // full step increases Φ), whatever the residual.
  bool single_step = false;
  LinearSolverOptions linear;
  // Inexact Newton for iterative linear solves (CG of `reuse` with an old
  // factor, `pcg`) of a projected Hessian (the exact one of Adaptive near
  // equilibrium and of Shifted is solved to pcg_tolerance, so that its
  // indefiniteness is found): each solve stops at a relative residual η instead of
  // linear.pcg_tolerance, with η = linear_forcing on the first iteration
  // (the linearised scheme's only one) and then Eisenstat and Walker's
  // η = 0.9 (r_k / r_{k−1})², kept within [pcg_tolerance, linear_forcing].
  // A Newton direction needs no more than that; convergence is still judged
  // on the residual. 0: every solve to pcg_tolerance; otherwise at least
  // pcg_tolerance. Direct solves (every
  // system below LinearSolverOptions::auto_pcg_above by default) are exact
  // either way. At 1e-4 a hanging swatch's linearised steps move by 0.1 % of
  // the scheme's own error (`Simulator.InexactLinearSolvesKeepTheTrajectory`);
  // at 1e-2 by 13 %.
  double linear_forcing = 1e-4;
  bool verbose = false;  // one line per iteration on stderr
  // Called after every iteration (iteration, force-scaled residual), e.g. for progress.
  std::function<void(int, double)> on_iteration;

  std::string validate() const;
};

struct NewtonResult {
  bool converged = false;
  int iterations = 0;
  int line_search_steps = 0;
  int expansions = 0;       // doublings past a full step (max_expansions)
  int regularisations = 0;
  double residual = 0;      // final ‖∇Φ‖∞ / force_scale
  double objective = 0;
  double assembly_s = 0, solve_s = 0;
  std::string message;      // why it stopped, when it did not converge
};

NewtonResult newton_minimize(Objective& objective, Eigen::VectorXd& q, const NewtonOptions& options,
                             LinearSolver& solver);

}  // namespace knitcal
