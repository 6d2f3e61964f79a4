// Global assembly: gradient and Hessian against finite differences of the
// assembled energy, rigid-motion invariance, sparsity, and the mass matrix.
#include "sim/assembler.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <cstdio>
#include <random>

#include "sim/configuration.hpp"
#include "sim/presets.hpp"

namespace knitcal {
namespace {

Model small_model(const std::string& pattern, int courses, int wales,
                  Effects effects = Effects::all()) {
  return build_model(build_swatch(preset_swatch("sweater", pattern, courses, wales)),
                     preset("sweater").material, effects);
}

// The layout perturbed: positions by ~R/5, free arc coordinates by ~R/20.
Eigen::VectorXd perturbed(const Model& m, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::VectorXd c = m.swatch.config;
  const double r = m.swatch.spec.yarn_radius_m;
  for (int i = 0; i < m.layout.full_size(); ++i) {
    if (!m.layout.is_dof(i)) continue;
    c[i] += (i % kNodeStride < 3 ? 0.2 : 0.05) * r * n(rng);
  }
  return c;
}

double energy(Assembler& a, const Eigen::VectorXd& c) {
  return a.assemble(c, Need::Value, nullptr).energy;
}

Eigen::VectorXd gradient(Assembler& a, const Eigen::VectorXd& c) {
  Eigen::VectorXd g;
  a.assemble(c, Need::Gradient, &g);
  return g;
}

TEST(Assembler, GradientAndHessianMatchFiniteDifferences) {
  for (const char* pattern : {"stockinette", "garter", "rib2x2"}) {
    Model m = small_model(pattern, 4, 4);
    Assembler a(m);
    const Eigen::VectorXd c = perturbed(m, 7);
    Eigen::VectorXd g;
    a.assemble(c, Need::Hessian, &g);
    const Eigen::MatrixXd H = Eigen::MatrixXd(a.hessian()).selfadjointView<Eigen::Lower>();
    const auto& free = m.layout.free_to_full();
    std::mt19937_64 rng(11);
    std::uniform_int_distribution<int> pick(0, m.layout.num_free() - 1);
    double worst_g = 0, worst_h = 0;
    for (int trial = 0; trial < 40; ++trial) {
      const int i = pick(rng);
      const double h = (free[i] % kNodeStride < 3 ? 1e-7 : 1e-8);
      Eigen::VectorXd cp = c, cm = c;
      cp[free[i]] += h;
      cm[free[i]] -= h;
      const double fd = (energy(a, cp) - energy(a, cm)) / (2 * h);
      worst_g = std::max(worst_g, std::abs(fd - g[i]) / std::max({std::abs(g[i]), 1e-6 * g.cwiseAbs().maxCoeff()}));
      const Eigen::VectorXd col = (gradient(a, cp) - gradient(a, cm)) / (2 * h);
      const double scale = H.col(i).cwiseAbs().maxCoeff();
      worst_h = std::max(worst_h, (col - H.col(i)).cwiseAbs().maxCoeff() / scale);
    }
    std::printf("%s: worst relative gradient error %.2e, Hessian column error %.2e\n", pattern,
                worst_g, worst_h);
    EXPECT_LT(worst_g, 1e-5) << pattern;
    EXPECT_LT(worst_h, 1e-5) << pattern;
  }
}

// The full-row Hessian product (used for the implicit-function sensitivities
// of clamp reactions) against central differences of the full gradient,
// with some nodes prescribed so that clamp rows and columns are exercised.
TEST(Assembler, FullHessianProductMatchesFiniteDifferencesOfTheFullGradient) {
  Effects fx = Effects::all();
  fx.friction = false;
  Model m = small_model("garter", 4, 4, fx);
  m.layout.prescribe_nodes({0, 1, 2, 3});
  Assembler a(m);
  a.rebuild();
  const Eigen::VectorXd c = perturbed(m, 5);
  std::mt19937_64 rng(17);
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::VectorXd d = Eigen::VectorXd::Zero(c.size());
  for (int i = 0; i < m.layout.full_size(); ++i)
    if (m.layout.is_dof(i) || m.layout.kind(i) == DofKind::Prescribed) d[i] = n(rng);
  const Eigen::VectorXd hd = a.full_hessian_product(c, d);
  const double t = 1e-8;
  const Eigen::VectorXd fd = (a.full_gradient(c + t * d) - a.full_gradient(c - t * d)) / (2 * t);
  const double err = (hd - fd).cwiseAbs().maxCoeff() / fd.cwiseAbs().maxCoeff();
  std::printf("  full Hessian product vs central differences: max relative error %.2e\n", err);
  EXPECT_LT(err, 1e-5);
  // Its free rows are the free-row product of the exact Hessian.
  const Eigen::VectorXd free_rows = a.hessian_product(c, d, false);
  EXPECT_LT((m.layout.gather(hd) - free_rows).cwiseAbs().maxCoeff(), 1e-9 * free_rows.cwiseAbs().maxCoeff());
}

TEST(Assembler, ElasticEnergyIsInvariantUnderRigidMotion) {
  Effects elastic = Effects::all();
  elastic.set("gravity", false);
  for (const char* pattern : {"stockinette", "garter", "rib1x1", "seed"}) {
    Model m = small_model(pattern, 5, 5, elastic);
    Assembler a(m);
    const Eigen::VectorXd c = perturbed(m, 3);
    const double e0 = energy(a, c);
    ASSERT_GT(e0, 0);
    const Eigen::Matrix3d rot =
        Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
    const Vec3 shift(0.1, -0.2, 0.05);
    Eigen::VectorXd moved = c;
    for (int node = 0; node < m.layout.num_nodes(); ++node)
      moved.segment<3>(x_index(node)) = rot * c.segment<3>(x_index(node)) + shift;
    const double e1 = energy(a, moved);
    EXPECT_LE(std::abs(e1 - e0), 1e-10 * std::abs(e0)) << pattern;

    // The gradient along a rigid translation vanishes.
    const Eigen::VectorXd g = gradient(a, c);
    Vec3 net = Vec3::Zero();
    for (int node = 0; node < m.layout.num_nodes(); ++node)
      for (int k = 0; k < 3; ++k) net[k] += g[m.layout.free_index(x_index(node) + k)];
    EXPECT_LE(net.norm(), 1e-9 * g.norm()) << pattern;
  }
}

TEST(Assembler, SparsityMatchesTheStencils) {
  Model m = small_model("garter", 6, 6);
  Assembler a(m);
  // Each node couples with itself and with neighbours up to two visits away
  // on each of its passes (bending); wrapping adds no farther neighbours.
  EXPECT_GT(a.max_blocks_per_row(), 0);
  EXPECT_LE(a.max_blocks_per_row(), 11);
  std::printf("garter 6x6: %lld non-zero blocks, at most %d per block row\n", a.nonzero_blocks(),
              a.max_blocks_per_row());
}

TEST(Assembler, EffectsThatAreOffAllocateNothing) {
  Effects none = Effects::all();
  for (const char* e : {"sliding", "wrapping", "gravity", "stretch"}) none.set(e, false);
  Model m = small_model("garter", 4, 4, none);
  for (const auto& term : m.terms) {
    EXPECT_NE(term->name(), "stitch_length");
    EXPECT_NE(term->name(), "loop_contact");
    EXPECT_NE(term->name(), "friction");
    EXPECT_NE(term->name(), "wrapping");
    EXPECT_NE(term->name(), "gravity");
    EXPECT_NE(term->name(), "stretch");
  }
  EXPECT_EQ(m.layout.num_free(), 3 * m.layout.num_nodes());
}

TEST(Assembler, MassMatrixIsRegularOnceAssembled) {
  for (const char* pattern : {"stockinette", "garter", "rib1x1", "rib2x2", "seed"}) {
    Model m = small_model(pattern, 4, 5);
    Assembler a(m);
    const Eigen::MatrixXd M =
        Eigen::MatrixXd(a.assemble_mass(m.swatch.config)).selfadjointView<Eigen::Lower>();
    EXPECT_LE((M - M.transpose()).cwiseAbs().maxCoeff(), 0.0);
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(M);
    const double lo = eig.eigenvalues().minCoeff(), hi = eig.eigenvalues().maxCoeff();
    std::printf("%s: mass eigenvalues in [%.3e, %.3e], condition %.1f\n", pattern, lo, hi, hi / lo);
    EXPECT_GT(lo, 1e-8 * hi) << pattern;
  }
}

}  // namespace
}  // namespace knitcal
