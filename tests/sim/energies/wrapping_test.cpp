// Stitch wrapping: derivatives against finite differences, the signed angle
// against the paper's unsigned one, hard spots (ψ near 0 and ±π, degenerate
// triangles, short axis) and rigid-motion invariance.
#include "sim/energies/wrapping.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <iostream>
#include <numbers>
#include <random>

#include <Eigen/Geometry>

#include "tests/support/finite_difference.hpp"

namespace knitcal::energies {
namespace {

using knitcal::testing::all_finite;
using knitcal::testing::EnergyFn;
using knitcal::testing::fd_gradient_richardson;
using knitcal::testing::fd_hessian_richardson;
using knitcal::testing::max_relative_error;

constexpr double kPi = std::numbers::pi;
constexpr double kTol = 1e-6;  // MODEL.md §3

// Sweater-like parameters (MODEL.md §3 presets): k_w = 1e-2 N, L_c ~ 1.5 mm.
WrappingParams params(double rest_angle, double threshold = 1e-2) {
  WrappingParams p;
  p.k_w = 1e-2;
  p.rest_length = 1.5e-3;
  p.rest_angle = rest_angle;
  p.degenerate_threshold = threshold;
  return p;
}

Vec<12> stencil(const Vec3& x0, const Vec3& x1, const Vec3& x4, const Vec3& x3) {
  Vec<12> q;
  q << x0, x1, x4, x3;
  return q;
}

double angle_of(const Vec<12>& q) {
  return wrapping_angle(q.segment<3>(0), q.segment<3>(3), q.segment<3>(6), q.segment<3>(9));
}

// The paper's unsigned angle(v_a, v_b), v_a = (x1−x0)×(x4−x0), v_b = (x3−x0)×(x1−x0),
// in atan2 form so that it is accurate near 0 and π.
double paper_angle(const Vec<12>& q) {
  const Vec3 x0 = q.segment<3>(0), x1 = q.segment<3>(3), x4 = q.segment<3>(6), x3 = q.segment<3>(9);
  const Vec3 va = (x1 - x0).cross(x4 - x0), vb = (x3 - x0).cross(x1 - x0);
  return std::atan2(va.cross(vb).norm(), va.dot(vb));
}

// sin²∠(E,a)·sin²∠(E,c), the quantity the degenerate-triangle ramp acts on.
double degeneracy(const Vec<12>& q) {
  const Vec3 E = q.segment<3>(3) - q.segment<3>(0), a = q.segment<3>(6) - q.segment<3>(0),
             c = q.segment<3>(3) - q.segment<3>(9);
  return E.cross(a).squaredNorm() * E.cross(c).squaredNorm() /
         (E.squaredNorm() * E.squaredNorm() * a.squaredNorm() * c.squaredNorm());
}

// Smallest length that ψ varies on: the axis length and the arms' distances
// from the axis. FD steps are taken relative to it.
double length_scale(const Vec<12>& q) {
  const Vec3 E = q.segment<3>(3) - q.segment<3>(0), a = q.segment<3>(6) - q.segment<3>(0),
             c = q.segment<3>(3) - q.segment<3>(9);
  const Vec3 e = E.normalized();
  return std::min({E.norm(), e.cross(a).norm(), e.cross(c).norm()});
}

struct FdErrors {
  double gradient = 0, hessian = 0;
};

FdErrors fd_errors(const Vec<12>& q, const WrappingParams& p, double h) {
  const EnergyFn<12> f = [&p](const Vec<12>& x, Need need) { return wrapping(x, p, need); };
  const LocalEnergy<12> e = wrapping(q, p, Need::Hessian);
  EXPECT_TRUE(all_finite(e));
  FdErrors err;
  err.gradient = max_relative_error(e.gradient, fd_gradient_richardson<12>(f, q, h));
  err.hessian = max_relative_error(e.hessian, fd_hessian_richardson<12>(f, q, h));
  EXPECT_LE(max_relative_error(e.hessian, Mat<12>(e.hessian.transpose())), 1e-12);
  return err;
}

// Worst errors over the whole run, printed at the end for the record.
FdErrors worst;
void record(const FdErrors& e) {
  worst.gradient = std::max(worst.gradient, e.gradient);
  worst.hessian = std::max(worst.hessian, e.hessian);
}
void expect_fd_agreement(const Vec<12>& q, const WrappingParams& p, double h, const char* what) {
  const FdErrors e = fd_errors(q, p, h);
  record(e);
  EXPECT_LE(e.gradient, kTol) << what;
  EXPECT_LE(e.hessian, kTol) << what;
}

// Unit vector at angle φ in the plane normal to the x axis.
Vec3 around_x(double phi) { return Vec3(0, std::cos(phi), std::sin(phi)); }

// A stitch with axis E = length·x̂ whose arms make angles alpha_a, alpha_c with
// the axis and whose wrapping angle is psi (a⊥ along ŷ, c⊥ at psi from it).
// x0 sits at the origin so that short or nearly parallel features are not
// lost to round-off in the coordinates.
Vec<12> stitch_at(double psi, double alpha_a, double alpha_c, double axis = 1.2e-3,
                  double arm_a = 1.0e-3, double arm_c = 0.9e-3) {
  const Vec3 x0 = Vec3::Zero(), x1(axis, 0, 0);
  const Vec3 a = arm_a * (std::cos(alpha_a) * Vec3::UnitX() + std::sin(alpha_a) * around_x(0));
  const Vec3 c = arm_c * (std::cos(alpha_c) * Vec3::UnitX() + std::sin(alpha_c) * around_x(psi));
  return stencil(x0, x1, x0 + a, x1 - c);
}

Mat3 random_rotation(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0, 1);
  Eigen::Quaterniond r(n(rng), n(rng), n(rng), n(rng));
  return r.normalized().toRotationMatrix();
}

Vec<12> rigid(const Vec<12>& q, const Mat3& R, const Vec3& t) {
  Vec<12> out;
  for (int i = 0; i < 4; ++i) out.segment<3>(3 * i) = R * q.segment<3>(3 * i) + t;
  return out;
}

Vec3 random_vector(std::mt19937_64& rng, double lo, double hi) {
  std::normal_distribution<double> n(0, 1);
  std::uniform_real_distribution<double> len(lo, hi);
  return Vec3(n(rng), n(rng), n(rng)).normalized() * len(rng);
}

// A generic stitch at mm scale around a random point in a 1 cm box, kept away
// from degenerate triangles and from the branch cut at ±π.
Vec<12> random_stitch(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> box(-5e-3, 5e-3);
  for (;;) {
    const Vec3 x0(box(rng), box(rng), box(rng));
    const Vec3 E = random_vector(rng, 0.5e-3, 1.5e-3), a = random_vector(rng, 0.5e-3, 1.5e-3),
               c = random_vector(rng, 0.5e-3, 1.5e-3);
    const Vec<12> q = stencil(x0, x0 + E, x0 + a, x0 + E - c);
    if (degeneracy(q) > 0.05 && std::abs(angle_of(q)) < kPi - 0.05) return q;
  }
}

TEST(Wrapping, RandomConfigurationsMatchFiniteDifferences) {
  std::mt19937_64 rng(20240611);
  for (int i = 0; i < 24; ++i) {
    const Vec<12> q = random_stitch(rng);
    const double rest = (i % 2 == 0) ? kPi / 2 : -kPi / 2;
    const double h = 1e-4 * length_scale(q);
    // Default threshold (ramp off here), and threshold 1 so that the ramp
    // (q < 1 always) is active on every generic configuration.
    expect_fd_agreement(q, params(rest), h, "default threshold");
    expect_fd_agreement(q, params(rest, 1.0), h, "ramp active");
  }
}

TEST(Wrapping, OnlyRequestedDerivativesAndConsistentAcrossNeeds) {
  std::mt19937_64 rng(7);
  const Vec<12> q = random_stitch(rng);
  const WrappingParams p = params(kPi / 2, 1.0);
  const LocalEnergy<12> v = wrapping(q, p, Need::Value);
  const LocalEnergy<12> g = wrapping(q, p, Need::Gradient);
  const LocalEnergy<12> h = wrapping(q, p, Need::Hessian);
  EXPECT_EQ(v.value, h.value);
  EXPECT_EQ(g.value, h.value);
  EXPECT_TRUE(v.gradient.isZero(0));
  EXPECT_EQ(g.gradient, h.gradient);
  EXPECT_TRUE(g.hessian.isZero(0));
  EXPECT_GT(h.value, 0);
}

TEST(Wrapping, SignedAngleMatchesPaperMagnitude) {
  std::mt19937_64 rng(11);
  for (int i = 0; i < 50; ++i) {
    const Vec<12> q = random_stitch(rng);
    EXPECT_NEAR(std::abs(angle_of(q)), paper_angle(q), 1e-12);
  }
}

TEST(Wrapping, PerpendicularAndOppositeArms) {
  // a⊥ along ŷ, c⊥ along ẑ: counter-clockwise a quarter turn about e = x̂.
  EXPECT_NEAR(angle_of(stitch_at(kPi / 2, kPi / 2, kPi / 2)), kPi / 2, 1e-15);
  EXPECT_NEAR(angle_of(stitch_at(-kPi / 2, kPi / 2, kPi / 2)), -kPi / 2, 1e-15);
  // Tilted arms: only the components normal to the axis count.
  EXPECT_NEAR(angle_of(stitch_at(kPi / 2, 0.7, 2.1)), kPi / 2, 1e-14);

  // Opposite arms: x3 − x1 = −(x4 − x0), so c = x1 − x3 is parallel to a: ψ = 0.
  const Vec3 x0 = Vec3::Zero(), x1(1e-3, 0, 0), arm(0.3e-3, 1e-3, 0.2e-3);
  EXPECT_NEAR(wrapping_angle(x0, x1, x0 + arm, x1 - arm), 0.0, 1e-15);
  // Same side (x3 − x1 = x4 − x0): ψ = π. Where y comes out exactly zero (of
  // either sign) the result is +π, not −π (ψ ∈ (−π, π]); otherwise round-off
  // picks the side.
  const Vec3 planar_arm(0.3e-3, 1e-3, 0);
  EXPECT_EQ(wrapping_angle(x0, x1, x0 + planar_arm, x1 + planar_arm), kPi);
  EXPECT_EQ(wrapping_angle(x0, x1, x0 - planar_arm, x1 - planar_arm), kPi);
  // Negative zeros in the input make y = −0 here, which a bare atan2 maps to −π.
  const Vec3 x0_neg_zero(0, 0, -0.0), x1_neg_zero(1e-3, 0, -0.0);
  EXPECT_EQ(wrapping_angle(x0_neg_zero, x1_neg_zero, x0_neg_zero + planar_arm,
                           x1_neg_zero + planar_arm),
            kPi);
  const Vec<12> neg_zero = stencil(x0_neg_zero, x1_neg_zero, x0_neg_zero + planar_arm,
                                   x1_neg_zero + planar_arm);
  EXPECT_EQ(wrapping(neg_zero, params(kPi / 2), Need::Value).value,
            0.5 * 1e-2 * 1.5e-3 * std::pow(kPi / 2, 2));  // ψ − ψ0 = π/2, not −3π/2
  EXPECT_NEAR(std::abs(wrapping_angle(x0, x1, x0 + arm, x1 + arm)), kPi, 1e-15);

  // With ψ = ψ0 the energy and its gradient vanish.
  const LocalEnergy<12> e = wrapping(stitch_at(kPi / 2, 1.0, 2.0), params(kPi / 2), Need::Gradient);
  EXPECT_NEAR(e.value, 0, 1e-25);
  EXPECT_LT(e.gradient.norm(), 1e-14);
}

TEST(Wrapping, MirrorFlipsSignAndPurlMirrorsKnit) {
  std::mt19937_64 rng(13);
  const Mat3 mirror = Eigen::Vector3d(1, 1, -1).asDiagonal();
  for (int i = 0; i < 20; ++i) {
    const Vec<12> q = random_stitch(rng);
    const Vec<12> qm = rigid(q, mirror, Vec3::Zero());
    EXPECT_NEAR(angle_of(qm), -angle_of(q), 1e-13);
    for (double threshold : {1e-2, 1.0}) {
      const LocalEnergy<12> knit = wrapping(q, params(kPi / 2, threshold), Need::Hessian);
      const LocalEnergy<12> purl = wrapping(qm, params(-kPi / 2, threshold), Need::Hessian);
      EXPECT_NEAR(purl.value, knit.value, 1e-12 * knit.value);
      Mat<12> P = Mat<12>::Zero();  // the mirror on all four positions
      for (int b = 0; b < 4; ++b) P.block<3, 3>(3 * b, 3 * b) = mirror;
      EXPECT_LE(max_relative_error(purl.gradient, Vec<12>(P * knit.gradient)), 1e-10);
      EXPECT_LE(max_relative_error(purl.hessian, Mat<12>(P * knit.hessian * P)), 1e-10);
    }
  }
}

TEST(Wrapping, NearZeroAngle) {
  for (double psi : {1e-4, 1e-8, 0.0, -1e-8, -1e-4}) {
    const Vec<12> q = stitch_at(psi, 1.1, 1.9);
    EXPECT_NEAR(angle_of(q), psi, 1e-15);
    for (double rest : {kPi / 2, -kPi / 2}) {
      expect_fd_agreement(rigid(q, Eigen::AngleAxisd(0.4, Vec3(1, 2, 3).normalized()).matrix(), Vec3::Zero()),
                          params(rest), 1e-4 * length_scale(q), "psi near 0");
    }
  }
}

// ψ passes its branch cut at ±π; with ψ − ψ0 wrapped the energy is
// continuous there (documented in wrapping.hpp) and smooth on either side.
TEST(Wrapping, NearBranchCut) {
  const double delta = 1e-4;
  for (double psi : {kPi - delta, -kPi + delta}) {
    const Vec<12> q = stitch_at(psi, 1.1, 1.9);
    EXPECT_NEAR(angle_of(q), psi, 1e-13);
    for (double rest : {kPi / 2, -kPi / 2, 0.0}) {
      // A step well below δ·(arm distance), so that no stencil crosses the cut.
      expect_fd_agreement(q, params(rest), 0.1 * delta * length_scale(q), "psi near pi");
    }
  }
  // No jump at the cut: both sides give ½ k_w L_c (π/2)² for ψ0 = π/2.
  const WrappingParams knit = params(kPi / 2);
  const double kL = knit.k_w * knit.rest_length;
  const double below = wrapping(stitch_at(kPi - 1e-9, 1.1, 1.9), knit, Need::Value).value;
  const double above = wrapping(stitch_at(-kPi + 1e-9, 1.1, 1.9), knit, Need::Value).value;
  EXPECT_NEAR(below, 0.5 * kL * std::pow(kPi / 2, 2), 1e-12);
  EXPECT_NEAR(above, 0.5 * kL * std::pow(kPi / 2, 2), 1e-12);
  const WrappingParams flat = params(0.0);
  EXPECT_NEAR(wrapping(stitch_at(kPi - 1e-9, 1.1, 1.9), flat, Need::Value).value,
              wrapping(stitch_at(-kPi + 1e-9, 1.1, 1.9), flat, Need::Value).value, 1e-20);
}

TEST(Wrapping, NearlyDegenerateTriangle) {
  const Mat3 R = Eigen::AngleAxisd(0.3, Vec3(0, 1, 1).normalized()).matrix();
  for (double alpha : {1e-3, 1e-6}) {
    for (bool both : {false, true}) {
      // One arm (or both) at alpha from the axis.
      const Vec<12> q = stitch_at(1.0, alpha, both ? alpha : 1.9);
      const double qd = degeneracy(q);
      // Step relative to the arm's distance from the axis (alpha·|a|), small
      // enough that a stencil near the ramp's edge (τ = 1 ± 1e-2) stays on its
      // side: q changes by a relative 8h/ℓ at most.
      const double h = 1e-4 * length_scale(q);
      // Default threshold (deep in the ramp), τ = ½, just inside and just
      // outside the ramp's edge, and well outside it (w = 1).
      for (double threshold : {1e-2, 2 * qd, qd / 0.99, qd / 1.01, 0.5 * qd}) {
        for (double rest : {kPi / 2, -kPi / 2}) {
          SCOPED_TRACE(::testing::Message() << "alpha " << alpha << (both ? " (both arms)" : "")
                                            << ", threshold " << threshold << ", rest " << rest);
          const WrappingParams p = params(rest, threshold);
          expect_fd_agreement(q, p, h, "nearly degenerate");
          // In a generic orientation, round-off in the coordinates (~1e-19 m)
          // is amplified by |x|/(alpha·|a|) and FD reaches 1e-6 only in the
          // milder case; that one exercises the entries that vanish above.
          if (alpha >= 1e-3 && !both) expect_fd_agreement(rigid(q, R, Vec3::Zero()), p, h, "rotated");
          const LocalEnergy<12> e = wrapping(q, p, Need::Hessian);
          EXPECT_TRUE(all_finite(e));
          if (threshold < qd) {
            EXPECT_NEAR(e.value, 0.5 * p.k_w * p.rest_length * std::pow(1.0 - rest, 2), 1e-12);
          }
        }
      }
    }
  }
}

// At the ramp's edge τ = 1 the energy is C² (w' = w'' = 0 there; w''' jumps):
// value, gradient and Hessian are continuous, and the gradient matches FD (a
// jump in the third derivative cancels in central differences of the value;
// those of the gradient would converge only at first order, so continuity of
// the Hessian stands in for them here).
TEST(Wrapping, RampEdgeIsTwiceDifferentiable) {
  for (double alpha : {1e-3, 1e-6}) {
    const Vec<12> q = stitch_at(1.0, alpha, 1.9);
    const double qd = degeneracy(q);
    for (double rest : {kPi / 2, -kPi / 2}) {
      const LocalEnergy<12> inside = wrapping(q, params(rest, qd * (1 + 1e-9)), Need::Hessian);
      const LocalEnergy<12> outside = wrapping(q, params(rest, qd * (1 - 1e-9)), Need::Hessian);
      EXPECT_NEAR(inside.value, outside.value, 1e-12 * outside.value);
      EXPECT_LE(max_relative_error(inside.gradient, outside.gradient), 1e-12);
      // Inside, w'' = O(1 − τ) = O(1e-9); compared as matrices, not entrywise.
      EXPECT_LE((inside.hessian - outside.hessian).norm(), 1e-6 * outside.hessian.norm());
      const WrappingParams p = params(rest, qd);
      const EnergyFn<12> f = [&p](const Vec<12>& x, Need need) { return wrapping(x, p, need); };
      const LocalEnergy<12> edge = wrapping(q, p, Need::Hessian);
      EXPECT_TRUE(all_finite(edge));
      const double err = max_relative_error(
          edge.gradient, fd_gradient_richardson<12>(f, q, 1e-4 * length_scale(q)));
      worst.gradient = std::max(worst.gradient, err);
      EXPECT_LE(err, kTol);
    }
  }
}

TEST(Wrapping, ExactlyDegenerateIsFiniteAndZero) {
  const Vec3 x0 = Vec3::Zero(), x1(1e-3, 0, 0), arm(0.2e-3, 0.9e-3, 0.1e-3);
  const Vec<12> cases[] = {
      stencil(x0, x1, x0 + 0.5 * x1, x1 - arm),             // a ∥ E
      stencil(x0, x1, x0 + arm, x1 + 0.7 * x1),             // c ∥ E
      stencil(x0, x1, x0 - 0.5 * x1, x1 + 0.7 * x1),        // both
      stencil(x0, x0, x0 + arm, x0 - arm),                  // E = 0
      stencil(x0, x1, x0, x1 - arm),                        // a = 0
      stencil(x0, x1, x0 + arm, x1),                        // c = 0
      stencil(x0, x0, x0, x0),                              // everything coincides
  };
  for (const Vec<12>& q : cases) {
    EXPECT_EQ(angle_of(q), 0.0);
    for (double threshold : {1e-2, 0.0}) {
      const LocalEnergy<12> e = wrapping(q, params(kPi / 2, threshold), Need::Hessian);
      EXPECT_TRUE(all_finite(e));
      EXPECT_EQ(e.value, 0.0);
      EXPECT_TRUE(e.gradient.isZero(0));
      EXPECT_TRUE(e.hessian.isZero(0));
    }
  }
  // An arm 1e-30 m off the axis: the angle is defined, the ramp (w ~ q³ ~ 1e-160)
  // is below its cut-off and the term is exactly zero; without a ramp the
  // derivatives are huge (~1/distance²) but finite.
  const Vec<12> q = stencil(x0, x1, x0 + 0.5 * x1 + Vec3(0, 1e-30, 0), x1 - arm);
  EXPECT_NE(angle_of(q), 0.0);
  const LocalEnergy<12> guarded = wrapping(q, params(kPi / 2), Need::Hessian);
  EXPECT_EQ(guarded.value, 0.0);
  EXPECT_TRUE(guarded.gradient.isZero(0));
  EXPECT_TRUE(guarded.hessian.isZero(0));
  EXPECT_TRUE(all_finite(wrapping(q, params(kPi / 2, 0.0), Need::Hessian)));
}

// degenerate_floor_fraction: V = floor + w·(f − floor). Inside the ramp the
// derivatives still match finite differences (where w is not tiny: finite
// differences of a value of size `floor` resolve w·(f − floor) only to
// ε·floor/(w·|f − floor|), so τ = ½ and ¾ are checked, not τ → 0); at an exactly degenerate
// triangle the value is the floor with zero derivatives; with the floor at
// the maximum, the ramp pushes an arm away from the axis (the energy falls as
// q grows) whatever the angle, where the fading default pulls it in.
TEST(Wrapping, DegenerateFloorMatchesFiniteDifferencesAndRepelsFromTheAxis) {
  for (double alpha : {1e-1, 1e-2, 1e-3}) {
    const Vec<12> q = stitch_at(1.0, alpha, 1.9);
    const double qd = degeneracy(q);
    const double h = 1e-4 * length_scale(q);
    for (double fraction : {0.5, 1.0}) {
      for (double threshold : {2 * qd, qd / 0.75}) {
        for (double rest : {kPi / 2, -kPi / 2}) {
          SCOPED_TRACE(::testing::Message() << "alpha " << alpha << ", floor " << fraction << ", threshold "
                                            << threshold << ", rest " << rest);
          WrappingParams p = params(rest, threshold);
          p.degenerate_floor_fraction = fraction;
          expect_fd_agreement(q, p, h, "floored ramp");
        }
      }
    }
  }
  const Vec3 x0 = Vec3::Zero(), x1(1e-3, 0, 0), arm(0.2e-3, 0.9e-3, 0.1e-3);
  WrappingParams p = params(kPi / 2);
  p.degenerate_floor_fraction = 1.0;
  const double top = 0.5 * p.k_w * p.rest_length * kPi * kPi;
  const LocalEnergy<12> e = wrapping(stencil(x0, x1, x0 + 0.5 * x1, x1 - arm), p, Need::Hessian);  // a ∥ E
  EXPECT_DOUBLE_EQ(e.value, top);
  EXPECT_TRUE(e.gradient.isZero(0));
  EXPECT_TRUE(e.hessian.isZero(0));
  // An arm at a small angle from the axis, rotated about it through a full
  // turn: with the floor at the maximum the energy only falls as the arm
  // leaves the axis (d/dα V ≤ 0); without a floor it rises at some angles.
  int falls_floor = 0, falls_fade = 0, n = 0;
  for (int k = 0; k < 16; ++k) {
    const double phi = 2 * kPi * k / 16;
    auto at = [&](double a, double fraction) {
      const Vec3 dir(std::cos(a), std::sin(a) * std::cos(phi), std::sin(a) * std::sin(phi));
      WrappingParams pp = params(kPi / 2);
      pp.degenerate_floor_fraction = fraction;
      return wrapping(stencil(x0, x1, x0 + 0.6e-3 * dir, x1 - arm), pp, Need::Value).value;
    };
    const double a = 0.05;  // inside the ramp: q ≈ sin²(0.05)·sin²∠(E, c) < 1e-2
    ++n;
    if (at(a * 1.01, 1.0) < at(a, 1.0)) ++falls_floor;
    if (at(a * 1.01, 0.0) < at(a, 0.0)) ++falls_fade;
  }
  std::printf("[measured] leaving the axis lowers the energy at %d of %d arm directions with the floor at the "
              "maximum, %d without a floor\n", falls_floor, n, falls_fade);
  EXPECT_EQ(falls_floor, n);
  EXPECT_EQ(falls_fade, 0);
}

TEST(Wrapping, VeryShortAxis) {
  const Mat3 R = Eigen::AngleAxisd(1.1, Vec3(3, -1, 2).normalized()).matrix();
  // ψ away from ±π/2: at ψ = ψ0 the gradient vanishes and a relative FD
  // comparison says nothing.
  for (double psi : {1.2, 0.5, -2.0}) {
    const Vec<12> q = stitch_at(psi, 1.2, 1.8, 1e-7);
    EXPECT_NEAR(angle_of(q), psi, 1e-13);
    for (double rest : {kPi / 2, -kPi / 2}) {
      const WrappingParams p = params(rest);
      expect_fd_agreement(q, p, 1e-3 * length_scale(q), "short axis");
      expect_fd_agreement(rigid(q, R, Vec3::Zero()), p, 1e-3 * length_scale(q), "short axis rotated");
      expect_fd_agreement(q, params(rest, 1.0), 1e-3 * length_scale(q), "short axis, ramp");
    }
  }
}

TEST(Wrapping, RigidMotionInvariance) {
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> shift(-1e-2, 1e-2);
  for (int i = 0; i < 20; ++i) {
    const Vec<12> q = random_stitch(rng);
    const Vec<12> moved = rigid(q, random_rotation(rng), Vec3(shift(rng), shift(rng), shift(rng)));
    EXPECT_NEAR(angle_of(moved), angle_of(q), 1e-12 * std::abs(angle_of(q)));
    for (double threshold : {1e-2, 1.0}) {
      // Rest angle on the far side so that V is not near its (relative-error-
      // amplifying) zero.
      const WrappingParams p = params(angle_of(q) > 0 ? -kPi / 2 : kPi / 2, threshold);
      const double v = wrapping(q, p, Need::Value).value;
      EXPECT_NEAR(wrapping(moved, p, Need::Value).value, v, 1e-12 * v);
    }
  }
}

TEST(Wrapping, ForcesBalanceAndTorqueVanishes) {
  std::mt19937_64 rng(19);
  for (int i = 0; i < 20; ++i) {
    const Vec<12> q = random_stitch(rng);
    for (double threshold : {1e-2, 1.0}) {
      const LocalEnergy<12> e = wrapping(q, params(kPi / 2, threshold), Need::Hessian);
      Vec3 force = Vec3::Zero(), torque = Vec3::Zero();
      double force_scale = 0, torque_scale = 0;
      for (int b = 0; b < 4; ++b) {
        const Vec3 x = q.segment<3>(3 * b), g = e.gradient.segment<3>(3 * b);
        force += g;
        torque += x.cross(g);
        force_scale += g.norm();
        torque_scale += x.norm() * g.norm();
      }
      EXPECT_LE(force.norm(), 1e-14 * force_scale);
      EXPECT_LE(torque.norm(), 1e-12 * torque_scale);
      // Translation invariance of the Hessian: each block row sums to zero.
      for (int b = 0; b < 4; ++b) {
        Mat3 row = Mat3::Zero();
        for (int k = 0; k < 4; ++k) row += e.hessian.block<3, 3>(3 * b, 3 * k);
        EXPECT_LE(row.norm(), 1e-12 * e.hessian.norm());
      }
    }
  }
}

// Last in this file: prints the worst FD errors seen by the tests above.
TEST(Wrapping, ZReportWorstFiniteDifferenceErrors) {
  std::cout << "worst relative error: gradient " << worst.gradient << ", Hessian " << worst.hessian
            << "\n";
}

}  // namespace
}  // namespace knitcal::energies

namespace knitcal::energies {
namespace {
// The energy is continuous across ψ = ±π (ψ − ψ0 is wrapped), for knit and purl.
TEST(Wrapping, ContinuousAcrossPlusMinusPi) {
  const Vec3 x0(0, 0, 0), x1(1e-3, 0, 0);
  for (double rest : {std::numbers::pi / 2, -std::numbers::pi / 2}) {
    WrappingParams p;
    p.k_w = 1e-2;
    p.rest_length = 1.5e-3;
    p.rest_angle = rest;
    double values[2];
    int k = 0;
    for (double psi : {std::numbers::pi - 1e-7, -std::numbers::pi + 1e-7}) {
      // Arm a along +y; arm c' = x1 − x3 rotated by psi about +x.
      const Vec3 a(0, 1e-3, 0), cprime(0, 1e-3 * std::cos(psi), 1e-3 * std::sin(psi));
      Vec<12> q;
      q << x0, x1, x0 + a, x1 - cprime;
      values[k++] = wrapping(q, p, Need::Value).value;
    }
    EXPECT_NEAR(values[0], values[1], 1e-6 * values[0]) << rest;
  }
}
}  // namespace
}  // namespace knitcal::energies
