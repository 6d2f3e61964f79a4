#include "sim/yarn_contact.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <unordered_map>

#include "sim/configuration.hpp"
#include "sim/model.hpp"

namespace knitcal {

using energies::segment_distance;

std::vector<std::vector<int>> yarn_contact_neighbourhoods(const Topology& topology) {
  const std::vector<Segment>& segs = topology.segments;
  const int n = static_cast<int>(segs.size());
  std::unordered_map<int, std::vector<int>> node_segments;
  for (int i = 0; i < n; ++i) {
    node_segments[segs[i].a.node].push_back(i);
    node_segments[segs[i].b.node].push_back(i);
  }
  std::vector<std::vector<int>> near(n);
  for (int i = 0; i < n; ++i) {
    for (int node : {segs[i].a.node, segs[i].b.node})
      for (int k : node_segments[node]) {
        near[i].push_back(segs[k].a.node);
        near[i].push_back(segs[k].b.node);
      }
    std::sort(near[i].begin(), near[i].end());
    near[i].erase(std::unique(near[i].begin(), near[i].end()), near[i].end());
  }
  return near;
}

std::vector<std::array<int, 2>> yarn_contact_candidates(const Model& model, const Eigen::VectorXd& config,
                                                        double reach) {
  const std::vector<Segment>& segs = model.topology().segments;
  const int n = static_cast<int>(segs.size());
  const std::vector<std::vector<int>>& near = model.yarn_contact_near;
  if (static_cast<int>(near.size()) != n)
    throw std::logic_error("yarn_contact_candidates: the model has no yarn contact");
  auto eligible = [&](int i, int j) {
    return !std::binary_search(near[i].begin(), near[i].end(), segs[j].a.node) &&
           !std::binary_search(near[i].begin(), near[i].end(), segs[j].b.node);
  };

  // Uniform grid of cell size `reach`; each segment goes into every cell its
  // bounding box (grown by reach / 2) touches.
  const double h = reach;
  auto cell = [&](double x) { return static_cast<std::int64_t>(std::floor(x / h)); };
  auto key = [](std::int64_t x, std::int64_t y, std::int64_t z) {
    return (x & 0x1fffff) | ((y & 0x1fffff) << 21) | ((z & 0x1fffff) << 42);
  };
  std::unordered_map<std::int64_t, std::vector<int>> grid;
  for (int i = 0; i < n; ++i) {
    const Vec3 p = node_position(config, segs[i].a.node), q = node_position(config, segs[i].b.node);
    const Vec3 lo = p.cwiseMin(q).array() - 0.5 * reach, hi = p.cwiseMax(q).array() + 0.5 * reach;
    for (std::int64_t x = cell(lo.x()); x <= cell(hi.x()); ++x)
      for (std::int64_t y = cell(lo.y()); y <= cell(hi.y()); ++y)
        for (std::int64_t z = cell(lo.z()); z <= cell(hi.z()); ++z) grid[key(x, y, z)].push_back(i);
  }
  std::vector<std::array<int, 2>> pairs;
  for (const auto& [k, members] : grid)
    for (size_t u = 0; u < members.size(); ++u)
      for (size_t v = u + 1; v < members.size(); ++v) {
        const int i = std::min(members[u], members[v]), j = std::max(members[u], members[v]);
        if (i != j && eligible(i, j)) pairs.push_back({i, j});
      }
  std::sort(pairs.begin(), pairs.end());
  pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
  std::vector<std::array<int, 2>> close;
  for (const auto& pr : pairs)
    if (pair_distance(model, config, pr) < reach) close.push_back(pr);
  return close;
}

double pair_distance(const Model& model, const Eigen::VectorXd& config, const std::array<int, 2>& pair) {
  const Segment &a = model.topology().segments[pair[0]], &b = model.topology().segments[pair[1]];
  return segment_distance(node_position(config, a.a.node), node_position(config, a.b.node),
                          node_position(config, b.a.node), node_position(config, b.b.node));
}

double pair_contact_distance(const Model& model, const std::array<int, 2>& pair) {
  return std::min(2 * model.swatch.spec.yarn_radius_m, pair_distance(model, model.swatch.config, pair));
}

ClosestContact closest_contact(const Model& model, const Eigen::VectorXd& config, double reach) {
  const double two_r = 2 * model.swatch.spec.yarn_radius_m;
  ClosestContact out;
  for (const auto& pr : yarn_contact_candidates(model, config, reach)) {
    const double d0 = pair_contact_distance(model, pr);
    if (!(d0 > 1e-3 * two_r)) continue;
    out.ratio = std::min(out.ratio, pair_distance(model, config, pr) / d0);
    ++out.pairs;
  }
  return out;
}

bool update_yarn_contacts(Model& model, const Eigen::VectorXd& config) {
  if (!model.yarn_contact) return false;
  const double two_r = 2 * model.swatch.spec.yarn_radius_m;
  std::vector<std::array<int, 2>> pairs = yarn_contact_candidates(model, config, 1.5 * two_r);
  if (pairs == model.yarn_contact_pairs) return false;
  const std::vector<Segment>& segs = model.topology().segments;
  YarnContactTerm& term = *model.yarn_contact;
  term.clear();
  for (const auto& pr : pairs) {
    const double d = pair_contact_distance(model, pr);
    if (!(d > 1e-3 * two_r)) continue;  // coincident in the layout: no distance to keep
    const Segment &a = segs[pr[0]], &b = segs[pr[1]];
    std::array<int, 12> st;
    int k = 0;
    for (int node : {a.a.node, a.b.node, b.a.node, b.b.node})
      for (int c = 0; c < 3; ++c) st[k++] = x_index(node) + c;
    term.add(st, {model.material.yarn_contact_stiffness_N, d});
  }
  model.yarn_contact_pairs = std::move(pairs);
  return true;
}

}  // namespace knitcal
