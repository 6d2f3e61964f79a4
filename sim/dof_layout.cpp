#include "sim/dof_layout.hpp"

#include <string>

#include "sim/configuration.hpp"
#include "sim/errors.hpp"

namespace knitcal {

DofLayout::DofLayout(const Topology& topology, const Effects& effects) {
  const int n = static_cast<int>(topology.nodes.size());
  kind_.assign(static_cast<size_t>(kNodeStride) * n, DofKind::Absent);
  for (int i = 0; i < n; ++i) {
    for (int k = 0; k < 3; ++k) kind_[x_index(i) + k] = DofKind::Free;
    const ContactNode& node = topology.nodes[i];
    for (int slot = 0; slot < 2; ++slot) {
      if (node.pass[slot] < 0) continue;  // no such pass: absent
      // A single-pass node's arc coordinate has nothing to slide against.
      const bool slides = effects.sliding && node.two_pass();
      kind_[arc_index(i, slot)] = slides ? DofKind::Free : DofKind::Fixed;
    }
  }
  for (const Visit& v : topology.tied)
    if (kind_[arc_index(v.node, v.slot)] != DofKind::Absent)
      kind_[arc_index(v.node, v.slot)] = DofKind::Fixed;
  renumber();
}

void DofLayout::renumber() {
  free_.assign(kind_.size(), -1);
  free_to_full_.clear();
  num_prescribed_ = 0;
  for (size_t i = 0; i < kind_.size(); ++i) {
    if (kind_[i] == DofKind::Free) {
      free_[i] = static_cast<int>(free_to_full_.size());
      free_to_full_.push_back(static_cast<int>(i));
    } else if (kind_[i] == DofKind::Prescribed) {
      ++num_prescribed_;
    }
  }
  num_free_ = static_cast<int>(free_to_full_.size());
}

void DofLayout::prescribe(int full_index) {
  if (full_index < 0 || full_index >= full_size() || !is_dof(full_index))
    throw InputError("prescribe: entry " + std::to_string(full_index) + " is not a DoF");
  kind_[full_index] = DofKind::Prescribed;
  renumber();
}

void DofLayout::prescribe_node(int node) { prescribe_nodes({node}); }

void DofLayout::prescribe_nodes(const std::vector<int>& nodes) {
  for (int node : nodes) {
    if (node < 0 || node >= num_nodes())
      throw InputError("prescribe: node " + std::to_string(node) + " out of range");
    for (int k = 0; k < kNodeStride; ++k)
      if (kind_[kNodeStride * node + k] == DofKind::Free)
        kind_[kNodeStride * node + k] = DofKind::Prescribed;
  }
  renumber();
}

void DofLayout::release(int full_index) {
  if (full_index < 0 || full_index >= full_size() || kind_[full_index] != DofKind::Prescribed)
    throw InputError("release: entry " + std::to_string(full_index) + " is not prescribed");
  kind_[full_index] = DofKind::Free;
  renumber();
}

Eigen::VectorXd DofLayout::gather(const Eigen::VectorXd& config) const {
  Eigen::VectorXd q(num_free_);
  for (int i = 0; i < num_free_; ++i) q[i] = config[free_to_full_[i]];
  return q;
}

void DofLayout::scatter(const Eigen::VectorXd& free_values, Eigen::VectorXd& config) const {
  for (int i = 0; i < num_free_; ++i) config[free_to_full_[i]] = free_values[i];
}

}  // namespace knitcal
