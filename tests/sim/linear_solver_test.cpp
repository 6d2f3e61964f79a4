// LinearSolver: the three kinds agree on SPD systems; Reuse keeps an old
// Cholesky factor as the CG preconditioner while it serves, factorises again
// when it does not, and reports an indefinite matrix as a failed solve.
#include <cmath>
#include <cstdio>
#include <vector>

#include <Eigen/Dense>
#include <Eigen/Sparse>
#include <gtest/gtest.h>

#include "sim/errors.hpp"
#include "sim/linear_solver.hpp"

namespace knitcal {
namespace {

using Matrix = Eigen::SparseMatrix<double>;

// Lower triangle of a stiff chain shaped like a yarn Hessian: springs of
// stiffness k (1e4 times the rest) between neighbours, soft springs of
// stiffness s between every second DoF, and a mass-like diagonal m.
// `drift` varies each stiff spring by a factor 1 + drift·sin(i).
Matrix chain(int n, double k, double s, double m, double kink = 1.0, double drift = 0.0) {
  std::vector<Eigen::Triplet<double>> t;
  auto spring = [&](int i, int j, double c) {
    t.emplace_back(i, i, c);
    t.emplace_back(j, j, c);
    t.emplace_back(std::max(i, j), std::min(i, j), -c);
  };
  for (int i = 0; i < n; ++i) t.emplace_back(i, i, m);
  for (int i = 0; i + 1 < n; ++i) spring(i, i + 1, (i == n / 2 ? k * kink : k) * (1 + drift * std::sin(i)));
  for (int i = 0; i + 2 < n; ++i) spring(i, i + 2, s);
  Matrix a(n, n);
  a.setFromTriplets(t.begin(), t.end());
  return a;
}

double relative_residual(const Matrix& lower, const Eigen::VectorXd& x, const Eigen::VectorXd& b) {
  const Eigen::VectorXd r = b - lower.selfadjointView<Eigen::Lower>() * x;
  return r.norm() / b.norm();
}

TEST(LinearSolver, KindsAgreeOnAStiffSpdSystem) {
  const int n = 400;
  const Matrix a = chain(n, 1e4, 1.0, 1e-2);
  const Eigen::VectorXd b = Eigen::VectorXd::LinSpaced(n, -1.0, 2.0);
  Eigen::VectorXd x_chol, x;
  LinearSolver chol(LinearSolverOptions{LinearSolverKind::Cholesky});
  ASSERT_TRUE(chol.factorize(a));
  ASSERT_TRUE(chol.solve(b, x_chol));
  EXPECT_LT(relative_residual(a, x_chol, b), 1e-8);  // condition number ~1e6
  for (LinearSolverKind kind : {LinearSolverKind::PCG, LinearSolverKind::Reuse}) {
    LinearSolverOptions o;
    o.kind = kind;
    o.pcg_tolerance = 1e-13;  // the condition number is ~1e6: a tight residual for a tight error
    LinearSolver s(o);
    ASSERT_TRUE(s.factorize(a)) << to_string(kind);
    ASSERT_TRUE(s.solve(b, x)) << to_string(kind);
    std::printf("[linear] %s: %d iterations, |x − x_cholesky| / |x_cholesky| = %.2e\n", to_string(kind).c_str(),
                s.last_iterations(), (x - x_chol).norm() / x_chol.norm());
    EXPECT_LT((x - x_chol).norm() / x_chol.norm(), 1e-6) << to_string(kind);
  }
}

// A sequence of slowly changing matrices, as successive time steps give:
// one factorisation serves all of them, each solve reaching the tolerance
// in a few CG iterations; Jacobi-PCG needs far more on the same system.
// With the cost rule the solves stay as accurate, whenever it refactorises.
TEST(LinearSolver, ReuseKeepsOneFactorWhileTheMatrixChangesSlowly) {
  const int n = 400;
  LinearSolverOptions o;
  o.kind = LinearSolverKind::Reuse;
  o.reuse_by_cost = false;  // the iteration rule: deterministic
  o.reuse_max_iterations = 30;
  LinearSolver reuse(o);
  o.kind = LinearSolverKind::PCG;
  LinearSolver jacobi(o);
  const Eigen::VectorXd b = Eigen::VectorXd::LinSpaced(n, -1.0, 2.0).array().cos();
  Eigen::VectorXd x;
  int most = 0;
  for (int step = 0; step < 10; ++step) {
    // Each stiff spring drifts by up to 1 % a step, unevenly; the soft
    // springs by 5 %, the mass term by 2 %.
    const Matrix a = chain(n, 1e4, 1.0 + 0.05 * step, 1e-2 * (1 + 0.02 * step), 1.0, 0.01 * step);
    ASSERT_TRUE(reuse.factorize(a));
    ASSERT_TRUE(reuse.solve(b, x));
    EXPECT_LT(relative_residual(a, x, b), 1e-7) << "step " << step;
    if (step > 0) most = std::max(most, reuse.last_iterations());
    if (step == 9) {
      ASSERT_TRUE(jacobi.factorize(a));
      ASSERT_TRUE(jacobi.solve(b, x));
    }
  }
  std::printf("[linear] reuse over 10 drifting matrices: %ld factorisation(s), at most %d CG iterations; "
              "Jacobi-PCG on the last: %d iterations\n",
              reuse.factorizations(), most, jacobi.last_iterations());
  EXPECT_EQ(reuse.factorizations(), 1);
  EXPECT_GE(most, 2);  // the old factor is used as a preconditioner, not as the answer
  EXPECT_LE(most, 15);
  EXPECT_GT(jacobi.last_iterations(), 5 * most);

  o.kind = LinearSolverKind::Reuse;
  o.reuse_by_cost = true;
  LinearSolver by_cost(o);
  for (int step = 0; step < 10; ++step) {
    const Matrix a = chain(n, 1e4, 1.0 + 0.05 * step, 1e-2 * (1 + 0.02 * step), 1.0, 0.01 * step);
    ASSERT_TRUE(by_cost.factorize(a));
    ASSERT_TRUE(by_cost.solve(b, x));
    EXPECT_LT(relative_residual(a, x, b), 1e-7) << "step " << step;
  }
  std::printf("[linear] the cost rule on the same sequence: %ld factorisation(s)\n", by_cost.factorizations());
  EXPECT_LE(by_cost.factorizations(), 10);
}

// A solve's own tolerance (inexact Newton, NewtonOptions::linear_forcing):
// on the drifting sequence above, CG with the old factor stops at the
// relative residual asked for, in fewer iterations than at the default 1e-8.
// (Jacobi-PCG honours it too, but on this chain its residual stays above
// 1e-3 until CG's last iterations, so it saves nothing here.)
TEST(LinearSolver, ASolveStopsAtTheToleranceItIsGiven) {
  const int n = 400;
  const Eigen::VectorXd b = Eigen::VectorXd::LinSpaced(n, -1.0, 2.0).array().cos();
  for (LinearSolverKind kind : {LinearSolverKind::Reuse, LinearSolverKind::PCG}) {
    LinearSolverOptions o;
    o.kind = kind;
    o.reuse_by_cost = false;
    o.reuse_max_iterations = 30;
    LinearSolver tight(o), loose(o);
    Eigen::VectorXd x;
    long tight_its = 0, loose_its = 0;
    for (int step = 0; step < 6; ++step) {
      const Matrix a = chain(n, 1e4, 1.0 + 0.05 * step, 1e-2 * (1 + 0.02 * step), 1.0, 0.01 * step);
      ASSERT_TRUE(tight.factorize(a));
      ASSERT_TRUE(tight.solve(b, x));
      EXPECT_LT(relative_residual(a, x, b), 1e-7);
      ASSERT_TRUE(loose.factorize(a));
      ASSERT_TRUE(loose.solve(b, x, 1e-3));
      EXPECT_LT(relative_residual(a, x, b), 1e-3) << to_string(kind) << " step " << step;
      if (step > 0) {
        tight_its += tight.last_iterations();
        loose_its += loose.last_iterations();
      }
    }
    std::printf("[linear] %s: CG iterations over 5 drifting matrices at 1e-8: %ld, at 1e-3: %ld\n",
                to_string(kind).c_str(), tight_its, loose_its);
    if (kind == LinearSolverKind::Reuse) EXPECT_LT(loose_its, tight_its);
  }
}

// A matrix the old factor no longer preconditions (one spring 1e4 times
// softer, a different mass): CG gives up within reuse_max_iterations, the
// solver factorises the new matrix and solves it exactly.
TEST(LinearSolver, ReuseFactorisesAgainWhenTheOldFactorNoLongerServes) {
  const int n = 400;
  LinearSolverOptions o;
  o.kind = LinearSolverKind::Reuse;
  o.reuse_max_iterations = 5;
  LinearSolver s(o);
  const Eigen::VectorXd b = Eigen::VectorXd::LinSpaced(n, 1.0, 3.0);
  Eigen::VectorXd x;
  ASSERT_TRUE(s.factorize(chain(n, 1e4, 1.0, 1e-2)));
  ASSERT_TRUE(s.solve(b, x));
  const Matrix changed = chain(n, 1e4, 1.0, 1.0, 1e-4);
  ASSERT_TRUE(s.factorize(changed));
  ASSERT_TRUE(s.solve(b, x));
  std::printf("[linear] changed matrix: %ld factorisations, residual %.2e\n", s.factorizations(),
              relative_residual(changed, x, b));
  EXPECT_EQ(s.factorizations(), 2);
  EXPECT_LT(relative_residual(changed, x, b), 1e-8);
}

// An indefinite matrix after a good factor: the stale factorize() cannot
// tell, but solve() must fail (CG meets negative curvature, the fresh
// factorisation fails), so that Newton regularises; the next SPD matrix is
// factorised afresh.
TEST(LinearSolver, ReuseReportsAnIndefiniteMatrix) {
  const int n = 200;
  LinearSolverOptions o;
  o.kind = LinearSolverKind::Reuse;
  LinearSolver s(o);
  const Eigen::VectorXd b = Eigen::VectorXd::Ones(n);
  Eigen::VectorXd x;
  ASSERT_TRUE(s.factorize(chain(n, 1e4, 1.0, 1e-2)));
  ASSERT_TRUE(s.solve(b, x));
  const Matrix indefinite = chain(n, 1e4, 1.0, -50.0);
  ASSERT_TRUE(s.factorize(indefinite));
  EXPECT_FALSE(s.solve(b, x));
  const Matrix spd = chain(n, 1e4, 1.0, 2e-2);
  ASSERT_TRUE(s.factorize(spd));
  ASSERT_TRUE(s.solve(b, x));
  EXPECT_LT(relative_residual(spd, x, b), 1e-8);
  EXPECT_EQ(s.factorizations(), 3);
}

// Cholesky is simplicial below simplicial_below unknowns and supernodal
// above. Both are LLᵀ: they give the same solution, and both refuse a matrix
// that is not positive definite — also one with a single slightly negative
// eigenvalue, which an LDLᵀ factorisation would accept (Newton relies on the
// refusal to fall back to the projected Hessian).
TEST(LinearSolver, SimplicialAndSupernodalAgreeAndBothRefuseIndefiniteMatrices) {
  const int n = 400;
  const Matrix spd = chain(n, 1e4, 1.0, 1e-2);
  Matrix indefinite = spd;
  indefinite.coeffRef(n / 3, n / 3) -= 8.0;  // the soft uniform mode pulled negative
  const Eigen::MatrixXd dense = Eigen::MatrixXd(indefinite).selfadjointView<Eigen::Lower>();
  const double lowest = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(dense).eigenvalues()(0);
  ASSERT_LT(lowest, 0.0);
  ASSERT_GT(lowest, -0.1);  // only slightly: one negative eigenvalue near zero
  const Eigen::VectorXd b = Eigen::VectorXd::LinSpaced(n, -1.0, 2.0);
  Eigen::VectorXd x_simplicial, x_supernodal;
  for (int below : {n + 1, 0}) {
    LinearSolverOptions o;
    o.kind = LinearSolverKind::Cholesky;
    o.simplicial_below = below;
    LinearSolver s(o);
    Eigen::VectorXd& x = below > n ? x_simplicial : x_supernodal;
    ASSERT_TRUE(s.factorize(spd)) << below;
    ASSERT_TRUE(s.solve(b, x)) << below;
    EXPECT_LT(relative_residual(spd, x, b), 1e-8) << below;
    EXPECT_FALSE(s.factorize(indefinite)) << below;
    EXPECT_FALSE(s.factorize(chain(n, 1e4, 1.0, -50.0))) << below;
    ASSERT_TRUE(s.factorize(spd)) << below;  // and recovers on the next SPD matrix
  }
  std::printf("[linear] simplicial against supernodal: |dx| / |x| = %.2e\n",
              (x_simplicial - x_supernodal).norm() / x_supernodal.norm());
  EXPECT_LT((x_simplicial - x_supernodal).norm() / x_supernodal.norm(), 1e-9);
}

TEST(LinearSolver, NamesAndOptions) {
  EXPECT_EQ(parse_linear_solver("reuse", "--linear-solver", "linear_solver"), LinearSolverKind::Reuse);
  EXPECT_EQ(to_string(LinearSolverKind::Reuse), "reuse");
  EXPECT_THROW(parse_linear_solver("lu", "--linear-solver", "linear_solver"), ConfigError);
  LinearSolverOptions o;
  EXPECT_EQ(o.validate(), "");
  o.reuse_max_iterations = 0;
  EXPECT_NE(o.validate().find("reuse_max_iterations"), std::string::npos);
  o = LinearSolverOptions{};
  o.simplicial_below = -1;
  EXPECT_NE(o.validate().find("simplicial_below"), std::string::npos);
}

}  // namespace
}  // namespace knitcal
