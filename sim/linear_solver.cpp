#include "sim/linear_solver.hpp"

#include <Eigen/CholmodSupport>
#include <Eigen/IterativeLinearSolvers>

#include "sim/errors.hpp"

namespace knitcal {

std::string LinearSolverOptions::validate() const {
  if (auto_pcg_above < 0) return "auto_pcg_above: must be ≥ 0 (got " + std::to_string(auto_pcg_above) + ")";
  if (!(pcg_tolerance > 0 && pcg_tolerance < 1))
    return "pcg_tolerance: must be in (0, 1) (got " + std::to_string(pcg_tolerance) + ")";
  if (pcg_max_iterations < 1) return "pcg_max_iterations: must be ≥ 1";
  return "";
}

LinearSolverKind parse_linear_solver(const std::string& name, const std::string& source,
                                     const std::string& key) {
  if (name == "auto") return LinearSolverKind::Auto;
  if (name == "cholesky" || name == "cholmod") return LinearSolverKind::Cholesky;
  if (name == "pcg" || name == "cg") return LinearSolverKind::PCG;
  throw ConfigError(source, key, name, "unknown linear solver; known: auto, cholesky, pcg");
}

std::string to_string(LinearSolverKind kind) {
  switch (kind) {
    case LinearSolverKind::Auto: return "auto";
    case LinearSolverKind::Cholesky: return "cholesky";
    case LinearSolverKind::PCG: return "pcg";
  }
  return "?";
}

struct LinearSolver::Impl {
  using Matrix = Eigen::SparseMatrix<double>;
  Eigen::CholmodSupernodalLLT<Matrix, Eigen::Lower> cholesky;
  Eigen::ConjugateGradient<Matrix, Eigen::Lower, Eigen::DiagonalPreconditioner<double>> pcg;
  bool analysed = false;
  Impl() {
    // Not-positive-definite is an expected outcome (the caller regularises):
    // keep CHOLMOD from printing it.
    cholesky.cholmod().print = 0;
    cholesky.cholmod().error_handler = nullptr;
  }
  Eigen::Index rows = -1, nnz = -1;
};

LinearSolver::LinearSolver(LinearSolverOptions options)
    : options_(options), impl_(std::make_unique<Impl>()) {}
LinearSolver::~LinearSolver() = default;
LinearSolver::LinearSolver(LinearSolver&&) noexcept = default;
LinearSolver& LinearSolver::operator=(LinearSolver&&) noexcept = default;

void LinearSolver::reset() {
  impl_ = std::make_unique<Impl>();
}

bool LinearSolver::factorize(const Eigen::SparseMatrix<double>& lower) {
  used_ = options_.kind;
  if (used_ == LinearSolverKind::Auto)
    used_ = lower.rows() > options_.auto_pcg_above ? LinearSolverKind::PCG
                                                   : LinearSolverKind::Cholesky;
  if (used_ == LinearSolverKind::PCG) {
    impl_->pcg.setTolerance(options_.pcg_tolerance);
    impl_->pcg.setMaxIterations(options_.pcg_max_iterations);
    impl_->pcg.compute(lower);
    return impl_->pcg.info() == Eigen::Success;
  }
  if (!impl_->analysed || impl_->rows != lower.rows() || impl_->nnz != lower.nonZeros()) {
    impl_->cholesky.analyzePattern(lower);
    impl_->analysed = true;
    impl_->rows = lower.rows();
    impl_->nnz = lower.nonZeros();
  }
  impl_->cholesky.factorize(lower);
  return impl_->cholesky.info() == Eigen::Success;
}

bool LinearSolver::solve(const Eigen::VectorXd& rhs, Eigen::VectorXd& x) {
  if (used_ == LinearSolverKind::PCG) {
    x = impl_->pcg.solve(rhs);
    iterations_ = static_cast<int>(impl_->pcg.iterations());
    return impl_->pcg.info() == Eigen::Success && x.allFinite();
  }
  x = impl_->cholesky.solve(rhs);
  iterations_ = 1;
  return impl_->cholesky.info() == Eigen::Success && x.allFinite();
}

}  // namespace knitcal
