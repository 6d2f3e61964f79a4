#pragma once
// Scenes the `knitcal simulate` command runs (and tests reuse).
//  relax: a free swatch, no gravity, solved statically to equilibrium;
//  hang:  the top (bind-off) row pinned, gravity on, integrated dynamically.
#include <string>
#include <vector>

#include <Eigen/Core>

#include "sim/effects.hpp"
#include "sim/model.hpp"

namespace knitcal {

enum class Scene { Relax, Hang };

Scene parse_scene(const std::string& name, const std::string& source, const std::string& key);
std::string to_string(Scene scene);

// The effects a scene needs: relax — everything but gravity, inertia,
// damping and friction (the yarn may redistribute freely); hang — all.
Effects scene_effects(Scene scene);

// The head nodes of every loop in a course (course −1 = the top course).
std::vector<int> course_nodes(const Topology& topology, int course);

// Width (x), height (y) and thickness (z) of the bounding box of the nodes, m.
Vec3 extent(const Eigen::VectorXd& config, int num_nodes);

// Extent of the loops' centroids: the size of the fabric without its edges'
// yarn loops, the quantity shrinkage is measured on.
Vec3 loop_grid_extent(const Topology& topology, const Eigen::VectorXd& config);

}  // namespace knitcal
