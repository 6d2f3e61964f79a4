// Friction anchor spring (MODEL.md §3): derivatives against Richardson
// central differences and the closed forms.
#include "sim/energies/friction.hpp"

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
using knitcal::energies::friction;
using knitcal::energies::FrictionParams;
using knitcal::testing::pow2_step;
using knitcal::testing::EnergyFn;
using knitcal::testing::max_relative_error;

constexpr double kF = 1e3;  // k_f, N/m
constexpr double kTol = 1e-6;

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

// The consistent scheme's capped spring (finite slip radius r): derivatives
// against central differences on both sides of the kink |d| = r (steps kept
// clear of it), the closed forms, and C¹ continuity across the kink.
TEST(Friction, CappedSpringDerivativesMatchFiniteDifferencesOnBothBranches) {
  std::mt19937_64 rng(0xf41c'0002);
  std::uniform_real_distribution<double> arc(0, 0.2), radius(1e-6, 1e-3), inside(0.05, 0.9), outside(1.1, 20);
  double worst_g = 0, worst_h = 0, worst_slip_hessian = 0;
  for (int i = 0; i < 60; ++i) {
    FrictionParams p{kF, arc(rng)};
    p.slip_radius = radius(rng);
    const bool slips = i % 2 == 1;
    const double d = (i % 4 < 2 ? 1 : -1) * p.slip_radius * (slips ? outside(rng) : inside(rng));
    const EnergyFn<1> f = [p](const Vec<1>& q, Need need) { return friction(q, p, need); };
    const Vec<1> q(p.anchor + d);
    const double h = pow2_step(1e-3 * std::min(std::abs(d), std::abs(std::abs(d) - p.slip_radius)));
    const LocalEnergy<1> e = f(q, Need::Hessian);
    const Vec<1> fd_g = knitcal::testing::fd_gradient_richardson<1>(f, q, h);
    const auto fd_h = knitcal::testing::fd_hessian_richardson<1>(f, q, h);
    const double eg = max_relative_error(e.gradient, fd_g);
    worst_g = std::max(worst_g, eg);
    EXPECT_LE(eg, kTol);
    const double slip = q[0] - p.anchor;  // d as represented
    if (slips) {
      // Beyond r: the Coulomb force k_f r = μN, no stiffness.
      EXPECT_DOUBLE_EQ(e.gradient[0], std::copysign(kF * p.slip_radius, slip));
      EXPECT_EQ(e.hessian(0, 0), 0.0);
      EXPECT_NEAR(e.value, kF * p.slip_radius * (std::abs(slip) - 0.5 * p.slip_radius), 1e-12 * e.value);
      const double ah = std::abs(fd_h(0, 0)) / kF;
      worst_slip_hessian = std::max(worst_slip_hessian, ah);
      EXPECT_LE(ah, 1e-6);
    } else {
      EXPECT_EQ(e.gradient[0], kF * slip);
      EXPECT_EQ(e.hessian(0, 0), kF);
      const double eh = max_relative_error(e.hessian, fd_h);
      worst_h = std::max(worst_h, eh);
      EXPECT_LE(eh, kTol);
    }
  }
  std::printf("  [capped] worst relative error: gradient %.2e, Hessian (stick) %.2e; |Hessian|/k_f (slip) %.2e\n",
              worst_g, worst_h, worst_slip_hessian);
  // C¹ across the kink: value and force continuous, the stiffness jumps.
  FrictionParams p{kF, 0.01};
  p.slip_radius = 2e-4;
  const double below = p.anchor + p.slip_radius * (1 - 1e-12), above = p.anchor + p.slip_radius * (1 + 1e-12);
  const LocalEnergy<1> a = friction(Vec<1>(below), p, Need::Hessian), b = friction(Vec<1>(above), p, Need::Hessian);
  EXPECT_NEAR(a.value, b.value, 1e-9 * a.value);
  EXPECT_NEAR(a.gradient[0], b.gradient[0], 1e-9 * std::abs(a.gradient[0]));
  EXPECT_EQ(a.hessian(0, 0), kF);
  EXPECT_EQ(b.hessian(0, 0), 0.0);
}

// The capped spring's minimiser against a linear elastic pull K (s_e − s)
// is the fixed point of the held-anchor scheme iterated to consistency:
// minimise with the anchor held, move the anchor so that |k_f (s − s̄)| ≤ μN,
// repeat. Both stick (|pull| ≤ μN) and slip cases.
TEST(Friction, CappedSpringMinimiserIsTheIteratedProjectionsFixedPoint) {
  const double K = 50.0, mu_n = 0.02, s_bar = 0.0;  // N/m, N, m
  for (const double s_e : {1e-5, -3e-5, 4e-4, 1e-3, -2e-3}) {
    // Iterated held-anchor projection.
    double anchor = s_bar, s = 0;
    for (int it = 0; it < 20000; ++it) {
      s = (K * s_e + kF * anchor) / (K + kF);
      const double force = kF * (s - anchor);
      if (std::abs(force) > mu_n) anchor = s - std::copysign(mu_n / kF, force);
    }
    // One minimisation with the capped spring (1-D: Newton on the C¹
    // piecewise quadratic, exact in at most two steps; a few more for safety).
    FrictionParams p{kF, s_bar};
    p.slip_radius = mu_n / kF;
    double x = 0;
    for (int it = 0; it < 10; ++it) {
      const LocalEnergy<1> e = friction(Vec<1>(x), p, Need::Hessian);
      x -= (K * (x - s_e) + e.gradient[0]) / (K + e.hessian(0, 0));
    }
    std::printf("  [fixed point] s_e %+.1e: iterated %.9e, capped %.9e\n", s_e, s, x);
    EXPECT_NEAR(x, s, 1e-12 + 1e-9 * std::abs(s));
  }
}

}  // namespace
