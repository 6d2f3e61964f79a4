#include "sim/assembler.hpp"

#include <algorithm>

#include "sim/configuration.hpp"
#include "sim/energies/mass.hpp"

namespace knitcal {

Assembler::Assembler(Model& model) : model_(model) { rebuild(); }

int Assembler::locate(int row, int col) const {
  const int* outer = hessian_.outerIndexPtr();
  const int* inner = hessian_.innerIndexPtr();
  const int* begin = inner + outer[col];
  const int* end = inner + outer[col + 1];
  const int* it = std::lower_bound(begin, end, row);
  return static_cast<int>(it - inner);
}

void Assembler::rebuild() {
  const DofLayout& layout = model_.layout;
  const int n = layout.num_free();
  for (auto& term : model_.terms) term->bind(layout);

  // Lower-triangle pattern: rows ≥ col per column, from every stencil.
  std::vector<std::vector<int>> rows(n);
  std::vector<std::vector<int>> node_adjacency(layout.num_nodes());
  std::vector<int> idx, nodes;
  auto add_stencil = [&](const std::vector<int>& free, const std::vector<int>& stencil_nodes) {
    for (size_t a = 0; a < free.size(); ++a) {
      if (free[a] < 0) continue;
      for (size_t b = 0; b < free.size(); ++b)
        if (free[b] >= 0 && free[a] >= free[b]) rows[free[b]].push_back(free[a]);
      for (size_t b = 0; b < free.size(); ++b)
        if (free[b] >= 0) node_adjacency[stencil_nodes[a]].push_back(stencil_nodes[b]);
    }
  };
  for (const auto& term : model_.terms)
    for (size_t i = 0; i < term->size(); ++i) {
      term->free_indices(i, idx);
      term->nodes(i, nodes);
      add_stencil(idx, nodes);
    }
  for (const auto& st : model_.segment_stencils) {
    idx.clear();
    nodes.clear();
    for (int f : st) {
      idx.push_back(layout.free_index(f));
      nodes.push_back(node_of_index(f));
    }
    add_stencil(idx, nodes);
  }
  // Every free DoF has its diagonal entry, even if no term touches it.
  for (int i = 0; i < n; ++i) rows[i].push_back(i);

  std::vector<int> outer(n + 1, 0);
  for (int c = 0; c < n; ++c) {
    auto& r = rows[c];
    std::sort(r.begin(), r.end());
    r.erase(std::unique(r.begin(), r.end()), r.end());
    outer[c + 1] = outer[c] + static_cast<int>(r.size());
  }
  hessian_ = Eigen::SparseMatrix<double>(n, n);
  hessian_.resizeNonZeros(outer[n]);
  std::copy(outer.begin(), outer.end(), hessian_.outerIndexPtr());
  for (int c = 0; c < n; ++c)
    std::copy(rows[c].begin(), rows[c].end(), hessian_.innerIndexPtr() + outer[c]);
  std::fill(hessian_.valuePtr(), hessian_.valuePtr() + outer[n], 0.0);
  rows.clear();
  rows.shrink_to_fit();

  const auto loc = [this](int r, int c) { return locate(r, c); };
  for (auto& term : model_.terms) term->bind_hessian(loc);

  mass_ = hessian_;
  mass_offsets_.assign(model_.segment_stencils.size(), {});
  for (size_t s = 0; s < model_.segment_stencils.size(); ++s)
    for (int a = 0; a < 8; ++a)
      for (int b = 0; b < 8; ++b) {
        const int fa = layout.free_index(model_.segment_stencils[s][a]);
        const int fb = layout.free_index(model_.segment_stencils[s][b]);
        mass_offsets_[s][a * 8 + b] = (fa < 0 || fb < 0 || fa < fb) ? -1 : locate(fa, fb);
      }

  nonzero_blocks_ = 0;
  max_blocks_per_row_ = 0;
  for (auto& adj : node_adjacency) {
    std::sort(adj.begin(), adj.end());
    adj.erase(std::unique(adj.begin(), adj.end()), adj.end());
    nonzero_blocks_ += static_cast<long long>(adj.size());
    max_blocks_per_row_ = std::max(max_blocks_per_row_, static_cast<int>(adj.size()));
  }
}

AssemblyResult Assembler::assemble(const Eigen::VectorXd& config, Need need,
                                   Eigen::VectorXd* gradient, bool project_psd,
                                   const std::function<bool(const std::string&)>& only) {
  AssemblyResult result;
  if (need >= Need::Gradient && gradient) gradient->setZero(model_.layout.num_free());
  HessianSink sink{hessian_.valuePtr()};
  if (need >= Need::Hessian)
    std::fill(hessian_.valuePtr(), hessian_.valuePtr() + hessian_.nonZeros(), 0.0);
  for (const auto& term : model_.terms) {
    if (only && !only(term->name())) continue;
    const double e = term->evaluate(config, need, gradient, &sink, project_psd);
    result.term_energy.emplace_back(term->name(), e);
    result.energy += e;
  }
  return result;
}

const Eigen::SparseMatrix<double>& Assembler::assemble_mass(const Eigen::VectorXd& config) {
  std::fill(mass_.valuePtr(), mass_.valuePtr() + mass_.nonZeros(), 0.0);
  double* values = mass_.valuePtr();
  Vec<8> q;
  for (size_t s = 0; s < model_.segment_stencils.size(); ++s) {
    for (int k = 0; k < 8; ++k) q[k] = config[model_.segment_stencils[s][k]];
    const Mat<8> m = energies::segment_mass(q, model_.material.linear_density_kg_per_m);
    for (int k = 0; k < 64; ++k)
      if (mass_offsets_[s][k] >= 0) values[mass_offsets_[s][k]] += m(k / 8, k % 8);
  }
  return mass_;
}

}  // namespace knitcal

