#pragma once
// Central finite-difference checks of energy terms (test support only).
// Comparisons use a relative tolerance with a floor: |a-b| <= tol*max(|a|,|b|,scale).
#include <algorithm>
#include <cmath>
#include <functional>
#include <random>
#include <string>

#include "sim/types.hpp"

namespace knitcal::testing {

template <int N>
using EnergyFn = std::function<LocalEnergy<N>(const Vec<N>&, Need)>;

// Central-difference gradient of the value, with per-coordinate step h.
template <int N>
Vec<N> fd_gradient(const EnergyFn<N>& f, const Vec<N>& q, double h) {
  Vec<N> g;
  for (int i = 0; i < N; ++i) {
    Vec<N> qp = q, qm = q;
    qp[i] += h;
    qm[i] -= h;
    g[i] = (f(qp, Need::Value).value - f(qm, Need::Value).value) / (2 * h);
  }
  return g;
}

// Central-difference Hessian from the analytic gradient.
template <int N>
Mat<N> fd_hessian(const EnergyFn<N>& f, const Vec<N>& q, double h) {
  Mat<N> H;
  for (int i = 0; i < N; ++i) {
    Vec<N> qp = q, qm = q;
    qp[i] += h;
    qm[i] -= h;
    H.col(i) = (f(qp, Need::Gradient).gradient - f(qm, Need::Gradient).gradient) / (2 * h);
  }
  return H;
}

// Largest relative error between a and b, entrywise, with denominator
// max(|a_i|, |b_i|, floor) where floor = 1e-3 * max entry magnitude (so that
// round-off on entries that are zero up to cancellation does not dominate).
template <class A, class B>
double max_relative_error(const A& a_expr, const B& b_expr) {
  // Plain copies: data()[i] on a block expression would read the wrong entries.
  const Eigen::MatrixXd a = a_expr, b = b_expr;
  const double scale = std::max({a.cwiseAbs().maxCoeff(), b.cwiseAbs().maxCoeff(), 1e-300});
  const double floor = 1e-3 * scale;
  double worst = 0;
  for (Eigen::Index i = 0; i < a.size(); ++i) {
    const double ai = a.data()[i], bi = b.data()[i];
    const double den = std::max({std::abs(ai), std::abs(bi), floor});
    worst = std::max(worst, std::abs(ai - bi) / den);
  }
  return worst;
}

template <int N>
bool all_finite(const LocalEnergy<N>& e) {
  return std::isfinite(e.value) && e.gradient.allFinite() && e.hessian.allFinite();
}

// Richardson-extrapolated central differences: error O(h^4), which is what
// makes 1e-6 relative agreement reachable on stiff terms.
template <int N>
Vec<N> fd_gradient_richardson(const EnergyFn<N>& f, const Vec<N>& q, double h) {
  return (4.0 * fd_gradient<N>(f, q, h / 2) - fd_gradient<N>(f, q, h)) / 3.0;
}
template <int N>
Mat<N> fd_hessian_richardson(const EnergyFn<N>& f, const Vec<N>& q, double h) {
  return (4.0 * fd_hessian<N>(f, q, h / 2) - fd_hessian<N>(f, q, h)) / 3.0;
}

}  // namespace knitcal::testing
