#include "sim/newton.hpp"

#include "sim/errors.hpp"
#include "sim/wall_clock.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

namespace knitcal {

Projection parse_projection(const std::string& name, const std::string& source,
                            const std::string& key) {
  if (name == "adaptive") return Projection::Adaptive;
  if (name == "always") return Projection::Always;
  if (name == "never") return Projection::Never;
  if (name == "shifted") return Projection::Shifted;
  throw ConfigError(source, key, name, "unknown projection; known: adaptive, always, never, shifted");
}

std::string NewtonOptions::validate() const {
  std::ostringstream o;
  if (max_iterations < 1) o << "max_iterations: must be ≥ 1 (got " << max_iterations << ")";
  else if (!(tolerance > 0)) o << "tolerance: must be > 0 (got " << tolerance << ")";
  else if (!(force_scale > 0) || !std::isfinite(force_scale))
    o << "force_scale: must be positive and finite (got " << force_scale << ")";
  else if (max_backtracks < 1) o << "max_backtracks: must be ≥ 1 (got " << max_backtracks << ")";
  else if (max_expansions < 0) o << "max_expansions: must be ≥ 0 (got " << max_expansions << ")";
  else if (!(linear_forcing >= 0 && linear_forcing <= 0.5))
    o << "linear_forcing: must be in [0, 0.5] (got " << linear_forcing << ")";
  else if (linear_forcing > 0 && linear_forcing < linear.pcg_tolerance)
    o << "linear_forcing: must be 0 or at least pcg_tolerance " << linear.pcg_tolerance << " (got "
      << linear_forcing << ")";
  else return linear.validate();
  return o.str();
}

NewtonResult newton_minimize(Objective& objective, Eigen::VectorXd& q, const NewtonOptions& opt,
                             LinearSolver& solver) {
  NewtonResult r;
  Eigen::VectorXd g, dq, trial, expanded;
  const Eigen::SparseMatrix<double>* H = nullptr;
  Eigen::SparseMatrix<double> regularised;

  bool projected = opt.projection != Projection::Never && opt.projection != Projection::Shifted;
  double lm = 0;  // Shifted: the current relative shift λ
  objective.set_projection(projected);
  auto t0 = Clock::now();
  double phi = objective.eval(q, Need::Gradient, &g, nullptr);
  r.assembly_s += seconds_since(t0);
  if (!std::isfinite(phi) || !g.allFinite()) {
    r.message = "objective or gradient is not finite at the start point";
    r.objective = phi;
    return r;
  }

  // Whether H is of the current q. At the start and after a step only the
  // gradient is evaluated, and the Hessian only once the residual says it
  // is needed: an iterate that has converged needs none, and one where
  // Adaptive switches to the exact Hessian needs no projected one.
  bool have_hessian = false;
  double previous_residual = 0;  // of the last iteration, for the forcing term
  for (int it = 0; it < opt.max_iterations; ++it) {
    r.residual = g.size() ? g.cwiseAbs().maxCoeff() / opt.force_scale : 0.0;
    r.objective = phi;
    if (r.residual <= opt.tolerance && !(opt.single_step && it == 0)) {
      r.converged = true;
      return r;
    }
    if (opt.single_step && it == 1) {
      r.converged = true;  // the linearised scheme takes one step by design
      r.message = "single linearised step";
      return r;
    }
    ++r.iterations;

    // Adaptive projection: near equilibrium try the exact Hessian.
    if (opt.projection == Projection::Adaptive && projected && r.residual <= opt.exact_below) {
      projected = false;
      objective.set_projection(false);
      have_hessian = false;
    }
    if (!have_hessian) {
      t0 = Clock::now();
      objective.eval(q, Need::Hessian, nullptr, &H);  // g is of this q already
      r.assembly_s += seconds_since(t0);
      have_hessian = true;
    }
    // The linear solve's relative tolerance (0: the solver's own). Only for
    // a projected Hessian: CG stopped early is less likely to meet the
    // negative curvature of an indefinite exact one, which must fall back.
    double eta = 0;
    if (opt.linear_forcing > 0 && projected) {
      eta = opt.linear_forcing;
      if (it > 0 && previous_residual > 0) {
        const double ratio = r.residual / previous_residual;
        eta = std::min(opt.linear_forcing, std::max(0.9 * ratio * ratio, opt.linear.pcg_tolerance));
      }
    }
    previous_residual = r.residual;
    // Solve H dq = −g. Even a PSD-projected Hessian can be singular (free
    // rigid modes in statics), so regularise by a growing diagonal shift; an
    // exact Hessian gets only small shifts before falling back to projection.
    t0 = Clock::now();
    double shift = 0;
    auto solve_shifted = [&](double max_relative_shift) {
      shift = 0;
      bool ok = solver.factorize(*H) && solver.solve(-g, dq, eta) && dq.dot(g) < 0;
      if (ok) return true;
      // Only a failed factorisation needs the diagonal's scale.
      double diag_scale = 0;
      for (int k = 0; k < H->outerSize(); ++k)
        for (Eigen::SparseMatrix<double>::InnerIterator e(*H, k); e; ++e)
          if (e.row() == e.col()) diag_scale = std::max(diag_scale, std::abs(e.value()));
      if (diag_scale == 0) diag_scale = 1.0;
      while (!ok) {
        shift = shift == 0 ? 1e-10 * diag_scale : shift * 100;
        if (shift > max_relative_shift * diag_scale) return false;
        ++r.regularisations;
        regularised = *H;
        for (int k = 0; k < regularised.outerSize(); ++k)
          for (Eigen::SparseMatrix<double>::InnerIterator e(regularised, k); e; ++e)
            if (e.row() == e.col()) e.valueRef() += shift;
        ok = solver.factorize(regularised) && solver.solve(-g, dq, eta) && dq.dot(g) < 0;
      }
      return true;
    };
    bool solved = false;
    if (opt.projection == Projection::Shifted) {
      // H + λ|diag H|: grow λ until the factorisation succeeds with descent.
      for (int tries = 0; tries < 14 && !solved; ++tries) {
        if (lm > 0) {
          regularised = *H;
          double diag_scale = 0;
          for (int k = 0; k < regularised.outerSize(); ++k)
            for (Eigen::SparseMatrix<double>::InnerIterator e(regularised, k); e; ++e)
              if (e.row() == e.col()) diag_scale = std::max(diag_scale, std::abs(e.value()));
          for (int k = 0; k < regularised.outerSize(); ++k)
            for (Eigen::SparseMatrix<double>::InnerIterator e(regularised, k); e; ++e)
              if (e.row() == e.col()) e.valueRef() += lm * (std::abs(e.value()) + 1e-12 * diag_scale);
          ++r.regularisations;
        }
        solved = solver.factorize(lm > 0 ? regularised : *H) && solver.solve(-g, dq, eta) && dq.dot(g) < 0;
        if (!solved) lm = lm == 0 ? 1e-6 : lm * 10;
      }
      shift = lm;
    } else {
      solved = solve_shifted(projected ? 1e2 : 1e-6);
    }
    if (!solved && !projected && opt.projection == Projection::Adaptive) {
      // The exact Hessian is indefinite here: go back to the projected one.
      projected = true;
      objective.set_projection(true);
      const auto t1 = Clock::now();
      objective.eval(q, Need::Hessian, nullptr, &H);  // the projection leaves g as it is
      r.assembly_s += seconds_since(t1);
      solved = solve_shifted(1e2);
    }
    r.solve_s += seconds_since(t0);
    if (!solved || !dq.allFinite()) {
      r.message = "linear solve failed (matrix not positive definite even after regularisation)";
      return r;
    }
    const double slope = dq.dot(g);
    if (slope >= 0) {
      r.message = "no descent direction";
      return r;
    }

    // Backtracking line search on Φ.
    double alpha = 1.0, phi_trial = std::numeric_limits<double>::infinity();
    bool accepted = false;
    t0 = Clock::now();
    for (int ls = 0; ls < opt.max_backtracks; ++ls) {
      trial = q + alpha * dq;
      phi_trial = objective.eval(trial, Need::Value, nullptr, nullptr);
      if (std::isfinite(phi_trial) && phi_trial <= phi + opt.armijo * alpha * slope) {
        accepted = true;
        break;
      }
      // Round-off floor: near the minimum Φ cannot resolve the decrease.
      if (std::isfinite(phi_trial) &&
          std::abs(phi_trial - phi) <= 1e-14 * std::max(1.0, std::abs(phi))) {
        accepted = true;
        break;
      }
      alpha *= 0.5;
      ++r.line_search_steps;
    }
    if (accepted && alpha == 1.0 && !opt.single_step) {
      for (int e = 0; e < opt.max_expansions; ++e) {
        expanded = q + (2 * alpha) * dq;
        const double phi_expanded = objective.eval(expanded, Need::Value, nullptr, nullptr);
        if (!(std::isfinite(phi_expanded) && phi_expanded < phi_trial)) break;
        alpha *= 2;
        phi_trial = phi_expanded;
        trial.swap(expanded);
        ++r.expansions;
      }
    }
    r.assembly_s += seconds_since(t0);
    if (!accepted) {
      r.message = "line search failed to decrease the objective";
      return r;
    }
    if (opt.projection == Projection::Shifted) {
      // Trust the quadratic model more after a full step, less after a cut.
      if (alpha >= 1.0) lm = lm < 1e-9 ? 0.0 : lm * 0.1;
      else if (alpha < 0.25) lm = std::max(lm * 10, 1e-6);
    }
    if (opt.verbose)
      std::fprintf(stderr, "newton %3d: residual %.3e objective %.9e step %.3e (alpha %.3g, shift %.1e)\n",
                   it, r.residual, phi, alpha * dq.cwiseAbs().maxCoeff(), alpha, shift);
    q = trial;
    t0 = Clock::now();
    // The residual first; the Hessian (with per-term projection, the
    // dearest part of an assembly) when the next iteration needs it. The
    // linearised scheme stops after this step and needs none.
    phi = objective.eval(q, Need::Gradient, &g, nullptr);
    have_hessian = false;
    r.assembly_s += seconds_since(t0);
    if (opt.on_iteration)
      opt.on_iteration(it + 1, g.size() ? g.cwiseAbs().maxCoeff() / opt.force_scale : 0.0);
    if (!std::isfinite(phi) || !g.allFinite()) {
      r.message = "objective or gradient became non-finite";
      return r;
    }
  }
  r.residual = g.size() ? g.cwiseAbs().maxCoeff() / opt.force_scale : 0.0;
  r.objective = phi;
  if (opt.single_step) {
    r.converged = true;
    return r;
  }
  r.converged = r.residual <= opt.tolerance;
  if (!r.converged) {
    std::ostringstream o;
    o << "no convergence in " << opt.max_iterations << " iterations (residual " << r.residual
      << ")";
    r.message = o.str();
  }
  return r;
}

}  // namespace knitcal
