// Gravity (MODEL.md §3): derivatives against Richardson central differences,
// including the x–s cross terms, and the weight each node carries.
#include "sim/energies/gravity.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include "tests/support/finite_difference.hpp"
#include "tests/support/random.hpp"

namespace {

using knitcal::LocalEnergy;
using knitcal::Need;
using knitcal::Vec;
using knitcal::Vec3;
using knitcal::energies::gravity;
using knitcal::energies::GravityParams;
using knitcal::testing::Rng;
using knitcal::testing::pow2_step;
using knitcal::testing::EnergyFn;
using knitcal::testing::max_relative_error;

constexpr double kRho = 5e-4;  // kg/m (MODEL.md §3)
constexpr double kTol = 1e-6;

struct FdError {
  double gradient = 0, hessian = 0;
};

// Richardson FD with a step per coordinate through q = q0 + diag(step)·z.
template <int N>
FdError fd_error(const EnergyFn<N>& f, const Vec<N>& q0, const Vec<N>& step) {
  const EnergyFn<N> scaled = [&](const Vec<N>& z, Need need) {
    LocalEnergy<N> e = f(q0 + step.cwiseProduct(z), need);
    e.gradient = step.cwiseProduct(e.gradient);
    e.hessian = step.asDiagonal() * e.hessian * step.asDiagonal();
    return e;
  };
  const Vec<N> z0 = Vec<N>::Zero();
  const Vec<N> inv = step.cwiseInverse();
  const Vec<N> g_fd = inv.cwiseProduct(knitcal::testing::fd_gradient_richardson<N>(scaled, z0, 1.0));
  const knitcal::Mat<N> H_fd =
      inv.asDiagonal() * knitcal::testing::fd_hessian_richardson<N>(scaled, z0, 1.0) * inv.asDiagonal();
  const LocalEnergy<N> e = f(q0, Need::Hessian);
  return {max_relative_error(e.gradient, g_fd), max_relative_error(e.hessian, H_fd)};
}

Vec<8> random_segment(Rng& rng) {
  const Vec3 x_a = rng.point(5e-3);
  const double s_a = rng.uniform(0, 0.2);
  Vec<8> q;
  q << x_a, s_a, x_a + rng.point(2e-3), s_a + rng.log_uniform(0.3e-3, 3e-3);
  return q;
}

GravityParams params_for(Rng& rng, int i) {
  GravityParams p;
  p.linear_density = kRho;
  if (i % 2) p.gravity = rng.point(10.0);  // any direction, not only −y
  return p;
}

TEST(Gravity, DerivativesMatchFiniteDifferencesAtRandomConfigurations) {
  Rng rng(0x9a41'0001);
  FdError worst;
  for (int i = 0; i < 40; ++i) {
    const GravityParams p = params_for(rng, i);
    const EnergyFn<8> f = [p](const Vec<8>& q, Need need) { return gravity(q, p, need); };
    const Vec<8> q = random_segment(rng);
    const double h = pow2_step(1e-3 * (q[7] - q[3]));
    const FdError err = fd_error<8>(f, q, Vec<8>::Constant(h));
    worst.gradient = std::max(worst.gradient, err.gradient);
    worst.hessian = std::max(worst.hessian, err.hessian);
    EXPECT_LE(err.gradient, kTol) << q.transpose();
    EXPECT_LE(err.hessian, kTol) << q.transpose();
  }
  std::printf("  [random] worst relative error: gradient %.2e, Hessian %.2e\n", worst.gradient, worst.hessian);
}

TEST(Gravity, EachNodeCarriesHalfTheWeight) {
  Rng rng(0x9a41'0002);
  for (int i = 0; i < 25; ++i) {
    const GravityParams p = params_for(rng, i);
    const Vec<8> q = random_segment(rng);
    const double L = q[7] - q[3];
    const LocalEnergy<8> e = gravity(q, p, Need::Hessian);
    const Vec3 expected = -kRho * L * p.gravity / 2;
    EXPECT_LE((e.gradient.segment<3>(0) - expected).norm(), 1e-15 * expected.norm());
    EXPECT_LE((e.gradient.segment<3>(4) - expected).norm(), 1e-15 * expected.norm());
    // The arc derivatives: moving s_b adds material at height gᵀ(x_a + x_b)/2.
    const double height = p.gravity.dot(q.segment<3>(0) + q.segment<3>(4)) / 2;
    EXPECT_NEAR(e.gradient[7], -kRho * height, 1e-15 * std::abs(kRho * height));
    EXPECT_NEAR(e.gradient[3], kRho * height, 1e-15 * std::abs(kRho * height));
    // Only x–s cross terms: the x–x and s–s blocks vanish.
    EXPECT_EQ(e.hessian(3, 7), 0.0);
    EXPECT_EQ(e.hessian(3, 3), 0.0);
    EXPECT_TRUE((e.hessian.block<3, 3>(0, 4).isZero(0.0)));
    EXPECT_EQ(e.hessian, e.hessian.transpose());
  }
}

// V equals −∫ρ gᵀx(σ) dσ over the linearly interpolated segment (midpoint
// rule is exact for a linear integrand; two points to be safe).
TEST(Gravity, EqualsIntegralOverTheSegment) {
  Rng rng(0x9a41'0003);
  for (int i = 0; i < 20; ++i) {
    const GravityParams p = params_for(rng, i);
    const Vec<8> q = random_segment(rng);
    const double L = q[7] - q[3];
    const double t0 = 0.5 - 0.5 / std::sqrt(3.0), t1 = 0.5 + 0.5 / std::sqrt(3.0);
    auto x = [&](double t) { return Vec3((1 - t) * q.segment<3>(0) + t * q.segment<3>(4)); };
    const double integral = -kRho * p.gravity.dot(x(t0) + x(t1)) / 2 * L;
    EXPECT_NEAR(gravity(q, p, Need::Value).value, integral, 1e-13 * std::abs(integral) + 1e-30);
  }
}

TEST(Gravity, FiniteForDegenerateMaterialLength) {
  GravityParams p;
  p.linear_density = kRho;
  for (double L : {0.0, -1e-3, 1e-300}) {
    Vec<8> q;
    q << 1e-3, 2e-3, 0, 0.1, 2e-3, 1e-3, 0, 0.1 + L;
    for (Need need : {Need::Value, Need::Gradient, Need::Hessian})
      EXPECT_TRUE(knitcal::testing::all_finite(gravity(q, p, need))) << "L = " << L;
  }
}

TEST(Gravity, ComputesOnlyWhatIsNeeded) {
  Rng rng(0x9a41'0004);
  GravityParams p;
  p.linear_density = kRho;
  const Vec<8> q = random_segment(rng);
  const LocalEnergy<8> v = gravity(q, p, Need::Value), g = gravity(q, p, Need::Gradient),
                       h = gravity(q, p, Need::Hessian);
  EXPECT_EQ(v.value, h.value);
  EXPECT_TRUE(v.gradient.isZero(0.0));
  EXPECT_TRUE(g.hessian.isZero(0.0));
  EXPECT_EQ(g.gradient, h.gradient);
}

}  // namespace
