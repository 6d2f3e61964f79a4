#pragma once
// Newton starting points taken from a run at nearby parameters.
//
// A run's converged static solves, recorded in order (each equilibrium with
// its prescribed DoFs' values), guide a run of the same protocol at slightly
// different parameters: each of its static solves starts Newton from the
// recorded equilibrium whose prescribed DoFs are nearest its own, in place
// of the load step's warm start. The fit's central differences use it
// (fit/README.md, "Guided differences"): the perturbed runs then stay on the
// centre run's equilibrium branch, so a difference measures the derivative
// along that branch instead of a jump to another of the nearly degenerate
// equilibria, and a solve converges in a few Newton iterations instead of
// tens to hundreds.
//
// Only the starting point changes. The friction anchors, the normal
// compression (taken at the solve's own warm start, as without a guide) and
// the convergence test are the run's own, and a guided solve that does not
// converge within kGuidedIterations is taken again from the warm start
// (Simulator::solve_static).
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "sim/dof_layout.hpp"

namespace knitcal {

class SolveGuide {
 public:
  // Newton iterations a guided start gets before the solve falls back to
  // its own warm start.
  static constexpr int kGuidedIterations = 100;

  // Appends `config`, an equilibrium with `layout`'s prescribed DoFs.
  void record(const DofLayout& layout, const Eigen::VectorXd& config);

  // The recorded state to start a solve from, searching forward from
  // `from` (the last state used), or −1. A state qualifies when it has the
  // same prescribed DoFs as `layout` and its values are within half of that
  // state's own step (the largest change of a prescribed DoF from the last
  // state recorded before it with the same set at another placement) of
  // `config`'s, or within 1e-9 of them (the first state of a set, such as
  // the mount from the layout, must match exactly). The nearest qualifying
  // state is returned (the later of equally near ones: a re-solve at the
  // same placement), the search ending once the states move away again
  // after it (so a cycle's unloading, at the loading's placements, is not
  // taken for its loading).
  int find(const DofLayout& layout, const Eigen::VectorXd& config, int from) const;

  const Eigen::VectorXd& config(int i) const { return states_[static_cast<size_t>(i)].config; }
  int size() const { return static_cast<int>(states_.size()); }

 private:
  struct State {
    Eigen::VectorXd config;
    std::uint64_t prescribed_set = 0;  // hash of the prescribed indices
    double step = 0;                   // see find()
  };
  std::vector<State> states_;
};

}  // namespace knitcal
