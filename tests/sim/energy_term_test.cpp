// Per-term PSD projection through the terms' reductions (energy_term.hpp):
// the reduction reproduces each term's Hessian exactly, and the projection is
// PSD and leaves PSD Hessians unchanged.
#include "sim/energy_term.hpp"

#include <gtest/gtest.h>

#include <random>

#include "sim/model.hpp"

namespace knitcal {
namespace {

template <int N, int R, class Params>
void check(const Eigen::Matrix<double, R, N>& J, LocalEnergy<N> (*fn)(const Vec<N>&, const Params&, Need),
           const Params& p, const std::function<Vec<N>(std::mt19937_64&)>& sample, const char* name) {
  std::mt19937_64 rng(42);
  const Reduction<N, R> red(J);
  int indefinite = 0;
  for (int trial = 0; trial < 30; ++trial) {
    const Vec<N> q = sample(rng);
    const Mat<N> H = fn(q, p, Need::Hessian).hessian;
    const double scale = H.cwiseAbs().maxCoeff();
    // H = Jᵀ F J with F = G J H Jᵀ G: the term depends on q only through J q.
    const Mat<R> F = red.G * (J * H * J.transpose()) * red.G;
    EXPECT_LE((J.transpose() * F * J - H).cwiseAbs().maxCoeff(), 1e-9 * scale) << name;
    const Mat<N> P = red.project(H);
    Eigen::SelfAdjointEigenSolver<Mat<N>> eig(P);
    EXPECT_GE(eig.eigenvalues().minCoeff(), -1e-10 * scale) << name;
    Eigen::SelfAdjointEigenSolver<Mat<N>> eh(H);
    if (eh.eigenvalues().minCoeff() >= -1e-12 * scale)
      EXPECT_LE((P - H).cwiseAbs().maxCoeff(), 1e-9 * scale) << name;
    else
      ++indefinite;
  }
  std::printf("%s: %d of 30 random Hessians indefinite\n", name, indefinite);
}

double uniform(std::mt19937_64& rng, double lo, double hi) {
  return lo + (hi - lo) * (static_cast<double>(rng() >> 11) * 0x1.0p-53);
}

Vec3 random_vec(std::mt19937_64& rng, double s) {
  return Vec3(uniform(rng, -s, s), uniform(rng, -s, s), uniform(rng, -s, s));
}

TEST(Reduction, StretchBendingWrappingAndContactHessiansFactorThroughTheirReductions) {
  check<8, 4>(stretch_reduction(), &energies::stretch, energies::StretchParams{17.7},
              [](std::mt19937_64& r) {
                Vec<8> q;
                const Vec3 a = random_vec(r, 1e-3);
                const Vec3 b = a + random_vec(r, 1e-3);
                const double sa = uniform(r, 0, 1e-3);
                q << a, sa, b, sa + (b - a).norm() * uniform(r, 0.7, 1.3);
                return q;
              },
              "stretch");
  check<11, 7>(bending_reduction(), &energies::bending,
               energies::BendingParams{1.767e-9, true, 1.5707963267948966, 10.0},
               [](std::mt19937_64& r) {
                 Vec<11> q;
                 const Vec3 a = random_vec(r, 1e-3), b = a + random_vec(r, 1e-3),
                            c = b + random_vec(r, 1e-3);
                 const double sa = uniform(r, 0, 1e-3);
                 q << a, sa, b, c, sa + ((b - a).norm() + (c - b).norm()) * uniform(r, 0.8, 1.2);
                 return q;
               },
               "bending");
  energies::WrappingParams wp;
  wp.k_w = 1e-2;
  wp.rest_length = 1.3e-3;
  wp.rest_angle = 1.5707963267948966;
  check<12, 9>(wrapping_reduction(), &energies::wrapping, wp,
               [](std::mt19937_64& r) {
                 Vec<12> q;
                 q << random_vec(r, 1e-3), random_vec(r, 1e-3), random_vec(r, 1e-3),
                     random_vec(r, 1e-3);
                 return q;
               },
               "wrapping");
  // Yarn contact: crossing segments closer than D (the other samples are
  // separated, H = 0, which the check also covers).
  check<12, 9>(yarn_contact_reduction(), &energies::yarn_contact, energies::YarnContactParams{10.0, 1.5e-3},
               [](std::mt19937_64& r) {
                 Vec<12> q;
                 const Vec3 a = random_vec(r, 1e-3), b = a + random_vec(r, 1e-3) * 0.5;
                 q << a - random_vec(r, 1e-3), a + random_vec(r, 1e-3), b - random_vec(r, 1e-3),
                     b + random_vec(r, 1e-3);
                 return q;
               },
               "yarn_contact");
}

}  // namespace
}  // namespace knitcal
