// Stretch (MODEL.md §3): derivatives against Richardson central differences at
// random and hard configurations, and the physics the term must respect.
#include "sim/energies/stretch.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <new>
#include <random>
#include <vector>

#include <Eigen/Geometry>

#include "tests/support/count_allocations.hpp"
#include "tests/support/finite_difference.hpp"
#include "tests/support/random.hpp"


namespace {

using knitcal::LocalEnergy;
using knitcal::Mat3;
using knitcal::Need;
using knitcal::Vec;
using knitcal::Vec3;
using knitcal::energies::stretch;
using knitcal::energies::StretchParams;
using knitcal::testing::Rng;
using knitcal::testing::pow2_step;
using knitcal::testing::EnergyFn;
using knitcal::testing::max_relative_error;

constexpr double kPi = 3.14159265358979323846;
const double kS = 1e7 * kPi * 0.75e-3 * 0.75e-3;  // Y π R², sweater preset, ≈ 17.7 N
constexpr double kTol = 1e-6;

const StretchParams kParams{kS};
const EnergyFn<8> kStretch = [](const Vec<8>& q, Need need) { return stretch(q, kParams, need); };

// Largest power of two ≤ x: q ± h and q ± h/2 are then exact in floating point,
// so the finite-difference step carries no rounding of its own.
struct FdError {
  double gradient = 0, hessian = 0;
};

// Richardson FD with a step per coordinate, through the change of variables
// q = q0 + diag(step)·z: the shared helpers differentiate in z with unit step,
// and the chain rule (g_z = D g, H_z = D H D) is undone before comparing.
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

// [x_a, s_a, x_b, s_b] with current length ≈ l along dir and material length ≈ L.
Vec<8> segment(const Vec3& x_a, double s_a, const Vec3& dir, double l, double L) {
  Vec<8> q;
  q << x_a, s_a, x_a + l * dir, s_a + L;
  return q;
}
double current_length(const Vec<8>& q) { return (q.segment<3>(4) - q.segment<3>(0)).norm(); }
double material_length(const Vec<8>& q) { return q[7] - q[3]; }

// Steps relative to the scale on which V varies: l for positions (V is
// quadratic in l, and l varies on the scale l), L for arc coordinates (1/L).
Vec<8> steps_for(const Vec<8>& q, double rel = 1e-3) {
  const double hx = pow2_step(rel * current_length(q));
  const double hs = pow2_step(rel * material_length(q));
  Vec<8> h;
  h << hx, hx, hx, hs, hx, hx, hx, hs;
  return h;
}

struct Worst {
  explicit Worst(const char* n) : name(n) {}
  const char* name;
  FdError worst;
  void add(const FdError& e) {
    worst.gradient = std::max(worst.gradient, e.gradient);
    worst.hessian = std::max(worst.hessian, e.hessian);
  }
  ~Worst() { std::printf("  [%s] worst relative error: gradient %.2e, Hessian %.2e\n", name, worst.gradient, worst.hessian); }
};

void expect_fd_agreement(const Vec<8>& q, Worst& w) {
  const LocalEnergy<8> e = stretch(q, kParams, Need::Hessian);
  ASSERT_TRUE(knitcal::testing::all_finite(e)) << q.transpose();
  const FdError err = fd_error<8>(kStretch, q, steps_for(q));
  w.add(err);
  EXPECT_LE(err.gradient, kTol) << "q = " << q.transpose();
  EXPECT_LE(err.hessian, kTol) << "q = " << q.transpose();
}

TEST(Stretch, DerivativesMatchFiniteDifferencesAtRandomConfigurations) {
  Rng rng(0x5eed0001);
  Worst w{"random"};
  for (int i = 0; i < 50; ++i) {
    const double L = rng.log_uniform(0.3e-3, 3e-3);
    const double ratio = rng.uniform(0.6, 1.4);
    expect_fd_agreement(segment(rng.point(5e-3), rng.uniform(0, 0.2), rng.direction(), ratio * L, L), w);
  }
}

TEST(Stretch, DerivativesMatchFiniteDifferencesAtVeryShortSegments) {
  Rng rng(0x5eed0002);
  Worst w{"l, L ~ 1e-7 m"};
  for (int i = 0; i < 30; ++i) {
    const double L = rng.log_uniform(5e-8, 2e-7);
    const double ratio = rng.uniform(0.5, 1.5);
    expect_fd_agreement(segment(rng.point(5e-3), rng.uniform(0, 0.2), rng.direction(), ratio * L, L), w);
  }
}

TEST(Stretch, DerivativesMatchFiniteDifferencesUnderHeavyCompression) {
  Rng rng(0x5eed0003);
  Worst w{"l << L"};
  for (int i = 0; i < 25; ++i) {
    const double L = rng.log_uniform(0.3e-3, 3e-3);
    const double ratio = rng.log_uniform(1e-4, 1e-2);
    expect_fd_agreement(segment(rng.point(5e-3), rng.uniform(0, 0.2), rng.direction(), ratio * L, L), w);
  }
}

TEST(Stretch, LargeButFiniteAsMaterialLengthVanishes) {
  Rng rng(0x5eed0004);
  Worst w{"L -> 0+"};
  for (int i = 0; i < 25; ++i) {
    const double L = rng.log_uniform(1e-12, 1e-9);
    const double l = rng.uniform(0.5e-3, 2e-3);
    const Vec<8> q = segment(rng.point(5e-3), rng.uniform(0, 0.2), rng.direction(), l, L);
    const LocalEnergy<8> e = stretch(q, kParams, Need::Hessian);
    ASSERT_TRUE(knitcal::testing::all_finite(e));
    EXPECT_GT(e.value, 1e2);  // ½ k l²/L ≥ 4e3 J: large, as it should be
    expect_fd_agreement(q, w);
  }
}

// At rest the gradient vanishes, so a relative comparison is meaningless; it
// is checked in absolute terms against the force scale k_s, and the Hessian
// (nonzero at rest) relatively.
TEST(Stretch, ZeroAndStationaryAtRest) {
  Rng rng(0x5eed0005);
  double worst_hessian = 0;
  for (int i = 0; i < 25; ++i) {
    const double L = rng.log_uniform(0.3e-3, 3e-3);
    const Vec<8> q = segment(rng.point(5e-3), rng.uniform(0, 0.2), rng.direction(), L, L);
    const LocalEnergy<8> e = stretch(q, kParams, Need::Hessian);
    EXPECT_LE(std::abs(e.value), 1e-24 * kS * L);
    EXPECT_LE(e.gradient.cwiseAbs().maxCoeff(), 1e-12 * kS);
    const Vec<8> g_fd = knitcal::testing::fd_gradient_richardson<8>(kStretch, q, pow2_step(1e-3 * L));
    EXPECT_LE(g_fd.cwiseAbs().maxCoeff(), 1e-9 * kS);
    const FdError err = fd_error<8>(kStretch, q, steps_for(q));
    worst_hessian = std::max(worst_hessian, err.hessian);
    EXPECT_LE(err.hessian, kTol);
  }
  std::printf("  [rest] worst Hessian relative error %.2e\n", worst_hessian);

  // Exactly l = L: axis-aligned so that l = |dx| is exact, and s_a = 0 so L = s_b.
  Vec<8> q;
  q << 1.25e-3, -2e-3, 0.5e-3, 0.0, 2.25e-3, -2e-3, 0.5e-3, 0.0;
  q[7] = current_length(q);
  ASSERT_EQ(current_length(q), material_length(q));
  const LocalEnergy<8> e = stretch(q, kParams, Need::Hessian);
  EXPECT_EQ(e.value, 0.0);
  EXPECT_EQ(e.gradient.cwiseAbs().maxCoeff(), 0.0);
}

TEST(Stretch, NonPositiveMaterialLengthIsInfiniteWithZeroDerivatives) {
  Rng rng(0x5eed0006);
  for (int i = 0; i < 25; ++i) {
    const double L = (i == 0) ? 0.0 : -rng.log_uniform(1e-9, 3e-3);
    Vec<8> q = segment(rng.point(5e-3), rng.uniform(0, 0.2), rng.direction(), 1e-3, L);
    if (i == 0) q[7] = q[3];
    ASSERT_LE(material_length(q), 0.0);
    for (Need need : {Need::Value, Need::Gradient, Need::Hessian}) {
      const LocalEnergy<8> e = stretch(q, kParams, need);
      EXPECT_EQ(e.value, std::numeric_limits<double>::infinity());
      EXPECT_TRUE(e.gradient.isZero(0.0));
      EXPECT_TRUE(e.hessian.isZero(0.0));
    }
  }
}

// Documented choice: where a second-derivative coefficient would overflow a
// double, the state is treated as L ≤ 0, for every Need alike.
TEST(Stretch, OverflowingMaterialLengthIsTreatedAsNonPositive) {
  Vec<8> q;
  q << 0, 0, 0, 0, 1e-3, 0, 0, 1e-200;  // V_LL = k l²/L³ ≈ 1e595
  for (Need need : {Need::Value, Need::Gradient, Need::Hessian}) {
    const LocalEnergy<8> e = stretch(q, kParams, need);
    EXPECT_EQ(e.value, std::numeric_limits<double>::infinity());
    EXPECT_TRUE(e.gradient.isZero(0.0));
    EXPECT_TRUE(e.hessian.isZero(0.0));
  }
}

// l = 0: the cone part −k l has no derivative there; the term returns the
// derivatives of its smooth part ½k(l²/L + L) (see stretch.cpp).
TEST(Stretch, CoincidentNodesGiveFiniteDerivatives) {
  Rng rng(0x5eed0007);
  for (int i = 0; i < 20; ++i) {
    const double L = rng.log_uniform(1e-7, 3e-3);
    const Vec3 x = rng.point(5e-3);
    const double s_a = rng.uniform(0, 0.2);
    const Vec<8> q = segment(x, s_a, rng.direction(), 0.0, L);
    const double Lq = material_length(q);
    const LocalEnergy<8> e = stretch(q, kParams, Need::Hessian);
    ASSERT_TRUE(knitcal::testing::all_finite(e));
    EXPECT_NEAR(e.value, 0.5 * kS * Lq, 1e-14 * kS * Lq);
    EXPECT_TRUE(e.gradient.segment<3>(0).isZero(0.0));
    EXPECT_TRUE(e.gradient.segment<3>(4).isZero(0.0));
    EXPECT_NEAR(e.gradient[7], 0.5 * kS, 1e-14 * kS);
    EXPECT_NEAR(e.gradient[3], -0.5 * kS, 1e-14 * kS);
    Mat3 I = Mat3::Identity();
    // (Copies: max_relative_error indexes data() linearly, so it needs contiguous storage.)
    const Mat3 H_aa = e.hessian.block<3, 3>(0, 0), H_ab = e.hessian.block<3, 3>(0, 4);
    EXPECT_LE(max_relative_error(H_aa, Mat3(kS / Lq * I)), 1e-14);
    EXPECT_LE(max_relative_error(H_ab, Mat3(-kS / Lq * I)), 1e-14);
    EXPECT_EQ(e.hessian.col(3).norm(), 0.0);
    EXPECT_EQ(e.hessian.col(7).norm(), 0.0);

    // The returned gradient is the symmetric limit ½[g(+δe) + g(−δe)].
    const Vec3 dir = rng.direction();
    const double delta = 1e-6 * Lq;
    Vec<8> qp = q, qm = q;
    qp.segment<3>(4) += delta * dir;
    qm.segment<3>(4) -= delta * dir;
    const Vec<8> g_mean =
        0.5 * (stretch(qp, kParams, Need::Gradient).gradient + stretch(qm, kParams, Need::Gradient).gradient);
    EXPECT_LE((g_mean - e.gradient).cwiseAbs().maxCoeff(), 1e-5 * kS);
  }
  // Nearly coincident, near the origin: tiny l (finite, large Hessian) and
  // l² below the smallest normal double (taken as coincident).
  for (double l : {1e-30, 1e-160, 4.9e-324}) {
    Vec<8> q;
    q << 0, 0, 0, 0, l, 0, 0, 1e-3;
    for (Need need : {Need::Value, Need::Gradient, Need::Hessian})
      EXPECT_TRUE(knitcal::testing::all_finite(stretch(q, kParams, need))) << "l = " << l;
  }
}

TEST(Stretch, InvariantUnderRigidMotion) {
  Rng rng(0x5eed0008);
  for (int i = 0; i < 25; ++i) {
    const double L = rng.log_uniform(0.3e-3, 3e-3);
    double ratio;
    do ratio = rng.uniform(0.6, 1.4);
    while (std::abs(ratio - 1) < 0.05);
    const Vec<8> q = segment(rng.point(5e-3), rng.uniform(0, 0.2), rng.direction(), ratio * L, L);
    const Eigen::Quaterniond rot(Eigen::AngleAxisd(rng.uniform(0, 2 * kPi), rng.direction()));
    const Mat3 R = rot.toRotationMatrix();
    const Vec3 t = rng.point(1e-2);
    Vec<8> q2 = q;
    q2.segment<3>(0) = R * q.segment<3>(0) + t;
    q2.segment<3>(4) = R * q.segment<3>(4) + t;

    const LocalEnergy<8> e = stretch(q, kParams, Need::Hessian);
    const LocalEnergy<8> e2 = stretch(q2, kParams, Need::Hessian);
    EXPECT_LE(std::abs(e2.value - e.value), 1e-12 * std::abs(e.value));
    knitcal::Mat<8> T = knitcal::Mat<8>::Identity();
    T.block<3, 3>(0, 0) = R;
    T.block<3, 3>(4, 4) = R;
    const Vec<8> g_rot = T * e.gradient;
    EXPECT_LE(max_relative_error(e2.gradient, g_rot), 1e-12);
    // Rigid motion moves no material: the gradient has no net force or torque.
    EXPECT_LE((e.gradient.segment<3>(0) + e.gradient.segment<3>(4)).norm(), 1e-12 * e.gradient.norm());
  }
}

TEST(Stretch, ForceMagnitudeIsStiffnessTimesStrain) {
  Rng rng(0x5eed0009);
  for (int i = 0; i < 25; ++i) {
    const double L = rng.log_uniform(0.3e-3, 3e-3);
    const Vec<8> q = segment(rng.point(5e-3), rng.uniform(0, 0.2), rng.direction(), rng.uniform(0.5, 1.5) * L, L);
    const double l = current_length(q), Lq = material_length(q);
    const double tension = kS * (l / Lq - 1);
    const Vec<8> g = stretch(q, kParams, Need::Gradient).gradient;
    EXPECT_LE(std::abs(g.segment<3>(4).norm() - std::abs(tension)), 1e-12 * std::abs(tension));
    EXPECT_LE(std::abs(g.segment<3>(0).norm() - std::abs(tension)), 1e-12 * std::abs(tension));
    // A stretched segment pulls its ends together: −∂V/∂x_b points back to x_a.
    const Vec3 e = (q.segment<3>(4) - q.segment<3>(0)) / l;
    EXPECT_LE((g.segment<3>(4) - tension * e).norm(), 1e-12 * std::abs(tension));
  }
}

TEST(Stretch, ComputesOnlyWhatIsNeededAndAgreesAcrossNeeds) {
  Rng rng(0x5eed000a);
  for (int i = 0; i < 20; ++i) {
    const double L = rng.log_uniform(0.3e-3, 3e-3);
    const Vec<8> q = segment(rng.point(5e-3), rng.uniform(0, 0.2), rng.direction(), rng.uniform(0.5, 1.5) * L, L);
    const LocalEnergy<8> v = stretch(q, kParams, Need::Value);
    const LocalEnergy<8> g = stretch(q, kParams, Need::Gradient);
    const LocalEnergy<8> h = stretch(q, kParams, Need::Hessian);
    EXPECT_EQ(v.value, h.value);
    EXPECT_EQ(g.value, h.value);
    EXPECT_TRUE(v.gradient.isZero(0.0));
    EXPECT_TRUE(g.hessian.isZero(0.0));
    EXPECT_EQ(g.gradient, h.gradient);
    EXPECT_EQ(h.hessian, h.hessian.transpose());
  }
}

TEST(Stretch, EvaluationDoesNotAllocate) {
  Vec<8> q;
  q << 1e-3, 2e-3, -1e-3, 0.05, 2.1e-3, 2.4e-3, -0.7e-3, 0.0512;
  double sink = 0;
  const long before = knitcal::testing::g_allocations.load();
  for (int i = 0; i < 100; ++i) sink += stretch(q, kParams, Need::Hessian).hessian(0, 0);
  EXPECT_EQ(knitcal::testing::g_allocations.load(), before);
  EXPECT_TRUE(std::isfinite(sink));
  // The counter does see allocations.
  std::vector<double> probe(16, sink);
  EXPECT_GT(knitcal::testing::g_allocations.load(), before);
  EXPECT_EQ(probe[3], sink);
}

}  // namespace
