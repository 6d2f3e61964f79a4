// Segment mass matrix (MODEL.md §4): symmetry, semi-definiteness, its null
// space, and the kinetic energy it gives against Gauss quadrature of the
// velocity field of the material points.
#include "sim/energies/mass.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <new>
#include <random>
#include <vector>

#include <Eigen/Eigenvalues>

#include "tests/support/count_allocations.hpp"
#include "tests/support/random.hpp"

namespace {

using knitcal::Mat;
using knitcal::Vec;
using knitcal::Vec3;
using knitcal::energies::segment_mass;
using knitcal::testing::Rng;

constexpr double kRho = 5e-4;  // kg/m

// A segment with material length L ~ 0.3–3 mm and stretch |w| = l/L in 0.3–2.
Vec<8> random_segment(Rng& rng) {
  const double L = rng.log_uniform(0.3e-3, 3e-3);
  Vec3 dir = rng.point(1.0);
  while (dir.norm() < 1e-3) dir = rng.point(1.0);
  const Vec3 x_a = rng.point(5e-3);
  const double s_a = rng.uniform(0, 0.2);
  Vec<8> q;
  q << x_a, s_a, x_a + rng.uniform(0.3, 2.0) * L * dir.normalized(), s_a + L;
  return q;
}
Vec3 stretch_vector(const Vec<8>& q) { return (q.segment<3>(4) - q.segment<3>(0)) / (q[7] - q[3]); }

// Material point σ ∈ [s_a, s_b] of the linearly interpolated segment.
Vec3 material_position(const Vec<8>& q, double sigma) {
  const double t = (sigma - q[3]) / (q[7] - q[3]);
  return q.segment<3>(0) + t * (q.segment<3>(4) - q.segment<3>(0));
}

// ẋ at fixed material coordinate σ under q̇, from d/dt of
// x_a + (σ − s_a)/(s_b − s_a)·(x_b − x_a):
//   ẋ = (1−t) ẋ_a + t ẋ_b − w [(1−t) ṡ_a + t ṡ_b],  t = (σ − s_a)/L, w = (x_b − x_a)/L.
Vec3 material_velocity(const Vec<8>& q, const Vec<8>& qdot, double sigma) {
  const double t = (sigma - q[3]) / (q[7] - q[3]);
  const Vec3 w = stretch_vector(q);
  return (1 - t) * qdot.segment<3>(0) + t * qdot.segment<3>(4) - w * ((1 - t) * qdot[3] + t * qdot[7]);
}

// ½∫ρ|ẋ(σ)|² dσ over [s_a, s_b] by 3-point Gauss–Legendre (exact: the
// integrand is quadratic in σ).
double quadrature_kinetic_energy(const Vec<8>& q, const Vec<8>& qdot) {
  const double L = q[7] - q[3];
  const double nodes[3] = {-std::sqrt(0.6), 0.0, std::sqrt(0.6)};
  const double weights[3] = {5.0 / 9.0, 8.0 / 9.0, 5.0 / 9.0};
  double sum = 0;
  for (int i = 0; i < 3; ++i) {
    const double sigma = q[3] + 0.5 * L * (1 + nodes[i]);
    sum += weights[i] * material_velocity(q, qdot, sigma).squaredNorm();
  }
  return 0.5 * kRho * 0.5 * L * sum;
}

Vec<8> random_velocity(Rng& rng) {
  Vec<8> v;
  v << rng.point(0.1), rng.uniform(-0.01, 0.01), rng.point(0.1), rng.uniform(-0.01, 0.01);
  return v;
}

TEST(SegmentMass, Symmetric) {
  Rng rng(0x3a55'0001);
  for (int i = 0; i < 25; ++i) {
    const Mat<8> M = segment_mass(random_segment(rng), kRho);
    EXPECT_EQ(M, M.transpose());
  }
}

// The derivation of material_velocity checked independently: a central
// difference in time of x(σ; q + τ q̇) at fixed σ.
TEST(SegmentMass, MaterialVelocityIsTimeDerivativeAtFixedMaterialCoordinate) {
  Rng rng(0x3a55'0002);
  for (int i = 0; i < 20; ++i) {
    const Vec<8> q = random_segment(rng), qdot = random_velocity(rng);
    const double sigma = q[3] + rng.uniform(0, 1) * (q[7] - q[3]);
    const double tau = 1e-6;
    const Vec3 fd = (4 * (material_position(q + 0.5 * tau * qdot, sigma) - material_position(q - 0.5 * tau * qdot, sigma)) / tau -
                     (material_position(q + tau * qdot, sigma) - material_position(q - tau * qdot, sigma)) / (2 * tau)) /
                    3;
    const Vec3 v = material_velocity(q, qdot, sigma);
    EXPECT_LE((fd - v).norm(), 1e-6 * v.norm());
  }
}

TEST(SegmentMass, KineticEnergyEqualsQuadratureOfMaterialVelocity) {
  Rng rng(0x3a55'0003);
  double worst = 0;
  for (int i = 0; i < 40; ++i) {
    const Vec<8> q = random_segment(rng), qdot = random_velocity(rng);
    const double T_matrix = 0.5 * qdot.dot(segment_mass(q, kRho) * qdot);
    const double T_quad = quadrature_kinetic_energy(q, qdot);
    const double rel = std::abs(T_matrix - T_quad) / T_quad;
    worst = std::max(worst, rel);
    EXPECT_LE(rel, 1e-12) << "q = " << q.transpose() << "\nqdot = " << qdot.transpose();
  }
  std::printf("  [kinetic energy] worst relative difference %.2e\n", worst);
  // Rigid translation: T = ½ ρ L |v|², whatever the sliding.
  const Vec<8> q = random_segment(rng);
  const Vec3 v(0.03, -0.02, 0.05);
  Vec<8> qdot;
  qdot << v, 0, v, 0;
  EXPECT_NEAR(0.5 * qdot.dot(segment_mass(q, kRho) * qdot), 0.5 * kRho * (q[7] - q[3]) * v.squaredNorm(),
              1e-14 * kRho * (q[7] - q[3]) * v.squaredNorm());
}

TEST(SegmentMass, PositiveSemiDefinite) {
  Rng rng(0x3a55'0004);
  for (int i = 0; i < 40; ++i) {
    const Mat<8> M = segment_mass(random_segment(rng), kRho);
    const Eigen::SelfAdjointEigenSolver<Mat<8>> eig(M, Eigen::EigenvaluesOnly);
    const Vec<8> lambda = eig.eigenvalues();
    EXPECT_GE(lambda.minCoeff(), -1e-12 * lambda.maxCoeff());
  }
}

// The null space is two-dimensional, not one: each end node can move along
// the segment by w ṡ while its arc coordinate follows by ṡ, which relabels
// material and moves none (ẋ(σ) ≡ 0), independently for the two ends.
// Uniform sliding (w, 1, w, 1) is the sum of the two modes. The other six
// eigenvalues are (ρL/6)·{1, 3} × {1, 1, 1 + |w|²} (M = (ρL/6) K ⊗ A with
// K = [[2, 1], [1, 2]] and A = PᵀP, P = [I, −w]).
TEST(SegmentMass, NullSpaceIsEndNodeRelabellingIncludingUniformSliding) {
  Rng rng(0x3a55'0005);
  for (int i = 0; i < 30; ++i) {
    const Vec<8> q = random_segment(rng);
    const Mat<8> M = segment_mass(q, kRho);
    const double L = q[7] - q[3];
    const Vec3 w = stretch_vector(q);
    Vec<8> slide, end_a, end_b;
    slide << w, 1, w, 1;
    end_a << w, 1, Vec3::Zero(), 0;
    end_b << Vec3::Zero(), 0, w, 1;
    const double scale = M.norm();
    EXPECT_LE((M * slide).norm(), 1e-14 * scale * slide.norm());
    EXPECT_LE((M * end_a).norm(), 1e-14 * scale * end_a.norm());
    EXPECT_LE((M * end_b).norm(), 1e-14 * scale * end_b.norm());
    // Sliding moves no material point: the quadrature agrees.
    EXPECT_LE(quadrature_kinetic_energy(q, slide), 1e-28);

    const Eigen::SelfAdjointEigenSolver<Mat<8>> eig(M);
    const Vec<8> lambda = eig.eigenvalues();  // ascending
    const double c = kRho * L / 6, w2 = w.squaredNorm();
    Vec<6> expected;
    expected << c, c, c * (1 + w2), 3 * c, 3 * c, 3 * c * (1 + w2);
    std::sort(expected.data(), expected.data() + 6);
    EXPECT_LE(std::abs(lambda[0]), 1e-12 * lambda[7]);
    EXPECT_LE(std::abs(lambda[1]), 1e-12 * lambda[7]);
    for (int k = 0; k < 6; ++k) EXPECT_NEAR(lambda[k + 2], expected[k], 1e-12 * expected[5]) << k;
    // The two smallest eigenvectors span {end_a, end_b}.
    Eigen::Matrix<double, 8, 2> basis;
    basis << end_a, end_b;
    const Eigen::Matrix<double, 8, 2> Q = basis.householderQr().householderQ() * Eigen::Matrix<double, 8, 2>::Identity();
    for (int k = 0; k < 2; ++k) {
      const Vec<8> v = eig.eigenvectors().col(k);
      EXPECT_NEAR((Q.transpose() * v).norm(), 1.0, 1e-10);
    }
  }
}

// Documented choice: no material, no mass.
TEST(SegmentMass, ZeroForNonPositiveMaterialLength) {
  for (double L : {0.0, -1e-3}) {
    Vec<8> q;
    q << 0, 0, 0, 0.1, 1e-3, 0, 0, 0.1 + L;
    const Mat<8> M = segment_mass(q, kRho);
    EXPECT_TRUE(M.isZero(0.0));
  }
}

TEST(SegmentMass, EvaluationDoesNotAllocate) {
  Rng rng(0x3a55'0006);
  const Vec<8> q = random_segment(rng);
  double sink = 0;
  const long before = knitcal::testing::g_allocations.load();
  for (int i = 0; i < 100; ++i) sink += segment_mass(q, kRho)(3, 3);
  EXPECT_EQ(knitcal::testing::g_allocations.load(), before);
  std::vector<double> probe(16, sink);  // the counter does see allocations
  EXPECT_GT(knitcal::testing::g_allocations.load(), before);
  EXPECT_EQ(probe[0], sink);
}

}  // namespace
