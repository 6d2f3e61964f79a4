#pragma once
// Three regimes of a tensile loading curve (PROTOCOLS.md, rib stretched
// across the wales): a continuous piecewise-linear fit with two breaks,
// least squares over the loading samples, breaks searched over every pair
// of sample abscissae with at least `min_points` samples per piece.
#include <array>
#include <optional>

#include "protocols/curve.hpp"

namespace knitcal {

struct Regimes {
  std::array<double, 2> breaks{};      // x at the two breaks
  std::array<double, 3> slopes{};      // dy/dx of each piece
  std::array<double, 3> intercepts{};  // y at x = 0 of each piece's line
  double rms = 0;                      // RMS residual of the fit
};

// Throws InputError when the loading branch has fewer than 3·min_points samples.
Regimes fit_three_regimes(const Curve& curve, int min_points = 3);

}  // namespace knitcal
