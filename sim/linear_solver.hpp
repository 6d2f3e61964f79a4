#pragma once
// Sparse symmetric solves for Newton steps (MODEL.md §4): CHOLMOD supernodal
// Cholesky with the symbolic analysis reused while the pattern is unchanged,
// or preconditioned conjugate gradients for large systems. The matrix is the
// lower triangle of a symmetric matrix (Assembler's pattern).
#include <memory>
#include <string>

#include <Eigen/Sparse>

namespace knitcal {

enum class LinearSolverKind { Auto, Cholesky, PCG };

struct LinearSolverOptions {
  LinearSolverKind kind = LinearSolverKind::Auto;
  // Auto picks Cholesky up to this many unknowns and PCG above
  // (PERFORMANCE.md: direct factorisation is the robust choice below ~200 K).
  int auto_pcg_above = 200000;
  double pcg_tolerance = 1e-8;  // relative residual
  int pcg_max_iterations = 20000;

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
  // when the matrix is not positive definite (the caller regularises).
  bool factorize(const Eigen::SparseMatrix<double>& lower);
  // Solves with the last factorised matrix. Returns false on failure.
  bool solve(const Eigen::VectorXd& rhs, Eigen::VectorXd& x);

  LinearSolverKind kind_used() const { return used_; }
  int last_iterations() const { return iterations_; }
  // Forget the symbolic analysis (the pattern changed).
  void reset();

 private:
  struct Impl;
  LinearSolverOptions options_;
  std::unique_ptr<Impl> impl_;
  LinearSolverKind used_ = LinearSolverKind::Cholesky;
  int iterations_ = 0;
};

}  // namespace knitcal
