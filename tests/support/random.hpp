#pragma once
// Shared helpers of the energy tests: a seeded generator of the random
// configurations they sample, and exact finite-difference steps.
#include <cmath>
#include <random>

#include "sim/types.hpp"

namespace knitcal::testing {

// Largest power of two ≤ x: q ± h and q ± h/2 are then exact in floating point.
inline double pow2_step(double x) { return std::ldexp(1.0, std::ilogb(x)); }

struct Rng {
  std::mt19937_64 engine;
  explicit Rng(unsigned long long seed) : engine(seed) {}
  double uniform(double a, double b) { return std::uniform_real_distribution<double>(a, b)(engine); }
  double log_uniform(double a, double b) { return std::exp(uniform(std::log(a), std::log(b))); }
  bool coin() { return uniform(0, 1) < 0.5; }
  // Uniform in the cube [−half_width, half_width]³.
  Vec3 point(double half_width) {
    return Vec3(uniform(-half_width, half_width), uniform(-half_width, half_width),
                uniform(-half_width, half_width));
  }
  // Uniform on the unit sphere.
  Vec3 direction() {
    std::normal_distribution<double> n(0.0, 1.0);
    Vec3 v;
    do v = Vec3(n(engine), n(engine), n(engine));
    while (v.norm() < 1e-3);
    return v.normalized();
  }
  // A unit vector perpendicular to the unit vector e.
  Vec3 perpendicular(const Vec3& e) {
    Vec3 m;
    do {
      m = direction();
      m -= e * e.dot(m);
    } while (m.norm() < 1e-2);
    return m.normalized();
  }
  // A unit vector with m·n ≥ min_cos (n unit).
  Vec3 direction_towards(const Vec3& n, double min_cos) {
    Vec3 m;
    do m = direction();
    while (m.dot(n) < min_cos);
    return m;
  }
};

}  // namespace knitcal::testing
