// Newton's line search (sim/newton.hpp) on objectives with known minima:
// the expansion past an accepted full step, which pays where the Hessian
// overestimates the curvature (a PSD-projected Hessian on a flat valley),
// and does nothing where the Newton step is already right; and the Hessians
// Newton asks for: one per iteration, none at the converged point.
#include "sim/newton.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

namespace knitcal {
namespace {

Eigen::SparseMatrix<double> diagonal(const Eigen::VectorXd& d) {
  Eigen::SparseMatrix<double> h(d.size(), d.size());
  for (int i = 0; i < d.size(); ++i) h.insert(i, i) = d[i];
  h.makeCompressed();
  return h;
}

// Φ(q) = ½ (q − c)ᵀ A (q − c) with A diagonal; the Hessian handed to Newton
// is `overestimate` × A, as a projected Hessian that is stiffer than the
// energy along a valley.
class Quadratic final : public Objective {
 public:
  Quadratic(Eigen::VectorXd a, Eigen::VectorXd c, double overestimate)
      : a_(std::move(a)), c_(std::move(c)), over_(overestimate), h_(diagonal(over_ * a_)) {}
  double eval(const Eigen::VectorXd& q, Need need, Eigen::VectorXd* gradient,
              const Eigen::SparseMatrix<double>** hessian) override {
    ++evaluations;
    const Eigen::VectorXd d = q - c_;
    if (need >= Need::Gradient && gradient) *gradient = a_.cwiseProduct(d);
    if (need >= Need::Hessian && hessian) *hessian = &h_;
    return 0.5 * d.dot(a_.cwiseProduct(d));
  }
  void set_projection(bool) override {}
  int evaluations = 0;

 private:
  Eigen::VectorXd a_, c_;
  double over_;
  Eigen::SparseMatrix<double> h_;
};

NewtonResult minimise(Quadratic& f, Eigen::VectorXd& q, int expansions) {
  NewtonOptions o;
  o.max_iterations = 500;
  o.tolerance = 1e-10;
  o.projection = Projection::Always;
  o.max_expansions = expansions;
  LinearSolver solver(o.linear);
  return newton_minimize(f, q, o, solver);
}

TEST(Newton, ExpansionCrossesAValleyTheStiffHessianUnderestimates) {
  const Eigen::VectorXd a = (Eigen::VectorXd(3) << 1.0, 3.0, 10.0).finished();
  const Eigen::VectorXd c = (Eigen::VectorXd(3) << 0.5, -2.0, 1.0).finished();
  // Hessian 8× too stiff: each full step covers 1/8 of the way.
  Quadratic plain(a, c, 8.0), expanded(a, c, 8.0);
  Eigen::VectorXd q0 = Eigen::VectorXd::Zero(3), q1 = q0;
  const NewtonResult r0 = minimise(plain, q0, 0);
  const NewtonResult r1 = minimise(expanded, q1, 4);
  std::printf("[newton] 8x-stiff Hessian: %d iterations without expansion, %d with (%d doublings); "
              "|q - c| %.2e / %.2e\n",
              r0.iterations, r1.iterations, r1.expansions, (q0 - c).norm(), (q1 - c).norm());
  ASSERT_TRUE(r0.converged) << r0.message;
  ASSERT_TRUE(r1.converged) << r1.message;
  EXPECT_LT((q0 - c).norm(), 1e-9);
  EXPECT_LT((q1 - c).norm(), 1e-9);
  // Without expansion the error shrinks by 7/8 per step: ≥ 150 iterations
  // to 1e-10. Doubling three times lands on the minimum at once.
  EXPECT_GE(r0.iterations, 150);
  EXPECT_LE(r1.iterations, 2);
  EXPECT_GE(r1.expansions, 3);
  EXPECT_EQ(r0.expansions, 0);
}

TEST(Newton, ExpansionLeavesAnExactNewtonStepAlone) {
  const Eigen::VectorXd a = (Eigen::VectorXd(2) << 2.0, 5.0).finished();
  const Eigen::VectorXd c = (Eigen::VectorXd(2) << 1.0, 1.0).finished();
  Quadratic exact(a, c, 1.0);
  Eigen::VectorXd q = Eigen::VectorXd::Zero(2);
  const NewtonResult r = minimise(exact, q, 4);
  std::printf("[newton] exact Hessian: %d iterations, %d doublings, %d evaluations\n", r.iterations,
              r.expansions, exact.evaluations);
  ASSERT_TRUE(r.converged) << r.message;
  EXPECT_EQ(r.iterations, 1);
  EXPECT_EQ(r.expansions, 0);  // Φ(2 dq) = Φ(0) > Φ(dq): the doubling is refused
  EXPECT_LT((q - c).norm(), 1e-12);
}

TEST(Newton, ExpansionCountIsValidated) {
  NewtonOptions o;
  o.max_expansions = -1;
  EXPECT_NE(o.validate().find("max_expansions"), std::string::npos) << o.validate();
}

// An objective about c that counts the gradients and Hessians Newton asks
// for, the Hessians by projection; h_ is its diagonal Hessian's storage.
class Counting : public Objective {
 public:
  explicit Counting(Eigen::VectorXd c) : c_(std::move(c)), h_(diagonal(Eigen::VectorXd::Ones(c_.size()))) {}
  void set_projection(bool project) override { project_ = project; }
  int gradients = 0, projected = 0, exact = 0;

