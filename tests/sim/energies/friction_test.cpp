// Friction anchor spring (MODEL.md §3): derivatives against Richardson
// central differences and the closed forms.
#include "sim/energies/friction.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include "tests/support/finite_difference.hpp"

namespace {

using knitcal::LocalEnergy;
using knitcal::Need;
using knitcal::Vec;
using knitcal::energies::friction;
using knitcal::energies::FrictionParams;
using knitcal::testing::EnergyFn;
using knitcal::testing::max_relative_error;

constexpr double kF = 1e3;  // k_f, N/m
constexpr double kTol = 1e-6;

double pow2_step(double x) { return std::ldexp(1.0, std::ilogb(x)); }

TEST(Friction, DerivativesMatchFiniteDifferencesAtRandomConfigurations) {
  std::mt19937_64 rng(0xf41c'0001);
  std::uniform_real_distribution<double> arc(0, 0.2), slip(-1e-3, 1e-3);
  double worst_g = 0, worst_h = 0;
  for (int i = 0; i < 30; ++i) {
    const FrictionParams p{kF, arc(rng)};
    const EnergyFn<1> f = [p](const Vec<1>& q, Need need) { return friction(q, p, need); };
    const double sl = slip(rng);
    const Vec<1> q(p.anchor + sl);
    const double h = pow2_step(1e-3 * std::abs(sl));
    const LocalEnergy<1> e = f(q, Need::Hessian);
    const double eg = max_relative_error(e.gradient, knitcal::testing::fd_gradient_richardson<1>(f, q, h));
    const double eh = max_relative_error(e.hessian, knitcal::testing::fd_hessian_richardson<1>(f, q, h));
    worst_g = std::max(worst_g, eg);
    worst_h = std::max(worst_h, eh);
    EXPECT_LE(eg, kTol);
    EXPECT_LE(eh, kTol);
    const double actual_slip = q[0] - p.anchor;
    EXPECT_EQ(e.value, 0.5 * kF * actual_slip * actual_slip);
    EXPECT_EQ(e.gradient[0], kF * actual_slip);
    EXPECT_EQ(e.hessian(0, 0), kF);
  }
  std::printf("  [random] worst relative error: gradient %.2e, Hessian %.2e\n", worst_g, worst_h);
}

TEST(Friction, ZeroAtAnchor) {
  const FrictionParams p{kF, 0.0731};
  const LocalEnergy<1> e = friction(Vec<1>(0.0731), p, Need::Hessian);
  EXPECT_EQ(e.value, 0.0);
  EXPECT_EQ(e.gradient[0], 0.0);
  EXPECT_EQ(e.hessian(0, 0), kF);
}

TEST(Friction, ComputesOnlyWhatIsNeeded) {
  const FrictionParams p{kF, 0.05};
  const Vec<1> q(0.0503);
  const LocalEnergy<1> v = friction(q, p, Need::Value), g = friction(q, p, Need::Gradient),
                       h = friction(q, p, Need::Hessian);
  EXPECT_EQ(v.value, h.value);
  EXPECT_EQ(v.gradient[0], 0.0);
  EXPECT_EQ(g.hessian(0, 0), 0.0);
  EXPECT_EQ(g.gradient, h.gradient);
}

}  // namespace
