#pragma once
// An energy term family: many instances of one pure stencil function, each
// with the full-configuration indices of its local DoFs and its parameters.
// The assembler binds a family to a DoF layout once (free indices, Hessian
// offsets), then evaluates it any number of times without allocation.
#include <array>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Eigenvalues>

#include "sim/configuration.hpp"
#include "sim/dof_layout.hpp"
#include "sim/types.hpp"

namespace knitcal {

// Where the Hessian lives: the values of a fixed lower-triangular pattern.
struct HessianSink {
  double* values = nullptr;
};

class EnergyTerm {
 public:
  virtual ~EnergyTerm() = default;
  virtual const std::string& name() const = 0;
  virtual int stencil_size() const = 0;
  virtual size_t size() const = 0;  // number of instances
  // Free indices of instance i's local DoFs (−1 for non-free), for the pattern.
  virtual void free_indices(size_t i, std::vector<int>& out) const = 0;
  // Nodes touched by instance i (for block counts).
  virtual void nodes(size_t i, std::vector<int>& out) const = 0;
  virtual void bind(const DofLayout& layout) = 0;
  // Offsets of instance-local pairs into the pattern's value array; called by
  // the assembler once the pattern exists. `locate(row, col)` (row ≥ col)
  // returns the value index.
  virtual void bind_hessian(const std::function<int(int, int)>& locate) = 0;
  // Adds this family's energy (returned), gradient (w.r.t. free DoFs) and
  // Hessian. With project_psd each local Hessian is projected onto the PSD
  // cone first (per-term projection, MODEL.md §4).
  virtual double evaluate(const Eigen::VectorXd& config, Need need, Eigen::VectorXd* gradient,
                          HessianSink* hessian, bool project_psd) const = 0;
  // Adds (∇²V · direction) to `out` on the free rows, with `direction` given
  // over the full configuration (so prescribed entries count): the coupling of
  // free DoFs to moving clamps.
  virtual void hessian_product(const Eigen::VectorXd& config, const Eigen::VectorXd& direction,
                               Eigen::VectorXd& out, bool project_psd) const = 0;
  // Adds (∇²V · direction) to `out` on EVERY configuration row (exact
  // Hessian): how a clamp's reaction changes when DoFs move, for the
  // implicit-function sensitivities of protocol curves.
  virtual void add_full_hessian_product(const Eigen::VectorXd& config, const Eigen::VectorXd& direction,
                                        Eigen::VectorXd& out) const = 0;
  // Adds the gradient with respect to EVERY configuration entry (free,
  // prescribed and fixed) to `full` (size of the configuration): the
  // internal forces on clamped DoFs, from which protocols read reactions.
  virtual void add_full_gradient(const Eigen::VectorXd& config, Eigen::VectorXd& full) const = 0;
};

// Projects a symmetric matrix onto the PSD cone (clamps negative eigenvalues).
// The small fixed-size products here and in Reduction are lazy
// (coefficient-wise) products: for sizes whose rows + columns + depth reach
// 20, Eigen otherwise takes its blocked GEMM path, whose packing costs more
// than it saves (perf on `knitcal bench step --loops 1000`: its kernel took
// 4.4 % of the cycles, none after).
template <int N>
Mat<N> project_psd(const Mat<N>& h) {
  // A positive definite matrix is its own projection, and a Cholesky
  // factorisation (N³/6 flops) tells it far more cheaply than the
  // eigendecomposition (README, "Simulating").
  if (Eigen::LLT<Mat<N>>(h).info() == Eigen::Success) return h;
  Eigen::SelfAdjointEigenSolver<Mat<N>> eig(h);
  Vec<N> d = eig.eigenvalues();
  if (d.minCoeff() >= 0) return h;
  d = d.cwiseMax(0.0);
  const Mat<N> vd = eig.eigenvectors() * d.asDiagonal();
  return vd.lazyProduct(eig.eigenvectors().transpose());
}

// A term whose energy depends on its N local DoFs only through R linear
// combinations z = J q (differences of positions, material lengths) has
// H = Jᵀ F J with F the R×R Hessian in z. Projecting F instead of H
// (H⁺ = Jᵀ F⁺ J, F = G J H Jᵀ G with G = (J Jᵀ)⁻¹) gives a PSD matrix that
// equals H wherever F is PSD, at the cost of an R×R eigendecomposition.
template <int N, int R>
struct Reduction {
  Eigen::Matrix<double, R, N> J;
  Eigen::Matrix<double, R, R> G;
  explicit Reduction(const Eigen::Matrix<double, R, N>& j)
      : J(j), G((j * j.transpose()).inverse()) {}
  Mat<N> project(const Mat<N>& h) const {
    const Eigen::Matrix<double, R, N> jh = J.lazyProduct(h);
    const Mat<R> jhj = jh.lazyProduct(J.transpose());
    const Mat<R> gjhj = G.lazyProduct(jhj);
    const Mat<R> f = gjhj.lazyProduct(G);
    const Mat<R> fs = 0.5 * (f + f.transpose());
    const Eigen::Matrix<double, N, R> jtf = J.transpose().lazyProduct(project_psd<R>(fs));
    return jtf.lazyProduct(J);
  }
};

template <int N, class Params, int R = N>
class StencilTerm final : public EnergyTerm {
 public:
  using Fn = LocalEnergy<N> (*)(const Vec<N>&, const Params&, Need);

