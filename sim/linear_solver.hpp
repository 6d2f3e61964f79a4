#pragma once
// Sparse symmetric solves for Newton steps (MODEL.md §4): CHOLMOD Cholesky
// (simplicial on small systems, supernodal on large ones) with the symbolic
// analysis reused while the pattern is unchanged;
// Jacobi-preconditioned conjugate gradients; or conjugate gradients
// preconditioned by an earlier Cholesky factor (PERFORMANCE.md: a factor
// reused over several steps handles the stiff yarn direction that defeats a
// diagonal preconditioner, and one factorisation costs tens of solves). The
// matrix is the lower triangle of a symmetric matrix (Assembler's pattern).
#include <memory>
#include <string>

#include <Eigen/Sparse>

namespace knitcal {

enum class LinearSolverKind { Auto, Cholesky, PCG, Reuse };

struct LinearSolverOptions {
  LinearSolverKind kind = LinearSolverKind::Auto;
  // Auto picks Cholesky up to this many unknowns and Reuse above
  // (PERFORMANCE.md: direct factorisation is the robust choice below ~200 K;
  // above, Jacobi-PCG needs over a thousand iterations, so Auto keeps a
  // factor and refactorises only when CG stops converging quickly).
  int auto_pcg_above = 200000;
  // Cholesky factorisations are simplicial (row by row, no BLAS) up to this
  // many unknowns and supernodal above. Debian's CHOLMOD opens OpenMP teams
  // of 4 threads inside every supernodal factorisation, whatever the
  // machine; on small systems their start-up and futex waits cost more than
  // the dense kernels save (README, "Simulating": the crossover on this
  // 2-core machine lies between 11 K and 19 K unknowns).
  int simplicial_below = 12000;
  double pcg_tolerance = 1e-8;  // relative residual
  int pcg_max_iterations = 20000;
  // Reuse: CG on the current matrix, preconditioned by the last factor. When
  // it needs more than this many iterations (or fails), the current matrix is
  // factorised and solved directly, and that factor is reused from then on.
  int reuse_max_iterations = 100;
  // Reuse: factorise at the next matrix once a CG solve costs more (in
  // seconds) than the factor's mean cost per solve so far, factorisation
  // included, so that an expensive factor is kept longer. Off: once a solve
  // needs more than half of reuse_max_iterations (deterministic).
  bool reuse_by_cost = true;

  std::string validate() const;
};

LinearSolverKind parse_linear_solver(const std::string& name, const std::string& source,
                                     const std::string& key);
std::string to_string(LinearSolverKind kind);

class LinearSolver {
 public:
  explicit LinearSolver(LinearSolverOptions options = {});
  ~LinearSolver();
  LinearSolver(LinearSolver&&) noexcept;
  LinearSolver& operator=(LinearSolver&&) noexcept;

  // Factorises (Cholesky) or prepares the preconditioner (PCG). Returns false
  // when the matrix is not positive definite (the caller regularises). Reuse
  // keeps its factor while it still preconditions well; `lower` must then
  // stay alive and unchanged until solve() has been called.
  bool factorize(const Eigen::SparseMatrix<double>& lower);
  // Solves with the last factorised matrix. Returns false on failure (for
  // Reuse also when the current matrix proves not positive definite).
  // `relative_tolerance` > 0 replaces pcg_tolerance for this solve's CG
  // (PCG, and Reuse with an old factor); a direct solve is exact anyway.
  bool solve(const Eigen::VectorXd& rhs, Eigen::VectorXd& x, double relative_tolerance = 0);

  LinearSolverKind kind_used() const { return used_; }
  // Iterations of the last solve: CG iterations for PCG and Reuse (0 when
  // Reuse solved directly with a fresh factor), 1 for Cholesky.
  int last_iterations() const { return iterations_; }
  // Numerical Cholesky factorisations so far (Cholesky and Reuse).
  long factorizations() const { return factorizations_; }
  // The sum of last_iterations() over every solve so far.
  long total_iterations() const { return total_iterations_; }
  // Forget the symbolic analysis (the pattern changed).
  void reset();

 private:
  struct Impl;
  bool cholesky_factorize(const Eigen::SparseMatrix<double>& lower);
  bool solve_once(const Eigen::VectorXd& rhs, Eigen::VectorXd& x, double tolerance);
  bool reuse_pcg(const Eigen::VectorXd& b, Eigen::VectorXd& x, double tolerance);
  LinearSolverOptions options_;
  std::unique_ptr<Impl> impl_;
  LinearSolverKind used_ = LinearSolverKind::Cholesky;
  int iterations_ = 0;
  long factorizations_ = 0, total_iterations_ = 0;
};

}  // namespace knitcal
