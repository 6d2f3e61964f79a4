#pragma once
// Coulomb friction on sliding with anchored springs (MODEL.md §3): anchors
// are held during a solve; after it, where |k_f (s − s̄)| > μ N the anchor
// moves so that |k_f (s − s̄)| = μ N. N, the normal compression at a node,
// is estimated from the bending, wrapping and stretch forces on the node
// projected on its contact normal (the normal of the plane fitted to the
// incident segments), clamped at 0.
#include <vector>

#include <Eigen/Core>

#include "sim/assembler.hpp"
#include "sim/model.hpp"

namespace knitcal {

// Normal compression per node (N), from the forces that pass u's terms and
// the wrapping terms exert on it (at equilibrium pass v's are equal and
// opposite). Nodes on one pass get 0.
std::vector<double> normal_compression(const Model& model, const Eigen::VectorXd& config);

struct AnchorUpdate {
  int moved = 0;             // anchors that slipped
  double max_change = 0;     // m
};

// The consistent scheme (SimulatorOptions::consistent_friction): each
// anchor's slip radius becomes μN/k_f for the coming solve, so that the solve
// itself finds stick or slip (energies/friction.hpp); hold_anchors() puts the
// radii back to ∞ (anchors held, the paper's scheme).
void set_slip_radii(Model& model, const std::vector<double>& normal_force);
void hold_anchors(Model& model);

// Projects the friction anchors given the normal compressions.
AnchorUpdate project_anchors(Model& model, const Eigen::VectorXd& config,
                             const std::vector<double>& normal_force);

}  // namespace knitcal