namespace knitcal {

Eigen::VectorXd Assembler::full_gradient(const Eigen::VectorXd& config,
                                         const std::function<bool(const std::string&)>& only) const {
  Eigen::VectorXd full = Eigen::VectorXd::Zero(config.size());
  for (const auto& term : model_.terms)
    if (!only || only(term->name())) term->add_full_gradient(config, full);
  return full;
}

Eigen::VectorXd Assembler::hessian_product(const Eigen::VectorXd& config,
                                           const Eigen::VectorXd& direction, bool project_psd,
                                           const std::function<bool(const std::string&)>& only) const {
  Eigen::VectorXd out = Eigen::VectorXd::Zero(model_.layout.num_free());
  for (const auto& term : model_.terms)
    if (!only || only(term->name())) term->hessian_product(config, direction, out, project_psd);
  return out;
}

Eigen::VectorXd Assembler::full_hessian_product(const Eigen::VectorXd& config,
                                                const Eigen::VectorXd& direction,
                                                const std::function<bool(const std::string&)>& only) const {
  Eigen::VectorXd out = Eigen::VectorXd::Zero(config.size());
  for (const auto& term : model_.terms)
    if (!only || only(term->name())) term->add_full_hessian_product(config, direction, out);
  return out;
}

Eigen::VectorXd Assembler::mass_product(const Eigen::VectorXd& config,
                                        const Eigen::VectorXd& direction) const {
  Eigen::VectorXd out = Eigen::VectorXd::Zero(model_.layout.num_free());
  Vec<8> q, d;
  for (const auto& st : model_.segment_stencils) {
    bool any = false;
    for (int k = 0; k < 8; ++k) {
      d[k] = direction[st[k]];
      any = any || d[k] != 0;
    }
    if (!any) continue;
    for (int k = 0; k < 8; ++k) q[k] = config[st[k]];
    const Vec<8> md = energies::segment_mass(q, model_.material.linear_density_kg_per_m) * d;
    for (int k = 0; k < 8; ++k) {
      const int f = model_.layout.free_index(st[k]);
      if (f >= 0) out[f] += md[k];
    }
  }
  return out;
}

}  // namespace knitcal
