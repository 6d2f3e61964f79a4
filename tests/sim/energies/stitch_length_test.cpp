// Stitch length (paper eq. (3)): derivatives against Richardson central
// differences over the arc coordinates (s0, s1), and rest behaviour.
#include "sim/energies/stitch_length.hpp"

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
using knitcal::energies::stitch_length;
using knitcal::energies::StitchLengthParams;
using knitcal::testing::Rng;
using knitcal::testing::pow2_step;
using knitcal::testing::EnergyFn;
using knitcal::testing::max_relative_error;

constexpr double kL = 10.0;  // k_l, N
constexpr double kTol = 1e-6;

StitchLengthParams random_params(Rng& rng) { return {kL, rng.uniform(1e-3, 3e-3)}; }

TEST(StitchLength, DerivativesMatchFiniteDifferencesAtRandomConfigurations) {
  Rng rng(0x57'0001);
  double worst_g = 0, worst_h = 0;
  for (int i = 0; i < 40; ++i) {
    const StitchLengthParams p = random_params(rng);
    const EnergyFn<2> f = [p](const Vec<2>& q, Need need) { return stitch_length(q, p, need); };
    const double s0 = rng.uniform(0, 0.2);
    const Vec<2> q(s0, s0 + rng.uniform(0.5, 1.5) * p.rest_length);
    const double h = pow2_step(1e-3 * p.rest_length);
    const LocalEnergy<2> e = f(q, Need::Hessian);
    const double eg = max_relative_error(e.gradient, knitcal::testing::fd_gradient_richardson<2>(f, q, h));
    const double eh = max_relative_error(e.hessian, knitcal::testing::fd_hessian_richardson<2>(f, q, h));
    worst_g = std::max(worst_g, eg);
    worst_h = std::max(worst_h, eh);
    EXPECT_LE(eg, kTol) << q.transpose();
    EXPECT_LE(eh, kTol) << q.transpose();
    // Exact closed forms.
    const double lc = q[1] - q[0];
    EXPECT_NEAR(e.gradient[1], kL * (lc / p.rest_length - 1), 1e-13 * kL);
    EXPECT_EQ(e.gradient[0], -e.gradient[1]);
    EXPECT_EQ(e.hessian(0, 0), kL / p.rest_length);
    EXPECT_EQ(e.hessian(0, 1), -kL / p.rest_length);
    EXPECT_EQ(e.hessian, e.hessian.transpose());
  }
  std::printf("  [random] worst relative error: gradient %.2e, Hessian %.2e\n", worst_g, worst_h);
}

TEST(StitchLength, ZeroAtRestLength) {
  Rng rng(0x57'0002);
  for (int i = 0; i < 20; ++i) {
    const StitchLengthParams p = random_params(rng);
    // Exactly l_c = L_c (s0 = 0), and up to rounding of s0 + L_c elsewhere.
    const LocalEnergy<2> exact = stitch_length(Vec<2>(0.0, p.rest_length), p, Need::Gradient);
    EXPECT_EQ(exact.value, 0.0);
    EXPECT_TRUE(exact.gradient.isZero(0.0));
    const double s0 = rng.uniform(0, 0.2);
    const LocalEnergy<2> e = stitch_length(Vec<2>(s0, s0 + p.rest_length), p, Need::Gradient);
    EXPECT_LE(e.value, 1e-24 * kL * p.rest_length);
    EXPECT_LE(e.gradient.cwiseAbs().maxCoeff(), 1e-12 * kL);
  }
}

// Depends only on l_c: sliding both coordinates together changes nothing.
TEST(StitchLength, InvariantUnderCommonSliding) {
  Rng rng(0x57'0003);
  for (int i = 0; i < 20; ++i) {
    const StitchLengthParams p = random_params(rng);
    const Vec<2> q(0.0, rng.uniform(0.5, 1.5) * p.rest_length);
    const double shift = std::ldexp(1.0, -4);  // exact, so l_c is unchanged
    const LocalEnergy<2> a = stitch_length(q, p, Need::Hessian);
    const LocalEnergy<2> b = stitch_length(q.array() + shift, p, Need::Hessian);
    EXPECT_NEAR(a.value, b.value, 1e-12 * a.value);
    EXPECT_LE(max_relative_error(a.gradient, b.gradient), 1e-12);
    EXPECT_EQ(a.hessian, b.hessian);
  }
}

TEST(StitchLength, FiniteForCollapsedOrReversedContact) {
  const StitchLengthParams p{kL, 1.5e-3};
  for (double lc : {0.0, -1e-3, 1e-12}) {
    for (Need need : {Need::Value, Need::Gradient, Need::Hessian}) {
      const LocalEnergy<2> e = stitch_length(Vec<2>(0.1, 0.1 + lc), p, need);
      EXPECT_TRUE(knitcal::testing::all_finite(e)) << "l_c = " << lc;
    }
  }
}

TEST(StitchLength, ComputesOnlyWhatIsNeeded) {
  const StitchLengthParams p{kL, 1.5e-3};
  const Vec<2> q(0.1, 0.1021);
  const LocalEnergy<2> v = stitch_length(q, p, Need::Value), g = stitch_length(q, p, Need::Gradient),
                       h = stitch_length(q, p, Need::Hessian);
  EXPECT_EQ(v.value, h.value);
  EXPECT_TRUE(v.gradient.isZero(0.0));
  EXPECT_TRUE(g.hessian.isZero(0.0));
  EXPECT_EQ(g.gradient, h.gradient);
}

}  // namespace
