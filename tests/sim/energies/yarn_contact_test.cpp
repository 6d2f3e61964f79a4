// Yarn–yarn contact between two segments: derivatives against Richardson
// central differences in the three regimes of the closest-point problem
// (both parameters interior, one clamped, both clamped), the distance against
// a brute-force search, C¹ at d = D, symmetry, force balance, and the
// degenerate cases (parallel, zero-length, intersecting segments).
#include "sim/energies/yarn_contact.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <new>
#include <random>
#include <vector>

#include "tests/support/count_allocations.hpp"
#include "tests/support/finite_difference.hpp"
#include "tests/support/random.hpp"


namespace {

using knitcal::LocalEnergy;
using knitcal::Mat;
using knitcal::Need;
using knitcal::Vec;
using knitcal::Vec3;
using knitcal::energies::yarn_contact;
using knitcal::energies::YarnContactParams;
using knitcal::testing::Rng;
using knitcal::testing::pow2_step;
using knitcal::testing::all_finite;
using knitcal::testing::EnergyFn;
using knitcal::testing::max_relative_error;

constexpr double kK = 10.0;    // k, N
constexpr double kD = 1.5e-3;  // D = 2R, sweater preset, m
constexpr double kGradTol = 1e-6;
constexpr double kHessTol = 1e-5;
const YarnContactParams kParams{kK, kD};
const EnergyFn<12> kContact = [](const Vec<12>& q, Need need) { return yarn_contact(q, kParams, need); };

Vec<12> pack(const Vec3& a0, const Vec3& a1, const Vec3& b0, const Vec3& b1) {
  Vec<12> q;
  q << a0, a1, b0, b1;
  return q;
}
Vec3 pt(const Vec<12>& q, int i) { return q.segment<3>(3 * i); }

// Reorders the four points: perm[i] is the old index of new point i.
Vec<12> permuted(const Vec<12>& q, const int (&perm)[4]) {
  return pack(pt(q, perm[0]), pt(q, perm[1]), pt(q, perm[2]), pt(q, perm[3]));
}
template <class M>
M permuted_matrix(const M& H, const int (&perm)[4]) {
  M out;
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) out.template block<3, 3>(3 * i, 3 * j) = H.template block<3, 3>(3 * perm[i], 3 * perm[j]);
  return out;
}
Vec<12> permuted_vector(const Vec<12>& g, const int (&perm)[4]) { return permuted(g, perm); }

enum class Regime { Interior, OneClamped, BothClamped };
const char* name(Regime r) {
  switch (r) {
    case Regime::Interior: return "both interior";
    case Regime::OneClamped: return "one clamped";
    case Regime::BothClamped: return "both clamped";
  }
  return "?";
}

