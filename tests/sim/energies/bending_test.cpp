// Bending with jamming (MODEL.md §3): derivatives against finite differences,
// the hard spots θ = 0, θ → π, θ = θ_j, tiny segments, and physics checks.
#include "sim/energies/bending.hpp"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>

#include "tests/support/finite_difference.hpp"

namespace knitcal::energies {
namespace {

using testing::all_finite;
using testing::EnergyFn;
using testing::fd_gradient_richardson;
using testing::fd_hessian_richardson;
using testing::max_relative_error;

constexpr double kPi = 3.14159265358979323846;
constexpr int kXa = 0, kSa = 3, kXb = 4, kXc = 7, kSc = 10;

// FD step relative to the shortest segment. With Richardson extrapolation the
// truncation error is O((h/|e|)⁴) and negligible; what remains is round-off
// ~ε|e|/h, amplified up to 1e3× on entries at max_relative_error's floor.
// Over 2000 random stencils the worst entrywise error was 1.0e-6 at
// h = 1e-6·|e| but 1.3e-8 at h = 1e-4·|e|, hence the latter.
constexpr double kStepRel = 1e-4;

// Sweater preset (MODEL.md §3 table).
BendingParams sweater(bool jamming) {
  BendingParams p;
  p.k_b = 1.767e-9;
  p.jamming = jamming;
  p.theta_jam = kPi / 2;
  p.jam_factor = 10.0;
  return p;
}

// Draws are built from the raw mt19937_64 stream and sequenced explicitly:
// the std:: distributions differ between standard libraries and function
// arguments are evaluated in unspecified order, either of which would change
// the configurations from one toolchain to the next.
struct Uniform {
  double lo, hi;
  double operator()(std::mt19937_64& rng) const {
    return lo + (hi - lo) * (static_cast<double>(rng() >> 11) * 0x1.0p-53);
  }
};

Vec3 random_vec(std::mt19937_64& rng, Uniform u) {
  Vec3 v;
  for (int i = 0; i < 3; ++i) v[i] = u(rng);
  return v;
}

Mat3 random_rotation(std::mt19937_64& rng) {
  Eigen::Vector4d c;
  do {
    for (int i = 0; i < 4; ++i) c[i] = Uniform{-1, 1}(rng);
  } while (c.norm() < 0.1);
  return Eigen::Quaterniond(c[0], c[1], c[2], c[3]).normalized().toRotationMatrix();
}

// Stencil with segment lengths l1, l2 and turning angle θ, in a frame R at x0;
// Δu = ratio·(l1 + l2).
Vec<11> make_stencil(double l1, double l2, double theta, double ratio, const Mat3& R,
                     const Vec3& x0, double s_a) {
  const Vec3 xa = x0;
  const Vec3 xb = xa + l1 * R.col(0);
  const Vec3 xc = xb + l2 * (std::cos(theta) * R.col(0) + std::sin(theta) * R.col(1));
  Vec<11> q;
  q << xa, s_a, xb, xc, s_a + ratio * (l1 + l2);
  return q;
}

EnergyFn<11> energy(const BendingParams& p) {
  return [p](const Vec<11>& q, Need need) { return bending(q, p, need); };
}

struct FdErrors {
  double gradient;
  double hessian;
};

// The FD step rounded to a power of two, so that q[i] ± h and q[i] ± h/2 are
// exact for |q[i]| < 2^52·h and the helpers' division by 2h is by the step
// actually taken. With swatch coordinates ~0.05 m and 1e-7 m segments
// (h ≈ 1e-11 m) an arbitrary h is otherwise off by ulp(0.05)/h ≈ 1e-6
// relative, which showed up as 1e-4 FD "errors" of the term.
double exact_step(double h) { return std::exp2(std::round(std::log2(h))); }

// h is the absolute step on every coordinate (positions and arc coordinates
// share the length scale).
FdErrors fd_errors(const BendingParams& p, const Vec<11>& q, double h_approx) {
  const double h = exact_step(h_approx);
  const EnergyFn<11> f = energy(p);
  const LocalEnergy<11> e = f(q, Need::Hessian);
  EXPECT_TRUE(all_finite(e));
  return {max_relative_error(e.gradient, fd_gradient_richardson<11>(f, q, h)),
          max_relative_error(e.hessian, fd_hessian_richardson<11>(f, q, h))};
}

double measured_angle(const Vec<11>& q) {
  return turning_angle(q.segment<3>(kXb) - q.segment<3>(kXa),
                       q.segment<3>(kXc) - q.segment<3>(kXb));
}

double min_length(const Vec<11>& q) {
  return std::min((q.segment<3>(kXb) - q.segment<3>(kXa)).norm(),
                  (q.segment<3>(kXc) - q.segment<3>(kXb)).norm());
}

TEST(TurningAngle, KnownAnglesAndRange) {
  const Vec3 x(1, 0, 0), y(0, 1, 0);
  EXPECT_EQ(turning_angle(x, x), 0.0);
  EXPECT_NEAR(turning_angle(x, y), kPi / 2, 1e-15);
  EXPECT_NEAR(turning_angle(x, -x), kPi, 1e-15);
  EXPECT_NEAR(turning_angle(x, Vec3(1, 1, 0)), kPi / 4, 1e-15);
  EXPECT_NEAR(turning_angle(2e-3 * x, Vec3(1e-3, 1e-11, 0)), 1e-8, 1e-22);
  EXPECT_EQ(turning_angle(Vec3::Zero(), x), 0.0);
}

// ≥ 20 random realistic configurations each, jamming on and off, including
// angles above θ_j; kept 1e-2 away from θ_j so the FD stencil does not
// straddle the Hessian jump there.
void random_fd_check(bool jamming, double length_scale, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  const Uniform len{0.5, 2.0}, ratio{0.8, 1.2}, angle{0.02, kPi - 0.05}, pos{-0.05, 0.05};
  const BendingParams p = sweater(jamming);
  int above_jam = 0;
  double worst_g = 0, worst_h = 0;
  for (int n = 0; n < 40; ++n) {
    double theta = angle(rng);
    if (std::abs(theta - p.theta_jam) < 1e-2) theta += 2e-2;
    above_jam += theta > p.theta_jam;
    const double l1 = len(rng) * length_scale;
    const double l2 = len(rng) * length_scale;
    const double r = ratio(rng);
    const Mat3 R = random_rotation(rng);
    const Vec3 x0 = random_vec(rng, pos);
    const double s0 = pos(rng);
    const Vec<11> q = make_stencil(l1, l2, theta, r, R, x0, s0);
    const FdErrors err = fd_errors(p, q, kStepRel * min_length(q));
    EXPECT_LE(err.gradient, 1e-6) << "config " << n << " θ=" << theta;
    EXPECT_LE(err.hessian, 1e-6) << "config " << n << " θ=" << theta;
    worst_g = std::max(worst_g, err.gradient);
    worst_h = std::max(worst_h, err.hessian);
  }
  EXPECT_GE(above_jam, 10);
  std::printf("  [jamming=%d, scale=%g m] worst FD rel. error: gradient %.2e, Hessian %.2e\n",
              jamming, length_scale, worst_g, worst_h);
}

TEST(BendingFd, RandomConfigurationsNoJamming) { random_fd_check(false, 1e-3, 20240601); }
TEST(BendingFd, RandomConfigurationsJamming) { random_fd_check(true, 1e-3, 20240602); }
TEST(BendingFd, RandomVeryShortSegments) { random_fd_check(true, 1e-7, 20240603); }

TEST(BendingFd, MixedSegmentLengths) {
  const BendingParams p = sweater(true);
  std::mt19937_64 rng(7);
  for (double theta : {0.3, 2.0}) {
    const Vec<11> q = make_stencil(1e-7, 1e-3, theta, 1.0, random_rotation(rng),
                                   Vec3(0.01, -0.02, 0.03), 0.1);
    const FdErrors err = fd_errors(p, q, kStepRel * min_length(q));
    EXPECT_LE(err.gradient, 1e-6);
    EXPECT_LE(err.hessian, 1e-6);
  }
}

// θ = 0 exactly: positions chosen so that e2 == e1 bit for bit. In a build
// that does not contract a·b − c·d into an FMA (the default x86-64 one) the
// cross product, θ, V and ∇V are then exactly 0; with FMA contraction
// (-march=native) |t1 × t1| comes out ~1e-17, so the checks allow that
// rounding-level residue rather than demand bit-exact zeros.
TEST(BendingHardSpots, ExactlyStraight) {
  const BendingParams p = sweater(true);
  const Vec3 xa(0.01, 0.02, -0.03), e(1e-3, -2e-3, 5e-4);
  const Vec3 xb = xa + e, xc = xb + (xb - xa);
  ASSERT_EQ(((xc - xb) - (xb - xa)).norm(), 0.0);
  Vec<11> q;
  q << xa, 0.25, xb, xc, 0.25 + 1.1 * 2 * e.norm();
  ASSERT_LE(measured_angle(q), 1e-15);

  const LocalEnergy<11> E = bending(q, p, Need::Hessian);
  ASSERT_TRUE(all_finite(E));
  const double l1 = (xb - xa).norm(), l2 = (xc - xb).norm(), du = q[kSc] - q[kSa];
  EXPECT_LE(E.value, 1e-28 * p.k_b / du);
  EXPECT_LE(E.gradient.norm(), 1e-14 * p.k_b / (l1 * du));

  // Closed form at θ = 0: V ≈ (k_b/Δu)|P(e2/l2 − e1/l1)|², P the projector normal
  // to the yarn, so the (x_a, x_c) block is +2k_b P/(l1 l2 Δu); Δu-entries
  // vanish with V and ∇V.
  const Vec3 t = (xb - xa) / l1;
  const Mat3 P = Mat3::Identity() - t * t.transpose();
  const double c = 2 * p.k_b / du;
  // (Blocks are copied into Mat3: max_relative_error walks data() contiguously.)
  EXPECT_LE(max_relative_error(Mat3(E.hessian.block<3, 3>(kXa, kXa)), Mat3(c * P / (l1 * l1))),
            1e-14);
  EXPECT_LE(max_relative_error(Mat3(E.hessian.block<3, 3>(kXa, kXc)), Mat3(c * P / (l1 * l2))),
            1e-14);
  EXPECT_LE(max_relative_error(Mat3(E.hessian.block<3, 3>(kXc, kXc)), Mat3(c * P / (l2 * l2))),
            1e-14);
  EXPECT_LE(E.hessian.col(kSa).norm(), 1e-14 * E.hessian.norm());
  EXPECT_LE(E.hessian.col(kSc).norm(), 1e-14 * E.hessian.norm());

  const EnergyFn<11> f = energy(p);
  const double h = exact_step(kStepRel * l1);
  EXPECT_LE(max_relative_error(E.hessian, fd_hessian_richardson<11>(f, q, h)), 1e-6);
  // The exact gradient is 0, so compare the FD one in absolute terms against
  // the gradient scale of a unit-radian bend, k_b/(l Δu).
  EXPECT_LE(fd_gradient_richardson<11>(f, q, h).norm(), 1e-9 * p.k_b / (l1 * du));
}

// Hard spot θ → 0. The bending direction is the component of e2 normal to
// e1, of relative size θ, which rounding of t1, t2 determines only to ~ε/θ:
// the gradient (itself O(θ)) is backward stable but carries a relative error
// ~2.5ε/θ, 2.6e-7 at θ = 1e-9 (worst of 200 rotations), and
// max_relative_error's floor magnifies that by up to 1e3 on the O(θ²)
// tangential and arc-coordinate entries. So below θ = 1e-6 the gradient is
// compared in norm; the Hessian, which is O(1) and smooth through θ = 0,
// entrywise throughout. The step is 1e-6·|e|: the FD truncation error
// relative to an O(θ) gradient is ~(h/|e|)⁴/θ, too large at θ = 1e-9 for the
// 1e-4·|e| used elsewhere.
TEST(BendingHardSpots, NearlyStraight) {
  const BendingParams p = sweater(true);
  std::mt19937_64 rng(11);
  const Mat3 R = random_rotation(rng);
  const Vec3 x0(0.02, 0.01, -0.01);
  const Vec<11> q0 = make_stencil(1.2e-3, 0.9e-3, 0.0, 1.05, R, x0, 0.3);
  const LocalEnergy<11> E0 = bending(q0, p, Need::Hessian);
  const EnergyFn<11> f = energy(p);
  for (double theta : {1e-6, 1e-8, 1e-9}) {
    const Vec<11> q = make_stencil(1.2e-3, 0.9e-3, theta, 1.05, R, x0, 0.3);
    const LocalEnergy<11> E = bending(q, p, Need::Hessian);
    ASSERT_TRUE(all_finite(E));
    const double h = exact_step(1e-6 * min_length(q));
    const Vec<11> g_fd = fd_gradient_richardson<11>(f, q, h);
    const double err_g_norm = (E.gradient - g_fd).norm() / E.gradient.norm();
    const double err_g = max_relative_error(E.gradient, g_fd);
    const double err_h = max_relative_error(E.hessian, fd_hessian_richardson<11>(f, q, h));
    EXPECT_LE(err_g_norm, 1e-6) << "θ=" << theta;
    if (theta >= 1e-6) {
      EXPECT_LE(err_g, 1e-6) << "θ=" << theta;
    }
    EXPECT_LE(err_h, 1e-6) << "θ=" << theta;
    std::printf("  [θ = %g] FD rel. error: gradient %.2e (norm %.2e), Hessian %.2e\n", theta,
                err_g, err_g_norm, err_h);
    // The Hessian is smooth through θ = 0 (θ² is smooth there): it moves by
    // O(θ) relative (the x–s entries are themselves O(θ)).
    EXPECT_LE((E.hessian - E0.hessian).norm(), 10 * theta * E0.hessian.norm()) << "θ=" << theta;
  }
}

// Hard spot θ = π − δ. The energy is a cone of radius δ (in angle) there: the
// Hessian grows like 1/δ and the n-th derivatives like 1/δ^(n−1), so the FD
// step must be small against δ·|e| (h = 0.01·δ·|e| at δ = 1e-3, where
// truncation dominates; 0.02·δ·|e| at δ = 1e-6). Round-off then limits the
// agreement: as at θ → 0, the bending direction, here the component of e2
// normal to −e1, is conditioned only to ~ε/δ, so the FD Hessian carries an
// error ~ε/(0.02·δ) of its largest entry, which max_relative_error's floor
// (1e-3 of that entry) magnifies up to 1e3×. Over 200 rotations at δ = 1e-6
// the worst entrywise errors were 2.7e-5 (gradient) and 7.8e-5 (Hessian), the
// worst norm-wise ones 6e-8 and 1.2e-7. So at δ = 1e-6 the entrywise
// tolerances are loosened to 1e-4 and 2e-4, while the norm-wise relative
// errors are held to 1e-6 at both δ.
TEST(BendingHardSpots, NearlyFolded) {
  struct Case {
    double delta, step_factor, tol_gradient, tol_hessian;
  };
  const BendingParams p = sweater(true);
  const EnergyFn<11> f = energy(p);
  std::mt19937_64 rng(13);
  for (const Case c : {Case{1e-3, 0.01, 1e-6, 1e-6}, Case{1e-6, 0.02, 1e-4, 2e-4}}) {
    const Vec<11> q = make_stencil(1e-3, 1.3e-3, kPi - c.delta, 0.9, random_rotation(rng),
                                   Vec3(-1e-3, 4e-3, 0.0), 5e-3);
    ASSERT_NEAR(measured_angle(q), kPi - c.delta, 1e-13);  // construction round-off
    const double h = exact_step(c.step_factor * c.delta * min_length(q));
    const LocalEnergy<11> E = f(q, Need::Hessian);
    ASSERT_TRUE(all_finite(E));
    const Vec<11> g_fd = fd_gradient_richardson<11>(f, q, h);
    const Mat<11> H_fd = fd_hessian_richardson<11>(f, q, h);
    const double err_g = max_relative_error(E.gradient, g_fd);
    const double err_h = max_relative_error(E.hessian, H_fd);
    const double err_g_norm = (E.gradient - g_fd).norm() / E.gradient.norm();
    const double err_h_norm = (E.hessian - H_fd).norm() / E.hessian.norm();
    EXPECT_LE(err_g, c.tol_gradient) << "δ=" << c.delta;
    EXPECT_LE(err_h, c.tol_hessian) << "δ=" << c.delta;
    EXPECT_LE(err_g_norm, 1e-6) << "δ=" << c.delta;
    EXPECT_LE(err_h_norm, 1e-6) << "δ=" << c.delta;
    std::printf("  [θ = π − %g] FD rel. error: gradient %.2e (norm %.2e), "
                "Hessian %.2e (norm %.2e)\n",
                c.delta, err_g, err_g_norm, err_h, err_h_norm);
  }
}

// Beyond the sin θ floor (1e-8) the result is a finite regularisation, not
// the (undefined) derivative of the cone tip: check finiteness and that the
// gradient stays bounded by its value on the smooth side and vanishes at the
// exact fold.
TEST(BendingHardSpots, ExactFoldIsFinite) {
  const BendingParams p = sweater(true);
  const Vec<11> q_ref = make_stencil(1e-3, 1e-3, kPi - 1e-6, 1.0, Mat3::Identity(),
                                     Vec3::Zero(), 0.0);
  const double g_ref = bending(q_ref, p, Need::Gradient).gradient.norm();
  for (double delta : {1e-9, 1e-12, 0.0}) {
    const Vec<11> q = make_stencil(1e-3, 1e-3, kPi - delta, 1.0, Mat3::Identity(),
                                   Vec3::Zero(), 0.0);
    const LocalEnergy<11> E = bending(q, p, Need::Hessian);
    EXPECT_TRUE(all_finite(E)) << "δ=" << delta;
    EXPECT_LE(E.gradient.norm(), 1.01 * g_ref) << "δ=" << delta;
  }
  Vec<11> q;  // exact antiparallel in exactly representable coordinates
  q << 0, 0, 0, 0, 1e-3, 0, 0, 0, 0, 0, 2e-3;
  ASSERT_EQ(measured_angle(q), kPi);
  const LocalEnergy<11> E = bending(q, p, Need::Hessian);
  ASSERT_TRUE(all_finite(E));
  EXPECT_EQ(E.gradient.segment<3>(kXa).norm(), 0.0);
  EXPECT_EQ(E.gradient.segment<3>(kXc).norm(), 0.0);
}

// The jamming term is C¹ at θ_j: value and gradient continuous; the Hessian
// jumps by exactly F'' − F''₋ = 2k_b(c_j − 1), i.e. by (2k_b(c_j−1)/Δu) ∇θ∇θᵀ.
TEST(BendingHardSpots, ContinuousGradientAtJammingAngle) {
  const BendingParams p = sweater(true);
  std::mt19937_64 rng(17);
  const Mat3 R = random_rotation(rng);
  const Vec3 x0(0.003, -0.002, 0.001);
  const double tiny = 1e-10;
  const Vec<11> qm = make_stencil(1e-3, 1.1e-3, p.theta_jam - tiny, 1.1, R, x0, 0.02);
  const Vec<11> qp = make_stencil(1e-3, 1.1e-3, p.theta_jam + tiny, 1.1, R, x0, 0.02);
  ASSERT_LT(measured_angle(qm), p.theta_jam);
  ASSERT_GT(measured_angle(qp), p.theta_jam);
  const LocalEnergy<11> Em = bending(qm, p, Need::Hessian), Ep = bending(qp, p, Need::Hessian);
  EXPECT_LE(std::abs(Ep.value - Em.value) / Em.value, 1e-8);
  EXPECT_LE(max_relative_error(Ep.gradient, Em.gradient), 1e-8);

  // ∇θ = −∇u / sin θ, and ∇u is the gradient of the k_b θ² part over −A.
  const BendingParams plain = sweater(false);
  const double du = qp[kSc] - qp[kSa];
  const double theta = measured_angle(qp);
  Vec<11> grad_theta = bending(qp, plain, Need::Gradient).gradient;
  grad_theta *= du / (2 * p.k_b * theta);  // ∂V/∂q = (2k_b θ/Δu) ∂θ/∂q on positions
  grad_theta[kSa] = grad_theta[kSc] = 0;
  const Mat<11> jump = (2 * p.k_b * (p.jam_factor - 1) / du) * grad_theta * grad_theta.transpose();
  EXPECT_LE(max_relative_error(Mat<11>(Ep.hessian - Em.hessian), jump), 1e-6);

  // FD on each side, with steps that do not cross θ_j.
  for (const Vec<11>* q : {&qm, &qp}) {
    const Vec<11> qs = make_stencil(1e-3, 1.1e-3, measured_angle(*q) + (q == &qp ? 1e-4 : -1e-4),
                                    1.1, R, x0, 0.02);
    const FdErrors err = fd_errors(p, qs, 1e-9);
    EXPECT_LE(err.gradient, 1e-6);
    EXPECT_LE(err.hessian, 1e-6);
    std::printf("  [θ_j %+.0e] FD rel. error: gradient %.2e, Hessian %.2e\n",
                measured_angle(qs) - p.theta_jam, err.gradient, err.hessian);
  }
}

TEST(BendingHardSpots, NoNanAnywhere) {
  std::mt19937_64 rng(19);
  for (bool jamming : {false, true}) {
    const BendingParams p = sweater(jamming);
    for (double theta : {0.0, 1e-300, 1e-16, 1e-12, 1e-8, 1e-4, 9.99e-3, 1e-2, 1.00001e-2, 0.5,
                         kPi / 2, 2.5, kPi - 1e-3, kPi - 1e-6, kPi - 1e-8, kPi - 1e-10,
                         kPi - 1e-14, kPi}) {
      for (double l : {1e-7, 1e-3, 1e-1}) {
        const Vec<11> q = make_stencil(l, 0.7 * l, theta, 1.0, random_rotation(rng),
                                       Vec3(0.01, 0.02, 0.03), 0.0);
        EXPECT_TRUE(all_finite(bending(q, p, Need::Hessian))) << "θ=" << theta << " l=" << l;
      }
    }
  }
}

TEST(BendingHardSpots, SeriesBranchBoundaryIsSeamless) {
  // Around θ = 1e-2 the coefficients switch from Taylor series to the closed
  // form; both must agree to rounding.
  const BendingParams p = sweater(false);
  const auto at = [&](double theta) {
    return bending(make_stencil(1e-3, 1e-3, theta, 1.0, Mat3::Identity(), Vec3::Zero(), 0), p,
                   Need::Hessian);
  };
  const LocalEnergy<11> a = at(1e-2 * (1 - 1e-12)), b = at(1e-2 * (1 + 1e-12));
  EXPECT_LE(max_relative_error(a.hessian, b.hessian), 1e-10);
  EXPECT_LE(max_relative_error(a.gradient, b.gradient), 1e-10);
}

TEST(BendingDegenerate, ZeroLengthSegmentIsFiniteAndZero) {
  const BendingParams p = sweater(true);
  Vec<11> q;
  q << 0, 0, 0, 0, 0, 0, 0, 1e-3, 0, 0, 2e-3;  // x_b == x_a
  const LocalEnergy<11> E = bending(q, p, Need::Hessian);
  EXPECT_TRUE(all_finite(E));
  EXPECT_EQ(E.value, 0.0);
  EXPECT_EQ(E.gradient.norm(), 0.0);
  EXPECT_EQ(E.hessian.norm(), 0.0);
}

TEST(BendingDegenerate, NonPositiveMaterialLengthIsInfiniteValueFiniteDerivatives) {
  const BendingParams p = sweater(true);
  for (double du : {0.0, -1e-3}) {
    Vec<11> q = make_stencil(1e-3, 1e-3, 1.0, 1.0, Mat3::Identity(), Vec3::Zero(), 0.5);
    q[kSc] = q[kSa] + du;
    const LocalEnergy<11> E = bending(q, p, Need::Hessian);
    EXPECT_EQ(E.value, std::numeric_limits<double>::infinity());
    EXPECT_TRUE(E.gradient.allFinite());
    EXPECT_TRUE(E.hessian.allFinite());
  }
}

// MODEL.md §3: k_b θ²/Δu = ½ EI κ² ds with κ = θ/(Δu/2) and ds = Δu/2. For
// three points on a circle of radius R spaced by arc angle φ, θ = φ and the
// arc length a→c is 2Rφ; with Δu equal to it, κ = 1/R exactly.
TEST(BendingPhysics, CircularArcMatchesContinuum) {
  const BendingParams p = sweater(false);
  for (double R : {2e-3, 5e-3, 1e-1}) {
    for (double phi : {0.05, 0.3, 1.0}) {
      const Vec3 xa(R * std::sin(-phi), R * std::cos(-phi), 0), xb(0, R, 0),
          xc(R * std::sin(phi), R * std::cos(phi), 0);
      Vec<11> q;
      const double du = 2 * R * phi;
      q << xa, 0.0, xb, xc, du;
      EXPECT_NEAR(measured_angle(q), phi, 1e-14);
      const double kappa = 1 / R, ds = du / 2;
      const double continuum = 0.5 * p.k_b * kappa * kappa * ds;
      EXPECT_LE(std::abs(bending(q, p, Need::Value).value - continuum) / continuum, 1e-12);
    }
  }
}

TEST(BendingPhysics, RigidMotionInvariance) {
  std::mt19937_64 rng(23);
  const Uniform angle{0.05, 3.0}, pos{-0.05, 0.05};
  const BendingParams p = sweater(true);
  for (int n = 0; n < 20; ++n) {
    const double theta = angle(rng);
    const Mat3 R = random_rotation(rng);
    const Vec3 x0 = random_vec(rng, pos);
    const Vec<11> q = make_stencil(1e-3, 1.4e-3, theta, 1.0, R, x0, 0.1);
    const Mat3 Q = random_rotation(rng);
    const Vec3 shift = random_vec(rng, pos);
    Vec<11> qm = q;
    for (int i : {kXa, kXb, kXc}) qm.segment<3>(i) = Q * q.segment<3>(i) + shift;
    const LocalEnergy<11> E = bending(q, p, Need::Gradient), Em = bending(qm, p, Need::Gradient);
    EXPECT_LE(std::abs(Em.value - E.value) / E.value, 1e-12);
    // Forces rotate with the yarn.
    Vec<11> g_rot = E.gradient;
    for (int i : {kXa, kXb, kXc}) g_rot.segment<3>(i) = Q * E.gradient.segment<3>(i);
    EXPECT_LE(max_relative_error(Em.gradient, g_rot), 1e-9);
  }
}

// Translation and rotation invariance make the bending forces free of net
// force and net torque, and translations a null space of the Hessian.
TEST(BendingPhysics, ForceAndTorqueFree) {
  std::mt19937_64 rng(29);
  const Uniform angle{0.05, 3.0}, pos{-0.05, 0.05};
  const BendingParams p = sweater(true);
  for (int n = 0; n < 20; ++n) {
    const double theta = angle(rng);
    const Mat3 R = random_rotation(rng);
    const Vec3 x0 = random_vec(rng, pos);
    const Vec<11> q = make_stencil(1e-3, 0.8e-3, theta, 1.0, R, x0, 0.0);
    const LocalEnergy<11> E = bending(q, p, Need::Hessian);
    const Vec3 ga = E.gradient.segment<3>(kXa), gb = E.gradient.segment<3>(kXb),
               gc = E.gradient.segment<3>(kXc);
    const double scale = ga.norm() + gb.norm() + gc.norm();
    EXPECT_LE((ga + gb + gc).norm(), 1e-12 * scale);
    const Vec3 xa = q.segment<3>(kXa), xb = q.segment<3>(kXb), xc = q.segment<3>(kXc);
    const Vec3 torque = xa.cross(ga) + xb.cross(gb) + xc.cross(gc);
    EXPECT_LE(torque.norm(), 1e-12 * scale * (xa.norm() + xb.norm() + xc.norm()));
    for (int k = 0; k < 3; ++k) {
      Vec<11> v = Vec<11>::Zero();
      v[kXa + k] = v[kXb + k] = v[kXc + k] = 1;
      EXPECT_LE((E.hessian * v).norm(), 1e-12 * E.hessian.norm());
    }
  }
}

TEST(BendingPhysics, JammingRaisesEnergyOnlyAboveJammingAngle) {
  const BendingParams on = sweater(true), off = sweater(false);
  std::mt19937_64 rng(31);
  for (double theta : {0.0, 0.4, 1.2, kPi / 2 - 1e-6, kPi / 2 + 1e-3, 2.0, 3.0}) {
    const Vec<11> q = make_stencil(1e-3, 1e-3, theta, 1.0, random_rotation(rng),
                                   Vec3::Zero(), 0.0);
    const double t = measured_angle(q), du = q[kSc] - q[kSa];
    const double v_on = bending(q, on, Need::Value).value;
    const double v_off = bending(q, off, Need::Value).value;
    // The absolute term admits an angle round-off of ~1e-14 rad at θ = 0.
    EXPECT_LE(std::abs(v_off - on.k_b * t * t / du), 1e-14 * v_off + 1e-28 * on.k_b / du);
    if (t <= on.theta_jam) {
      EXPECT_EQ(v_on, v_off) << "θ=" << theta;
    } else {
      const double dt = t - on.theta_jam;
      const double extra = on.k_b * (on.jam_factor - 1) * dt * dt / du;
      EXPECT_GT(v_on, v_off);
      EXPECT_LE(std::abs((v_on - v_off) - extra), 1e-12 * v_on) << "θ=" << theta;
    }
  }
}

TEST(BendingApi, NeedLevelsAgreeAndHessianIsSymmetric) {
  const BendingParams p = sweater(true);
  std::mt19937_64 rng(37);
  const Vec<11> q = make_stencil(1e-3, 1.2e-3, 2.2, 1.1, random_rotation(rng),
                                 Vec3(0.01, 0, 0), 0.4);
  const LocalEnergy<11> v = bending(q, p, Need::Value), g = bending(q, p, Need::Gradient),
                        h = bending(q, p, Need::Hessian);
  EXPECT_EQ(v.value, h.value);
  EXPECT_EQ(g.value, h.value);
  EXPECT_EQ((g.gradient - h.gradient).norm(), 0.0);
  EXPECT_EQ((h.hessian - h.hessian.transpose()).norm(), 0.0);
}

}  // namespace
}  // namespace knitcal::energies
