// Loop contact (MODEL.md §3): derivatives against Richardson central
// differences on both sides of d, C¹ continuity at L = d, and L = 0.
#include "sim/energies/loop_contact.hpp"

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
using knitcal::energies::loop_contact;
using knitcal::energies::LoopContactParams;
using knitcal::testing::Rng;
using knitcal::testing::pow2_step;
using knitcal::testing::EnergyFn;
using knitcal::testing::max_relative_error;

constexpr double kC = 1.0;     // k_c, N
constexpr double kD = 1.5e-3;  // d = 2R, sweater preset, m
constexpr double kTol = 1e-6;
const LoopContactParams kParams{kC, kD};
const EnergyFn<2> kContact = [](const Vec<2>& q, Need need) { return loop_contact(q, kParams, need); };

struct FdError {
  double gradient, hessian;
};
FdError fd_error(const Vec<2>& q) {
  const double h = pow2_step(1e-3 * kD);
  const LocalEnergy<2> e = loop_contact(q, kParams, Need::Hessian);
  return {max_relative_error(e.gradient, knitcal::testing::fd_gradient_richardson<2>(kContact, q, h)),
          max_relative_error(e.hessian, knitcal::testing::fd_hessian_richardson<2>(kContact, q, h))};
}

// Configurations alternate between overlap (L < d) and separation (L > d),
// keeping |L − d| well above the FD step so no stencil straddles the kink.
TEST(LoopContact, DerivativesMatchFiniteDifferencesOnBothSidesOfContact) {
  Rng rng(0x1c'0001);
  double worst_g = 0, worst_h = 0;
  int active = 0;
  for (int i = 0; i < 40; ++i) {
    const double L = (i % 2) ? rng.uniform(0.05, 0.95) * kD : rng.uniform(1.05, 2.0) * kD;
    const double s_a = rng.uniform(0, 0.2);
    const Vec<2> q(s_a, s_a + L);
    const LocalEnergy<2> e = loop_contact(q, kParams, Need::Hessian);
    ASSERT_TRUE(knitcal::testing::all_finite(e));
    if (L < kD) {
      ++active;
      EXPECT_GT(e.value, 0.0);
      EXPECT_EQ(e.hessian(0, 0), kC / kD);
    } else {
      EXPECT_EQ(e.value, 0.0);
      EXPECT_TRUE(e.gradient.isZero(0.0));
      EXPECT_TRUE(e.hessian.isZero(0.0));
    }
    const FdError err = fd_error(q);
    worst_g = std::max(worst_g, err.gradient);
    worst_h = std::max(worst_h, err.hessian);
    EXPECT_LE(err.gradient, kTol) << "L/d = " << L / kD;
    EXPECT_LE(err.hessian, kTol) << "L/d = " << L / kD;
  }
  EXPECT_EQ(active, 20);
  std::printf("  [random] worst relative error: gradient %.2e, Hessian %.2e\n", worst_g, worst_h);
}

// Exactly L = d: value and gradient vanish, and the one-sided limits of the
// gradient do too, linearly (C¹). The Hessian jumps (k_c/d below, 0 above);
// at L = d the term takes the inactive branch, so central differences across
// the kink are not compared there.
TEST(LoopContact, ContinuouslyDifferentiableAtContactDistance) {
  Rng rng(0x1c'0002);
  int found = 0;
  while (found < 10) {
    const double s_a = (found == 0) ? 0.0 : rng.uniform(0, 0.2);
    const Vec<2> q(s_a, s_a + kD);
    if (q[1] - q[0] != kD) continue;  // want L = d exactly
    ++found;
    const LocalEnergy<2> at = loop_contact(q, kParams, Need::Hessian);
    EXPECT_EQ(at.value, 0.0);
    EXPECT_TRUE(at.gradient.isZero(0.0));
    EXPECT_TRUE(at.hessian.isZero(0.0));
    for (double eps : {1e-2, 1e-4, 1e-6, 1e-8}) {
      const double dL = eps * kD;
      const LocalEnergy<2> below = loop_contact(Vec<2>(0.0, kD - dL), kParams, Need::Gradient);
      const LocalEnergy<2> above = loop_contact(Vec<2>(0.0, kD + dL), kParams, Need::Gradient);
      // Below: |∂V/∂s| = k_c (d − L)/d = k_c ε → 0; above: exactly 0.
      EXPECT_NEAR(below.gradient[0], kC * eps, 1e-6 * kC * eps);
      EXPECT_NEAR(below.gradient[1], -kC * eps, 1e-6 * kC * eps);
      EXPECT_NEAR(below.value, 0.5 * kC * kD * eps * eps, 1e-6 * kC * kD * eps * eps);
      EXPECT_TRUE(above.gradient.isZero(0.0));
      EXPECT_EQ(above.value, 0.0);
    }
  }
}

TEST(LoopContact, FiniteAndSmoothAtZeroMaterialLength) {
  Rng rng(0x1c'0003);
  for (int i = 0; i < 20; ++i) {
    const double s = rng.uniform(0, 0.2);
    const Vec<2> q(s, s);
    const LocalEnergy<2> e = loop_contact(q, kParams, Need::Hessian);
    ASSERT_TRUE(knitcal::testing::all_finite(e));
    EXPECT_DOUBLE_EQ(e.value, 0.5 * kC * kD);
    EXPECT_DOUBLE_EQ(e.gradient[0], kC);  // pushes s_a back, s_b forward
    EXPECT_DOUBLE_EQ(e.gradient[1], -kC);
    const FdError err = fd_error(q);
    EXPECT_LE(err.gradient, kTol);
    EXPECT_LE(err.hessian, kTol);
  }
}

TEST(LoopContact, NoNaNAnywhere) {
  for (int i = -200; i <= 300; ++i) {
    const double L = i * 1e-2 * kD;
    for (Need need : {Need::Value, Need::Gradient, Need::Hessian})
      EXPECT_TRUE(knitcal::testing::all_finite(loop_contact(Vec<2>(0.05, 0.05 + L), kParams, need))) << L;
  }
}

TEST(LoopContact, ComputesOnlyWhatIsNeeded) {
  const Vec<2> q(0.1, 0.1 + 0.4 * kD);
  const LocalEnergy<2> v = loop_contact(q, kParams, Need::Value), g = loop_contact(q, kParams, Need::Gradient),
                       h = loop_contact(q, kParams, Need::Hessian);
  EXPECT_EQ(v.value, h.value);
  EXPECT_TRUE(v.gradient.isZero(0.0));
  EXPECT_TRUE(g.hessian.isZero(0.0));
  EXPECT_EQ(g.gradient, h.gradient);
}

}  // namespace
