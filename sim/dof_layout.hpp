#pragma once
// Which entries of the full configuration are DoFs, built from the topology
// and the active effects (MODEL.md §1, §5): a two-pass node has 5 DoFs with
// sliding on and 3 with it off; a single-pass node has 3 (its arc coordinate
// is tied); tied yarn ends lose their arc coordinate. Any DoF can be
// prescribed (clamps): it stays a DoF of the model but leaves the solve.
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "sim/effects.hpp"
#include "sim/topology.hpp"

namespace knitcal {

enum class DofKind : std::uint8_t { Absent, Fixed, Prescribed, Free };

class DofLayout {
 public:
  DofLayout() = default;
  DofLayout(const Topology& topology, const Effects& effects);

  int num_nodes() const { return static_cast<int>(kind_.size()) / 5; }
  int full_size() const { return static_cast<int>(kind_.size()); }
  // DoFs of the model (free + prescribed).
  int num_dofs() const { return num_free_ + num_prescribed_; }
  int num_free() const { return num_free_; }
  int num_prescribed() const { return num_prescribed_; }

  DofKind kind(int full_index) const { return kind_[full_index]; }
  bool is_dof(int full_index) const {
    return kind_[full_index] == DofKind::Free || kind_[full_index] == DofKind::Prescribed;
  }
  // Index in the free DoF vector, or −1.
  int free_index(int full_index) const { return free_[full_index]; }
  const std::vector<int>& free_to_full() const { return free_to_full_; }

  // Prescribe a DoF (throws InputError if the entry is not a DoF) or a whole
  // node (every DoF it has). Free indices are renumbered.
  void prescribe(int full_index);
  void prescribe_node(int node);
  void prescribe_nodes(const std::vector<int>& nodes);
  void release(int full_index);

  Eigen::VectorXd gather(const Eigen::VectorXd& config) const;
  void scatter(const Eigen::VectorXd& free_values, Eigen::VectorXd& config) const;

 private:
  void renumber();
  std::vector<DofKind> kind_;
  std::vector<int> free_;
  std::vector<int> free_to_full_;
  int num_free_ = 0, num_prescribed_ = 0;
};

}  // namespace knitcal
