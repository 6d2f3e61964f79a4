#include "protocols/regimes.hpp"

#include <cmath>
#include <limits>

#include <Eigen/Dense>

#include "sim/errors.hpp"

namespace knitcal {

// Continuous piecewise-linear least squares: y ≈ a + b x + c (x − t1)₊ + d (x − t2)₊
// for breaks t1 < t2 taken at sample abscissae; the best pair wins.
Regimes fit_three_regimes(const Curve& curve, int min_points) {
  const Curve load = curve.select(Branch::Load);
  const int n = static_cast<int>(load.size());
  if (n < 3 * min_points)
    throw InputError("three-regime fit: the loading branch has " + std::to_string(n) + " samples, needs at least " +
                     std::to_string(3 * min_points));
  Regimes best;
  double best_sse = std::numeric_limits<double>::infinity();
  Eigen::MatrixXd a(n, 4);
  Eigen::VectorXd y(n);
  for (int i = 0; i < n; ++i) y[i] = load.y[i];
  for (int i = min_points - 1; i < n - 2 * min_points + 1; ++i)
    for (int j = i + min_points; j < n - min_points + 1; ++j) {
      const double t1 = load.x[i], t2 = load.x[j];
      if (!(t2 > t1)) continue;
      for (int k = 0; k < n; ++k) {
        a(k, 0) = 1;
        a(k, 1) = load.x[k];
        a(k, 2) = std::max(0.0, load.x[k] - t1);
        a(k, 3) = std::max(0.0, load.x[k] - t2);
      }
      const Eigen::Vector4d c = a.colPivHouseholderQr().solve(y);
      const double sse = (a * c - y).squaredNorm();
      if (sse < best_sse) {
        best_sse = sse;
        best.breaks = {t1, t2};
        best.slopes = {c[1], c[1] + c[2], c[1] + c[2] + c[3]};
        best.intercepts = {c[0], c[0] - c[2] * t1, c[0] - c[2] * t1 - c[3] * t2};
      }
    }
  best.rms = std::sqrt(best_sse / n);
  return best;
}

}  // namespace knitcal
