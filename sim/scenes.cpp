#include "sim/scenes.hpp"

#include <algorithm>
#include <limits>

#include "sim/configuration.hpp"
#include "sim/errors.hpp"

namespace knitcal {

Scene parse_scene(const std::string& name, const std::string& source, const std::string& key) {
  if (name == "relax") return Scene::Relax;
  if (name == "hang") return Scene::Hang;
  throw ConfigError(source, key, name, "unknown scene; known: relax, hang");
}

std::string to_string(Scene scene) { return scene == Scene::Relax ? "relax" : "hang"; }

Effects scene_effects(Scene scene) {
  Effects e = Effects::all();
  if (scene == Scene::Relax) e.apply("-gravity,-inertia,-friction");
  return e;
}

std::vector<int> course_nodes(const Topology& t, int course) {
  if (course < 0) course += t.courses;
  std::vector<int> out;
  for (int c = 0; c < t.wales; ++c)
    for (int k : t.loops[t.loop_index(course, c)].head) out.push_back(k);
  return out;
}

Vec3 extent(const Eigen::VectorXd& config, int num_nodes) {
  Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (int i = 0; i < num_nodes; ++i) {
    lo = lo.cwiseMin(node_position(config, i));
    hi = hi.cwiseMax(node_position(config, i));
  }
  return hi - lo;
}

Vec3 loop_grid_extent(const Topology& t, const Eigen::VectorXd& config) {
  Vec3 lo = Vec3::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  for (const Loop& l : t.loops) {
    Vec3 c = Vec3::Zero();
    for (int k : l.head) c += node_position(config, k);
    c /= 4;
    lo = lo.cwiseMin(c);
    hi = hi.cwiseMax(c);
  }
  return hi - lo;
}

}  // namespace knitcal