  StencilTerm(std::string name, Fn fn) : name_(std::move(name)), fn_(fn) {}
  StencilTerm(std::string name, Fn fn, const Eigen::Matrix<double, R, N>& reduction)
      : name_(std::move(name)), fn_(fn), reduction_(std::make_shared<Reduction<N, R>>(reduction)) {}

  Mat<N> projected(const Mat<N>& h) const {
    return reduction_ ? reduction_->project(h) : project_psd<N>(h);
  }

  void add(const std::array<int, N>& full, const Params& p) {
    full_.push_back(full);
    params_.push_back(p);
  }
  // Removes every instance (a family whose instances change between solves,
  // such as yarn contact's candidate pairs); bind() must follow.
  void clear() {
    full_.clear();
    params_.clear();
    free_.clear();
    offsets_.clear();
  }
  const std::vector<std::array<int, N>>& stencils() const { return full_; }
  std::vector<Params>& params() { return params_; }
  const std::vector<Params>& params() const { return params_; }

  const std::string& name() const override { return name_; }
  int stencil_size() const override { return N; }
  size_t size() const override { return full_.size(); }

  void free_indices(size_t i, std::vector<int>& out) const override {
    out.assign(free_[i].begin(), free_[i].end());
  }
  void nodes(size_t i, std::vector<int>& out) const override {
    out.clear();
    for (int f : full_[i]) out.push_back(node_of_index(f));
  }

  void bind(const DofLayout& layout) override {
    free_.resize(full_.size());
    for (size_t i = 0; i < full_.size(); ++i)
      for (int k = 0; k < N; ++k) free_[i][k] = layout.free_index(full_[i][k]);
    offsets_.clear();
  }

  void bind_hessian(const std::function<int(int, int)>& locate) override {
    offsets_.assign(full_.size() * N * N, -1);
    for (size_t i = 0; i < full_.size(); ++i)
      for (int a = 0; a < N; ++a)
        for (int b = 0; b < N; ++b) {
          const int fa = free_[i][a], fb = free_[i][b];
          // Each global lower entry is filled from exactly one local pair.
          if (fa < 0 || fb < 0 || fa < fb) continue;
          offsets_[(i * N + a) * N + b] = locate(fa, fb);
        }
  }

