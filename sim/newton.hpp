#pragma once
// Newton's method for the minimisation problems of statics and implicit
// time stepping (MODEL.md §4): per-term PSD-projected Hessians, a sparse
// solve, backtracking (Armijo) line search on the objective, convergence on
// a force-scaled residual ‖∇Φ‖∞ / force_scale. A failure (NaN, no descent,
// no progress) is reported, never hidden.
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
};

struct NewtonOptions {
  int max_iterations = 50;
  double tolerance = 1e-6;   // on ‖∇Φ‖∞ / force_scale
  double force_scale = 1.0;  // N
  bool project_psd = true;
  int max_backtracks = 40;
  double armijo = 1e-4;
  // The paper's cheap scheme: one linearised step (no line search unless the
  // full step increases Φ), whatever the residual.
  bool single_step = false;
  LinearSolverOptions linear;

  std::string validate() const;
};

struct NewtonResult {
  bool converged = false;
  int iterations = 0;
  int line_search_steps = 0;
  int regularisations = 0;
  double residual = 0;      // final ‖∇Φ‖∞ / force_scale
  double objective = 0;
  double assembly_s = 0, solve_s = 0;
  std::string message;      // why it stopped, when it did not converge
};

NewtonResult newton_minimize(Objective& objective, Eigen::VectorXd& q, const NewtonOptions& options,
                             LinearSolver& solver);

}  // namespace knitcal