 protected:
  // Counts a request for the gradient / Hessian, and whether to fill it.
  bool gradient_wanted(Need need, const Eigen::VectorXd* g) {
    const bool want = need >= Need::Gradient && g;
    gradients += want;
    return want;
  }
  bool hessian_wanted(Need need, const Eigen::SparseMatrix<double>* const* h) {
    const bool want = need >= Need::Hessian && h;
    if (want) ++(project_ ? projected : exact);
    return want;
  }
  Eigen::VectorXd c_;
  Eigen::SparseMatrix<double> h_;
  bool project_ = true;
};

// Φ(q) = Σ ¼ (q_i − c_i)⁴ + ½ (q_i − c_i)²: convex, Newton converges
// quadratically from afar, passing Adaptive's switch to the exact Hessian
// on the way.
class Quartic final : public Counting {
 public:
  using Counting::Counting;
  double eval(const Eigen::VectorXd& q, Need need, Eigen::VectorXd* gradient,
              const Eigen::SparseMatrix<double>** hessian) override {
    const Eigen::ArrayXd d = (q - c_).array();
    if (gradient_wanted(need, gradient)) *gradient = (d.cube() + d).matrix();
    if (hessian_wanted(need, hessian)) {
      for (int i = 0; i < c_.size(); ++i) h_.coeffRef(i, i) = 3 * d[i] * d[i] + 1;
      *hessian = &h_;
    }
    return (0.25 * d.pow(4) + 0.5 * d.square()).sum();
  }
};

TEST(Newton, AssemblesOneHessianPerIterationAndNoneAtTheConvergedPoint) {
  const Eigen::VectorXd c = (Eigen::VectorXd(3) << 3.0, -2.0, 5.0).finished();
  for (const Projection mode : {Projection::Always, Projection::Adaptive}) {
    Quartic f(c);
    Eigen::VectorXd q = Eigen::VectorXd::Zero(3);
    NewtonOptions o;
    o.tolerance = 1e-10;
    o.projection = mode;
    LinearSolver solver(o.linear);
    const NewtonResult r = newton_minimize(f, q, o, solver);
    std::printf("[newton] quartic, %s: %d iterations, %d projected and %d exact Hessians\n",
                mode == Projection::Always ? "always projected" : "adaptive", r.iterations, f.projected, f.exact);
    ASSERT_TRUE(r.converged) << r.message;
    EXPECT_LT((q - c).norm(), 1e-9);
    EXPECT_GE(r.iterations, 5);
    // Each iteration solved with one Hessian; none was assembled and dropped
    // at the converged point or, for Adaptive, projected where it switched.
    EXPECT_EQ(f.projected + f.exact, r.iterations);
    if (mode == Projection::Adaptive) {
      EXPECT_GE(f.projected, 1);
      EXPECT_GE(f.exact, 1);
    } else {
      EXPECT_EQ(f.exact, 0);
    }
  }
}

// Φ(q) = ½ |q − c|², whose "exact" Hessian is handed over as −I: Adaptive
// tries it at once (exact_below is huge), finds no descent and falls back to
// the projected I, which lands on c. The fallback reassembles only the
// Hessian: the projection leaves the gradient as it is.
class ExactIndefinite final : public Counting {
 public:
  using Counting::Counting;
  double eval(const Eigen::VectorXd& q, Need need, Eigen::VectorXd* gradient,
              const Eigen::SparseMatrix<double>** hessian) override {
    const Eigen::VectorXd d = q - c_;
    if (gradient_wanted(need, gradient)) *gradient = d;
    if (hessian_wanted(need, hessian)) {
      for (int i = 0; i < c_.size(); ++i) h_.coeffRef(i, i) = project_ ? 1.0 : -1.0;
      *hessian = &h_;
    }
    return 0.5 * d.squaredNorm();
  }
};

TEST(Newton, AdaptiveFallbackToTheProjectedHessianReusesTheGradient) {
  const Eigen::VectorXd c = (Eigen::VectorXd(3) << 1.0, -4.0, 2.0).finished();
  ExactIndefinite f(c);
  Eigen::VectorXd q = Eigen::VectorXd::Zero(3);
  NewtonOptions o;
  o.tolerance = 1e-10;
  o.projection = Projection::Adaptive;
  o.exact_below = 1e30;
  LinearSolver solver(o.linear);
  const NewtonResult r = newton_minimize(f, q, o, solver);
  std::printf("[newton] indefinite exact Hessian: %d iterations, %d gradients, %d exact and %d projected Hessians\n",
              r.iterations, f.gradients, f.exact, f.projected);
  ASSERT_TRUE(r.converged) << r.message;
  EXPECT_LT((q - c).norm(), 1e-12);
  EXPECT_EQ(r.iterations, 1);
  EXPECT_EQ(f.exact, 1);      // tried once, no descent
  EXPECT_EQ(f.projected, 1);  // the fallback
  EXPECT_EQ(f.gradients, 2);  // the start and the accepted step; none at the fallback
}

}  // namespace
}  // namespace knitcal