// A pair of segments whose closest points pa (on A) and pb (on B) are known by
// construction at distance d, in the given regime: interior parameters lie in
// [0.1, 0.9], and a clamped one has its KKT multiplier 2 d (u·n) ≥ 0.6 d |u|,
// far from zero on the scale of the FD steps. Lengths 1–2 mm. A random
// reversal of either segment and swap of A and B put the clamped end anywhere.
struct Config {
  Vec<12> q;
  Vec3 pa, pb;
};
Config make_config(Rng& rng, Regime regime, double d) {
  const double La = rng.uniform(1e-3, 2e-3), Lb = rng.uniform(1e-3, 2e-3);
  const Vec3 P = rng.point(5e-3);  // closest point on B
  Vec3 a0, a1, b0, b1, n;
  if (regime == Regime::Interior) {
    Vec3 ua, vb;
    do {
      ua = rng.direction();
      vb = rng.direction();
    } while (std::abs(ua.dot(vb)) > 0.9);  // crossing, not near parallel
    n = ua.cross(vb).normalized();
    if (rng.coin()) n = -n;
    const double s = rng.uniform(0.1, 0.9), t = rng.uniform(0.1, 0.9);
    a0 = P + d * n - s * La * ua;
    a1 = a0 + La * ua;
    b0 = P - t * Lb * vb;
    b1 = b0 + Lb * vb;
  } else if (regime == Regime::OneClamped) {
    // a0 against the interior of B.
    const Vec3 vb = rng.direction();
    const double t = rng.uniform(0.1, 0.9);
    n = rng.perpendicular(vb);
    b0 = P - t * Lb * vb;
    b1 = b0 + Lb * vb;
    a0 = P + d * n;
    a1 = a0 + La * rng.direction_towards(n, 0.3);
  } else {
    // a0 against b0: both segments point away from the gap direction.
    n = rng.direction();
    b0 = P;
    b1 = b0 + Lb * rng.direction_towards(-n, 0.3);
    a0 = P + d * n;
    a1 = a0 + La * rng.direction_towards(n, 0.3);
  }
  Config c{pack(a0, a1, b0, b1), P + d * n, P};
  if (rng.coin()) c.q = permuted(c.q, {1, 0, 2, 3});
  if (rng.coin()) c.q = permuted(c.q, {0, 1, 3, 2});
  if (rng.coin()) {
    c.q = permuted(c.q, {2, 3, 0, 1});
    std::swap(c.pa, c.pb);
  }
  return c;
}

struct FdError {
  double gradient = 0, hessian = 0;
};
FdError fd_error(const Vec<12>& q) {
  const double h = pow2_step(1e-3 * kD);
  const LocalEnergy<12> e = yarn_contact(q, kParams, Need::Hessian);
  return {max_relative_error(e.gradient, knitcal::testing::fd_gradient_richardson<12>(kContact, q, h)),
          max_relative_error(e.hessian, knitcal::testing::fd_hessian_richardson<12>(kContact, q, h))};
}

// d recovered from the value: V = ½ k (D − d)²/D for d < D.
double distance_from_value(double V, const YarnContactParams& p) {
  return p.distance - std::sqrt(2 * V * p.distance / p.k);
}

