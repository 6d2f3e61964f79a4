#include "sim/linear_solver.hpp"

#include <Eigen/CholmodSupport>
#include <Eigen/IterativeLinearSolvers>

#include "sim/errors.hpp"
#include "sim/wall_clock.hpp"

namespace knitcal {

std::string LinearSolverOptions::validate() const {
  if (auto_pcg_above < 0) return "auto_pcg_above: must be ≥ 0 (got " + std::to_string(auto_pcg_above) + ")";
  if (simplicial_below < 0)
    return "simplicial_below: must be ≥ 0 (got " + std::to_string(simplicial_below) + ")";
  if (!(pcg_tolerance > 0 && pcg_tolerance < 1))
    return "pcg_tolerance: must be in (0, 1) (got " + std::to_string(pcg_tolerance) + ")";
  if (pcg_max_iterations < 1) return "pcg_max_iterations: must be ≥ 1";
  if (reuse_max_iterations < 1) return "reuse_max_iterations: must be ≥ 1";
  return "";
}

LinearSolverKind parse_linear_solver(const std::string& name, const std::string& source,
                                     const std::string& key) {
  if (name == "auto") return LinearSolverKind::Auto;
  if (name == "cholesky" || name == "cholmod") return LinearSolverKind::Cholesky;
  if (name == "pcg" || name == "cg") return LinearSolverKind::PCG;
  if (name == "reuse") return LinearSolverKind::Reuse;
  throw ConfigError(source, key, name, "unknown linear solver; known: auto, cholesky, pcg, reuse");
}

std::string to_string(LinearSolverKind kind) {
  switch (kind) {
    case LinearSolverKind::Auto: return "auto";
    case LinearSolverKind::Cholesky: return "cholesky";
    case LinearSolverKind::PCG: return "pcg";
    case LinearSolverKind::Reuse: return "reuse";
  }
  return "?";
}

struct LinearSolver::Impl {
  using Matrix = Eigen::SparseMatrix<double>;
  Eigen::CholmodDecomposition<Matrix, Eigen::Lower> cholesky;
  Eigen::ConjugateGradient<Matrix, Eigen::Lower, Eigen::DiagonalPreconditioner<double>> pcg;
  bool analysed = false;
  // Reuse: whether `cholesky` holds a factor, whether it is of the matrix
  // given to the last factorize(), and that matrix.
  bool has_factor = false, fresh = false, refactor_next = false;
  // Reuse's cost rule: the seconds this factor has cost so far (its
  // factorisation and the CG solves with it) and the number of solves.
  double cycle_s = 0;
  int cycle_solves = 0;
  const Matrix* current = nullptr;
  Eigen::VectorXd r, z, p, Ap;
  Impl() {
    // Not-positive-definite is an expected outcome (the caller regularises):
    // keep CHOLMOD from printing it.
    cholesky.cholmod().print = 0;
    cholesky.cholmod().error_handler = nullptr;
  }
  Eigen::Index rows = -1, nnz = -1;
  // Whether the symbolic analysis is of `lower`'s pattern.
  bool analysed_for(const Matrix& lower) const {
    return analysed && rows == lower.rows() && nnz == lower.nonZeros();
  }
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
    used_ = lower.rows() > options_.auto_pcg_above ? LinearSolverKind::Reuse
                                                   : LinearSolverKind::Cholesky;
  if (used_ == LinearSolverKind::PCG) {
    impl_->pcg.setTolerance(options_.pcg_tolerance);
    impl_->pcg.setMaxIterations(options_.pcg_max_iterations);
    impl_->pcg.compute(lower);
    return impl_->pcg.info() == Eigen::Success;
  }
  if (used_ == LinearSolverKind::Reuse) {
    impl_->current = &lower;
    if (impl_->has_factor && impl_->analysed_for(lower) && !impl_->refactor_next) {
      impl_->fresh = false;  // keep the old factor; solve() finds out whether it still serves
      return true;
    }
  }
  return cholesky_factorize(lower);
}

bool LinearSolver::cholesky_factorize(const Eigen::SparseMatrix<double>& lower) {
  if (!impl_->analysed_for(lower)) {
    // Both modes are LLᵀ, so a matrix that is not positive definite fails
    // either way (the caller regularises).
    impl_->cholesky.setMode(lower.rows() < options_.simplicial_below ? Eigen::CholmodSimplicialLLt
                                                                     : Eigen::CholmodSupernodalLLt);
    impl_->cholesky.analyzePattern(lower);
    impl_->analysed = true;
    impl_->rows = lower.rows();
    impl_->nnz = lower.nonZeros();
  }
  ++factorizations_;
  const auto t0 = Clock::now();
  impl_->cholesky.factorize(lower);
  const bool ok = impl_->cholesky.info() == Eigen::Success;
  impl_->cycle_s = seconds_since(t0);
  impl_->cycle_solves = 1;
  // A failed factorisation leaves no usable factor behind.
  impl_->has_factor = ok;
  impl_->fresh = ok;
  impl_->refactor_next = false;
  return ok;
}

// Conjugate gradients on the current matrix, preconditioned by the old
// factor, from x = 0. Returns false when it does not reach the tolerance in
// reuse_max_iterations or meets non-positive curvature.
bool LinearSolver::reuse_pcg(const Eigen::VectorXd& b, Eigen::VectorXd& x, double tolerance) {
  Impl& m = *impl_;
  const auto A = m.current->selfadjointView<Eigen::Lower>();
  const double target = tolerance * b.norm();
  x.setZero(b.size());
  m.r = b;
  m.z = m.cholesky.solve(m.r);
  m.p = m.z;
  double rz = m.r.dot(m.z);
  for (int k = 1; k <= options_.reuse_max_iterations; ++k) {
    m.Ap.noalias() = A * m.p;
    const double pAp = m.p.dot(m.Ap);
    if (!(pAp > 0) || !(rz > 0)) return false;
    const double a = rz / pAp;
    x.noalias() += a * m.p;
    m.r.noalias() -= a * m.Ap;
    iterations_ = k;
    if (m.r.norm() <= target) return x.allFinite();
    m.z = m.cholesky.solve(m.r);
    const double rz_next = m.r.dot(m.z);
    m.p = m.z + (rz_next / rz) * m.p;
    rz = rz_next;
  }
  return false;
}

bool LinearSolver::solve(const Eigen::VectorXd& rhs, Eigen::VectorXd& x, double relative_tolerance) {
  const bool ok = solve_once(rhs, x, relative_tolerance > 0 ? relative_tolerance : options_.pcg_tolerance);
  total_iterations_ += iterations_;
  return ok;
}

bool LinearSolver::solve_once(const Eigen::VectorXd& rhs, Eigen::VectorXd& x, double tolerance) {
  if (used_ == LinearSolverKind::PCG) {
    impl_->pcg.setTolerance(tolerance);
    x = impl_->pcg.solve(rhs);
    iterations_ = static_cast<int>(impl_->pcg.iterations());
    return impl_->pcg.info() == Eigen::Success && x.allFinite();
  }
  if (used_ == LinearSolverKind::Reuse) {
    iterations_ = 0;
    if (!impl_->fresh) {
      const auto t0 = Clock::now();
      if (reuse_pcg(rhs, x, tolerance)) {
        const double cg_s = seconds_since(t0);
        Impl& m = *impl_;
        // Factorise at the next matrix when this solve cost more than the
        // factor's mean cost per solve so far: the factor is ageing faster
        // than a new one would pay back (with reuse_by_cost off, only when
        // CG slows to half its limit).
        const bool ageing = options_.reuse_by_cost ? cg_s * (m.cycle_solves + 1) > m.cycle_s + cg_s
                                                   : 2 * iterations_ > options_.reuse_max_iterations;
        m.cycle_s += cg_s;
        ++m.cycle_solves;
        if (ageing) m.refactor_next = true;
        return true;
      }
      // The old factor no longer serves: factorise the current matrix. If
      // that fails the matrix is not positive definite (the caller regularises).
      if (!cholesky_factorize(*impl_->current)) return false;
    }
    x = impl_->cholesky.solve(rhs);
    return impl_->cholesky.info() == Eigen::Success && x.allFinite();
  }
  x = impl_->cholesky.solve(rhs);
  iterations_ = 1;
  return impl_->cholesky.info() == Eigen::Success && x.allFinite();
}

}  // namespace knitcal
