#include "sim/solve_guide.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

namespace knitcal {

namespace {

constexpr int kWindow = 64;          // states searched past the last one used
constexpr double kExactMatch = 1e-9;  // m (or m of arc): "the same placement"

std::vector<int> prescribed_indices(const DofLayout& layout) {
  std::vector<int> out;
  for (int i = 0; i < layout.full_size(); ++i)
    if (layout.kind(i) == DofKind::Prescribed) out.push_back(i);
  return out;
}

std::uint64_t hash_of(const std::vector<int>& indices) {
  std::uint64_t h = 1469598103934665603ull;  // FNV-1a
  for (int i : indices) {
    h ^= static_cast<std::uint64_t>(i);
    h *= 1099511628211ull;
  }
  return h;
}

// Largest difference of a prescribed entry between two configurations.
double prescribed_distance(const std::vector<int>& prescribed, const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  double d = 0;
  for (int i : prescribed) d = std::max(d, std::abs(a[i] - b[i]));
  return d;
}

}  // namespace

void SolveGuide::record(const DofLayout& layout, const Eigen::VectorXd& config) {
  const std::vector<int> prescribed = prescribed_indices(layout);
  State s{config, hash_of(prescribed), std::numeric_limits<double>::infinity()};
  // The step from the last state at another placement (a re-solve at the
  // same placement, such as a shear's pre-tension correction, keeps it).
  for (auto it = states_.rbegin(); it != states_.rend(); ++it)
    if (it->prescribed_set == s.prescribed_set) {
      const double d = prescribed_distance(prescribed, config, it->config);
      if (d > kExactMatch) {
        s.step = d;
        break;
      }
    }
  states_.push_back(std::move(s));
}

int SolveGuide::find(const DofLayout& layout, const Eigen::VectorXd& config, int from) const {
  const std::vector<int> prescribed = prescribed_indices(layout);
  const std::uint64_t set = hash_of(prescribed);
  int best = -1;
  double best_d = std::numeric_limits<double>::infinity();
  const int end = std::min(size(), std::max(from, 0) + kWindow);
  for (int i = std::max(from, 0); i < end; ++i) {
    const State& s = states_[static_cast<size_t>(i)];
    if (s.prescribed_set != set || s.config.size() != config.size()) continue;
    const double d = prescribed_distance(prescribed, s.config, config);
    // The first nearest: past a qualifying state the path moves away and
    // may come back later on another branch (the unloading of a cycle).
    if (best >= 0 && d > best_d) break;
    const double allowed = std::isfinite(s.step) ? std::max(0.5 * s.step, kExactMatch) : kExactMatch;
    if (d <= allowed && d <= best_d) {  // a tie: the later state (a re-solve at the same placement)
      best = i;
      best_d = d;
    }
  }
  return best;
}

}  // namespace knitcal