// 20 configurations per regime with d ∈ [0.2, 0.9] D, so |d − D| and d stay
// ≥ 1e2 FD steps (h ≈ 1e-3 D) from the kink at D and the singularity at 0.
TEST(YarnContact, DerivativesMatchFiniteDifferencesInAllRegimes) {
  Rng rng(0x7c'0001);
  for (Regime regime : {Regime::Interior, Regime::OneClamped, Regime::BothClamped}) {
    double worst_g = 0, worst_h = 0;
    for (int i = 0; i < 20; ++i) {
      const double d = rng.uniform(0.2, 0.9) * kD;
      const Config c = make_config(rng, regime, d);
      const LocalEnergy<12> e = yarn_contact(c.q, kParams, Need::Hessian);
      ASSERT_TRUE(all_finite(e));
      EXPECT_NEAR(e.value, 0.5 * kK * (kD - d) * (kD - d) / kD, 1e-9 * kK * kD) << name(regime);
      EXPECT_EQ((e.hessian - e.hessian.transpose()).norm(), 0.0);  // symmetric bit for bit
      const FdError err = fd_error(c.q);
      worst_g = std::max(worst_g, err.gradient);
      worst_h = std::max(worst_h, err.hessian);
      EXPECT_LE(err.gradient, kGradTol) << name(regime) << " d/D = " << d / kD;
      EXPECT_LE(err.hessian, kHessTol) << name(regime) << " d/D = " << d / kD;
    }
    std::printf("  [%s] worst relative error: gradient %.2e, Hessian %.2e\n", name(regime), worst_g, worst_h);
  }
}

TEST(YarnContact, ExactlyZeroWhenSeparated) {
  Rng rng(0x7c'0002);
  for (Regime regime : {Regime::Interior, Regime::OneClamped, Regime::BothClamped}) {
    for (int i = 0; i < 20; ++i) {
      const double d = (i == 0 ? 1.0 + 1e-9 : rng.uniform(1.0, 3.0)) * kD;
      const Config c = make_config(rng, regime, d);
      const LocalEnergy<12> e = yarn_contact(c.q, kParams, Need::Hessian);
      EXPECT_EQ(e.value, 0.0) << name(regime) << " d/D = " << d / kD;
      EXPECT_TRUE(e.gradient.isZero(0.0));
      EXPECT_TRUE(e.hessian.isZero(0.0));
    }
  }
}

// Approaching d = D from inside, V = ½ k D ε² and |∂V/∂a0 + ∂V/∂a1| = k ε
// (d = D(1 − ε)) vanish; from outside everything is exactly 0. Points are
// placed near the origin so that d carries round-off ~1e-19 m only.
TEST(YarnContact, ContinuouslyDifferentiableAtContactDistance) {
  Rng rng(0x7c'0003);
  for (Regime regime : {Regime::Interior, Regime::OneClamped, Regime::BothClamped}) {
    double worst = 0;
    for (double eps : {1e-2, 1e-4, 1e-6, 1e-8}) {
      for (int rep = 0; rep < 3; ++rep) {
        const unsigned long long seed = rng.engine();
        Rng local(seed);
        Config below = make_config(local, regime, kD * (1 - eps));
        const Vec3 shift = below.pb;
        for (int i = 0; i < 4; ++i) below.q.segment<3>(3 * i) -= shift;
        const double d = (below.pa - below.pb).norm();
        const LocalEnergy<12> e = yarn_contact(below.q, kParams, Need::Gradient);
        const double gap = kD - d;
        const double force = (e.gradient.segment<3>(0) + e.gradient.segment<3>(3)).norm();
        const double err_v = std::abs(e.value - 0.5 * kK * gap * gap / kD) / (0.5 * kK * kD * eps * eps);
        const double err_g = std::abs(force - kK * gap / kD) / (kK * eps);
        worst = std::max({worst, err_v, err_g});
        EXPECT_LE(err_v, 1e-6) << name(regime) << " eps " << eps;
        EXPECT_LE(err_g, 1e-6) << name(regime) << " eps " << eps;
        EXPECT_NEAR(force, kK * eps, 1e-6 * kK * eps);

        Rng same(seed);  // the same geometry, just outside
        const Config above = make_config(same, regime, kD * (1 + eps));
        const LocalEnergy<12> z = yarn_contact(above.q, kParams, Need::Hessian);
        EXPECT_EQ(z.value, 0.0);
        EXPECT_TRUE(z.gradient.isZero(0.0));
        EXPECT_TRUE(z.hessian.isZero(0.0));
      }
    }
    std::printf("  [%s] worst relative error of V, |F| near d = D: %.2e\n", name(regime), worst);
  }
}

// Brute force: the minimum of g = |w|² over a 201×201 (s, t) grid, refined by
// golden-section search of h(s) = min_t g(s, t) over [0, 1] (the inner minimum
// is a clamped 1-D quadratic, and h is convex, so the search cannot lose the
// minimum). Refining around the best grid point would not do: along the
// valley of nearly parallel segments the best grid point can lie far from the
// minimiser, and coordinate-wise descent crawls along that valley.
double brute_force_distance(const Vec<12>& q) {
  const Vec3 a0 = pt(q, 0), u = pt(q, 1) - pt(q, 0), b0 = pt(q, 2), v = pt(q, 3) - pt(q, 2);
  auto g = [&](double s, double t) { return (a0 + s * u - b0 - t * v).squaredNorm(); };
  auto h = [&](double s) {
    const Vec3 p = a0 + s * u;
    const double t = v.squaredNorm() > 0 ? std::clamp((p - b0).dot(v) / v.squaredNorm(), 0.0, 1.0) : 0.0;
    return (p - b0 - t * v).squaredNorm();
  };
  constexpr int N = 200;
  double best = g(0, 0);
  for (int i = 0; i <= N; ++i)
    for (int j = 0; j <= N; ++j) best = std::min(best, g(double(i) / N, double(j) / N));
  double lo = 0, hi = 1;
  const double r = (std::sqrt(5.0) - 1) / 2;
  double x1 = hi - r * (hi - lo), x2 = lo + r * (hi - lo), h1 = h(x1), h2 = h(x2);
  for (int it = 0; it < 200; ++it) {
    if (h1 < h2) hi = x2, x2 = x1, h2 = h1, x1 = hi - r * (hi - lo), h1 = h(x1);
    else lo = x1, x1 = x2, h1 = h2, x2 = lo + r * (hi - lo), h2 = h(x2);
  }
  best = std::min({best, h1, h2, h(lo), h(hi)});
  return std::sqrt(best);
}

TEST(YarnContact, DistanceMatchesBruteForce) {
  Rng rng(0x7c'0004);
  const YarnContactParams wide{kK, 0.1};  // d < D for every pair below, so V gives d
  double worst = 0;
  int count = 0;
  for (int kind = 0; kind < 8; ++kind) {
    for (int i = 0; i < 25; ++i) {
      const Vec3 a0 = rng.point(2e-3);
      Vec3 a1 = a0 + rng.uniform(1e-3, 2e-3) * rng.direction(), b0 = rng.point(2e-3),
           b1 = b0 + rng.uniform(1e-3, 2e-3) * rng.direction();
      const Vec3 u = a1 - a0;
      switch (kind) {
        case 0: break;                                                  // generic
        case 1: b1 = b0 + rng.uniform(-1.5, 1.5) * u; break;            // parallel (rounded)
        case 2: b0 = a0 + rng.uniform(-1.0, 1.0) * u + 3e-4 * rng.perpendicular(u.normalized());
                b1 = b0 + rng.uniform(-1.5, 1.5) * u; break;            // parallel, close
        case 3: a1 = a0; break;                                         // A a point
        case 4: b1 = b0; break;                                         // B a point
        case 5: a1 = a0; b1 = b0; break;                                // both points
        case 6: {                                                       // 1e-7 rad: singular
          const Vec3 m = rng.perpendicular(u.normalized());
          b1 = b0 + 0.8 * u + 1e-7 * u.norm() * m; break;
        }
        case 7: {                                                       // 1e-5 rad: solved
          const Vec3 m = rng.perpendicular(u.normalized());
          b0 = a0 + 0.3 * u + 2e-4 * rng.direction();
          b1 = b0 + 0.8 * u + 1e-5 * u.norm() * m; break;
        }
      }
      const Vec<12> q = pack(a0, a1, b0, b1);
      const LocalEnergy<12> e = yarn_contact(q, wide, Need::Hessian);
      ASSERT_TRUE(all_finite(e)) << "kind " << kind;
      const double d = distance_from_value(e.value, wide), ref = brute_force_distance(q);
      worst = std::max(worst, std::abs(d - ref));
      // Round-off in d recovered through the value is ~1e-16 D = 1e-17 m here.
      EXPECT_NEAR(d, ref, 1e-15) << "kind " << kind << " i " << i;
      ++count;
    }
  }
  std::printf("  [%d pairs] worst |d − d_brute| = %.2e m\n", count, worst);
}

TEST(YarnContact, SymmetricUnderSwapAndReversal) {
  Rng rng(0x7c'0005);
  const int swaps[3][4] = {{2, 3, 0, 1}, {1, 0, 2, 3}, {0, 1, 3, 2}};
  double worst_g = 0, worst_h = 0;
  for (Regime regime : {Regime::Interior, Regime::OneClamped, Regime::BothClamped}) {
    for (int i = 0; i < 10; ++i) {
      const Config c = make_config(rng, regime, rng.uniform(0.1, 0.95) * kD);
      const LocalEnergy<12> e = yarn_contact(c.q, kParams, Need::Hessian);
      for (const auto& perm : swaps) {
        const LocalEnergy<12> f = yarn_contact(permuted(c.q, perm), kParams, Need::Hessian);
        EXPECT_NEAR(f.value, e.value, 1e-12 * e.value);
        const double eg = max_relative_error(f.gradient, permuted_vector(e.gradient, perm));
        const double eh = max_relative_error(f.hessian, permuted_matrix(e.hessian, perm));
        worst_g = std::max(worst_g, eg);
        worst_h = std::max(worst_h, eh);
        EXPECT_LE(eg, 1e-12) << name(regime);
        EXPECT_LE(eh, 1e-10) << name(regime);
      }
    }
  }
  std::printf("  [swap/reverse] worst relative difference: gradient %.2e, Hessian %.2e\n", worst_g, worst_h);
}

// No net force (and a Hessian whose block rows sum to zero); each point's
// gradient is along the closest-point difference, pushing A away from B.
TEST(YarnContact, ForceBalanceAndDirection) {
  Rng rng(0x7c'0006);
  for (Regime regime : {Regime::Interior, Regime::OneClamped, Regime::BothClamped}) {
    for (int i = 0; i < 10; ++i) {
      const double d = rng.uniform(0.1, 0.95) * kD;
      const Config c = make_config(rng, regime, d);
      const LocalEnergy<12> e = yarn_contact(c.q, kParams, Need::Hessian);
      const double scale = e.gradient.cwiseAbs().maxCoeff();
      const Vec3 net = pt(e.gradient, 0) + pt(e.gradient, 1) + pt(e.gradient, 2) + pt(e.gradient, 3);
      EXPECT_LE(net.norm(), 1e-12 * scale) << name(regime);
      const Vec3 n = (c.pa - c.pb).normalized();
      for (int j = 0; j < 4; ++j) EXPECT_LE(pt(e.gradient, j).cross(n).norm(), 1e-9 * scale) << name(regime);
      const Vec3 gA = pt(e.gradient, 0) + pt(e.gradient, 1);
      EXPECT_NEAR(gA.dot(n), -kK * (kD - d) / kD, 1e-9 * kK);  // −∇_A V = +k (D−d)/D n
      const double hscale = e.hessian.cwiseAbs().maxCoeff();
      for (int r = 0; r < 4; ++r) {
        knitcal::Mat3 row = knitcal::Mat3::Zero();
        for (int j = 0; j < 4; ++j) row += e.hessian.block<3, 3>(3 * r, 3 * j);
        EXPECT_LE(row.cwiseAbs().maxCoeff(), 1e-10 * hscale) << name(regime);
      }
    }
  }
}

double directional_fd(const Vec<12>& q, const Vec<12>& dir, double h) {
  auto V = [&](double x) { return yarn_contact(q + x * dir, kParams, Need::Value).value; };
  const double c1 = (V(h) - V(-h)) / (2 * h), c2 = (V(h / 2) - V(-h / 2)) / h;
  return (4 * c2 - c1) / 3;
}

// Parallel (exactly, along an axis, and up to rounding) and anti-parallel
// overlapping segments at offset h < D: the minimiser is a whole interval.
// Value and gradient are finite; the gradient matches FD for motions that keep
// the segments parallel (translating either one, perpendicular or along them).
TEST(YarnContact, ParallelOverlappingSegments) {
  Rng rng(0x7c'0007);
  double worst = 0;
  for (int i = 0; i < 30; ++i) {
    const bool axis = i % 3 == 0;
    const Vec3 e = axis ? Vec3::UnitX() : rng.direction();
    const double L = rng.uniform(1e-3, 2e-3);
    const Vec3 a0 = axis ? Vec3::Zero() : rng.point(2e-3);
    const Vec3 a1 = a0 + L * e;
    const double off = rng.uniform(0.1, 0.9) * kD;
    const Vec3 m = axis ? Vec3::UnitY() : rng.perpendicular(e);
    // b0 projects strictly inside A, so the segments overlap over an interval.
    const Vec3 b0 = a0 + rng.uniform(0.1, 0.9) * L * e + off * m;
    const Vec3 b1 = b0 + (i % 2 ? 1.0 : -1.0) * rng.uniform(0.6, 1.2) * L * e;
    const Vec<12> q = pack(a0, a1, b0, b1);
    const LocalEnergy<12> E = yarn_contact(q, kParams, Need::Hessian);
    ASSERT_TRUE(all_finite(E)) << i;
    EXPECT_NEAR(E.value, 0.5 * kK * (kD - off) * (kD - off) / kD, 1e-10 * kK * kD);
    const double h = pow2_step(1e-3 * kD);
    const Vec3 p = rng.perpendicular(e);
    Vec<12> dirs[4];
    dirs[0] << p, p, Vec3::Zero(), Vec3::Zero();   // translate A perpendicular
    dirs[1] << Vec3::Zero(), Vec3::Zero(), m, m;   // translate B along the offset
    dirs[2] << e, e, Vec3::Zero(), Vec3::Zero();   // slide A along itself
    dirs[3] << Vec3::Zero(), Vec3::Zero(), p, p;   // translate B perpendicular
    for (const Vec<12>& dir : dirs) {
      const double fd = directional_fd(q, dir, h), an = E.gradient.dot(dir);
      const double err = std::abs(fd - an) / std::max(std::abs(an), 1e-3 * kK);
      worst = std::max(worst, err);
      EXPECT_LE(err, kGradTol) << i << " fd " << fd << " analytic " << an;
    }
  }
  std::printf("  [parallel] worst relative error of directional derivatives: %.2e\n", worst);
}

// A zero-length segment is the point a0: its two end points together carry the
// point's gradient, and the other segment's derivatives match FD.
TEST(YarnContact, ZeroLengthSegmentActsAsPoint) {
  Rng rng(0x7c'0008);
  double worst = 0;
  for (int i = 0; i < 20; ++i) {
    const bool both = i % 2;
    const double d = rng.uniform(0.2, 0.9) * kD;
    const Vec3 vb = rng.direction();
    const Vec3 b0 = rng.point(2e-3);
    const Vec3 b1 = both ? b0 : Vec3(b0 + rng.uniform(1e-3, 2e-3) * vb);
    const Vec3 n = rng.perpendicular(vb);
    const Vec3 a = b0 + (both ? 0.0 : rng.uniform(0.1, 0.9)) * (b1 - b0) + d * n;
    const Vec<12> q = pack(a, a, b0, b1);
    const LocalEnergy<12> E = yarn_contact(q, kParams, Need::Hessian);
    ASSERT_TRUE(all_finite(E));
    EXPECT_NEAR(E.value, 0.5 * kK * (kD - d) * (kD - d) / kD, 1e-10 * kK * kD);
    const double h = pow2_step(1e-3 * kD);
    for (int c = 0; c < 3; ++c) {
      Vec<12> dir = Vec<12>::Zero();
      dir[c] = dir[3 + c] = 1;  // move the point
      const double fd = directional_fd(q, dir, h), an = E.gradient.dot(dir);
      worst = std::max(worst, std::abs(fd - an) / kK);
      EXPECT_NEAR(an, fd, kGradTol * kK);
      if (!both) {
        Vec<12> db = Vec<12>::Zero();
        db[6 + c] = 1;  // an end point of the proper segment
        const double fdb = directional_fd(q, db, h), anb = E.gradient.dot(db);
        worst = std::max(worst, std::abs(fdb - anb) / kK);
        EXPECT_NEAR(anb, fdb, kGradTol * kK);
      }
    }
  }
  std::printf("  [zero length] worst error of directional derivatives / k: %.2e\n", worst);
}

// Intersecting centrelines: d = 0 gives V = ½ k D with zero derivatives (the
// documented regularisation); just above the cut-off everything is finite.
TEST(YarnContact, IntersectingAndNearlyIntersecting) {
  Rng rng(0x7c'0009);
  for (Regime regime : {Regime::Interior, Regime::OneClamped, Regime::BothClamped}) {
    for (double rel : {0.0, 1e-13, 1e-11, 1e-9, 1e-6}) {
      const Config c = make_config(rng, regime, rel * kD);
      const LocalEnergy<12> e = yarn_contact(c.q, kParams, Need::Hessian);
      ASSERT_TRUE(all_finite(e)) << name(regime) << " " << rel;
      EXPECT_NEAR(e.value, 0.5 * kK * kD, 1e-5 * kK * kD);
      const double d = (c.pa - c.pb).norm();
      if (d < 1e-13 * kD) {
        EXPECT_TRUE(e.gradient.isZero(0.0));
        EXPECT_TRUE(e.hessian.isZero(0.0));
      } else if (d > 1e-11 * kD) {
        const Vec3 gA = pt(e.gradient, 0) + pt(e.gradient, 1);
        EXPECT_NEAR(gA.norm(), kK * (kD - d) / kD, 1e-6 * kK);
      }
    }
  }
}

TEST(YarnContact, NoNaNAnywhere) {
  Rng rng(0x7c'000a);
  for (Regime regime : {Regime::Interior, Regime::OneClamped, Regime::BothClamped}) {
    for (int i = 0; i <= 200; ++i) {
      const Config c = make_config(rng, regime, i * 1e-2 * kD);
      for (Need need : {Need::Value, Need::Gradient, Need::Hessian})
        EXPECT_TRUE(all_finite(yarn_contact(c.q, kParams, need))) << name(regime) << " " << i;
    }
  }
  // Coincident and collinear segments.
  const Vec3 o(1e-3, 2e-3, 3e-3), x(1.2e-3, 0, 0);
  for (const Vec<12>& q : {pack(o, o, o, o), pack(o, o + x, o, o + x), pack(o, o + x, o + 0.5 * x, o + 2 * x),
                            pack(o, o + x, o + x, o + 2 * x), pack(o, o + x, o + 0.5 * x, o + 0.5 * x)})
    for (Need need : {Need::Value, Need::Gradient, Need::Hessian}) EXPECT_TRUE(all_finite(yarn_contact(q, kParams, need)));
}

TEST(YarnContact, ComputesOnlyWhatIsNeeded) {
  Rng rng(0x7c'000b);
  const Config c = make_config(rng, Regime::Interior, 0.4 * kD);
  const LocalEnergy<12> v = yarn_contact(c.q, kParams, Need::Value), g = yarn_contact(c.q, kParams, Need::Gradient),
                        h = yarn_contact(c.q, kParams, Need::Hessian);
  EXPECT_EQ(v.value, h.value);
  EXPECT_TRUE(v.gradient.isZero(0.0));
  EXPECT_TRUE(g.hessian.isZero(0.0));
  EXPECT_EQ(g.gradient, h.gradient);
}

TEST(YarnContact, EvaluationDoesNotAllocate) {
  Rng rng(0x7c'000c);
  Config cs[3];
  for (int r = 0; r < 3; ++r) cs[r] = make_config(rng, Regime(r), 0.5 * kD);
  double sink = 0;
  const long before = knitcal::testing::g_allocations.load();
  for (int i = 0; i < 100; ++i) sink += yarn_contact(cs[i % 3].q, kParams, Need::Hessian).hessian(0, 0);
  EXPECT_EQ(knitcal::testing::g_allocations.load(), before);
  EXPECT_TRUE(std::isfinite(sink));
  std::vector<double> probe(16, sink);  // the counter does see allocations
  EXPECT_GT(knitcal::testing::g_allocations.load(), before);
  EXPECT_EQ(probe[3], sink);
}

}  // namespace
