#pragma once
// The full configuration vector: 5 entries per contact node, [x y z u v],
// node-major (so the Hessian has 5×5 node blocks). Entries that are not
// DoFs (a single-pass node's v, tied arc coordinates, arc coordinates with
// sliding off) stay in the vector as constants; the DofLayout says which
// entries are free.
#include <Eigen/Core>

#include "sim/types.hpp"

namespace knitcal {

constexpr int kNodeStride = 5;
inline int x_index(int node) { return kNodeStride * node; }
inline int arc_index(int node, int slot) { return kNodeStride * node + 3 + slot; }
inline int node_of_index(int full_index) { return full_index / kNodeStride; }

inline Vec3 node_position(const Eigen::VectorXd& config, int node) {
  return config.segment<3>(x_index(node));
}
inline double arc_coordinate(const Eigen::VectorXd& config, int node, int slot) {
  return config[arc_index(node, slot)];
}

}  // namespace knitcal