  double evaluate(const Eigen::VectorXd& config, Need need, Eigen::VectorXd* gradient,
                  HessianSink* hessian, bool project) const override {
    // Instances run in parallel; the gradient is summed per thread and the
    // Hessian scattered with atomic adds (two threads rarely hit one entry).
    const long count = static_cast<long>(full_.size());
    const bool want_g = need >= Need::Gradient && gradient;
    const bool want_h = need >= Need::Hessian && hessian;
    double total = 0;
#pragma omp parallel reduction(+ : total) if (count > 2000)
    {
      Eigen::VectorXd local_g;
      if (want_g) local_g.setZero(gradient->size());
      Vec<N> q;
#pragma omp for schedule(static)
      for (long i = 0; i < count; ++i) {
        for (int k = 0; k < N; ++k) q[k] = config[full_[i][k]];
        const LocalEnergy<N> e = fn_(q, params_[i], need);
        total += e.value;
        if (want_g)
          for (int k = 0; k < N; ++k)
            if (free_[i][k] >= 0) local_g[free_[i][k]] += e.gradient[k];
        // An instance out of contact has H = 0 exactly: nothing to project
        // or scatter (yarn contact's candidate pairs, inactive loop contacts).
        if (want_h && !e.hessian.isZero(0.0)) {
          const Mat<N> h = project ? projected(e.hessian) : e.hessian;
          const int* off = &offsets_[static_cast<size_t>(i) * N * N];
          for (int a = 0; a < N; ++a)
            for (int b = 0; b < N; ++b)
              if (off[a * N + b] >= 0) {
#pragma omp atomic
                hessian->values[off[a * N + b]] += h(a, b);
              }
        }
      }
      if (want_g) {
#pragma omp critical(knitcal_gradient_sum)
        *gradient += local_g;
      }
    }
    return total;
  }

  void add_full_gradient(const Eigen::VectorXd& config, Eigen::VectorXd& full) const override {
    Vec<N> q;
    for (size_t i = 0; i < full_.size(); ++i) {
      for (int k = 0; k < N; ++k) q[k] = config[full_[i][k]];
      const LocalEnergy<N> e = fn_(q, params_[i], Need::Gradient);
      for (int k = 0; k < N; ++k) full[full_[i][k]] += e.gradient[k];
    }
  }

  void hessian_product(const Eigen::VectorXd& config, const Eigen::VectorXd& direction,
                       Eigen::VectorXd& out, bool project) const override {
    for_each_product(config, direction, project, [&](size_t i, const Vec<N>& hd) {
      for (int k = 0; k < N; ++k)
        if (free_[i][k] >= 0) out[free_[i][k]] += hd[k];
    });
  }

  void add_full_hessian_product(const Eigen::VectorXd& config, const Eigen::VectorXd& direction,
                                Eigen::VectorXd& out) const override {
    for_each_product(config, direction, false, [&](size_t i, const Vec<N>& hd) {
      for (int k = 0; k < N; ++k) out[full_[i][k]] += hd[k];
    });
  }

 private:
  // Calls add(i, H_i d_i) for every instance i that `direction` touches.
  template <class Add>
  void for_each_product(const Eigen::VectorXd& config, const Eigen::VectorXd& direction, bool project,
                        Add&& add) const {
    Vec<N> q, d;
    for (size_t i = 0; i < full_.size(); ++i) {
      bool any = false;
      for (int k = 0; k < N; ++k) {
        d[k] = direction[full_[i][k]];
        any = any || d[k] != 0;
      }
      if (!any) continue;
      for (int k = 0; k < N; ++k) q[k] = config[full_[i][k]];
      const LocalEnergy<N> e = fn_(q, params_[i], Need::Hessian);
      add(i, Vec<N>((project ? projected(e.hessian) : e.hessian) * d));
    }
  }

  std::string name_;
  Fn fn_;
  std::vector<std::array<int, N>> full_;
  std::vector<Params> params_;
  std::vector<std::array<int, N>> free_;
  std::vector<int> offsets_;
  std::shared_ptr<const Reduction<N, R>> reduction_;
};

}  // namespace knitcal
