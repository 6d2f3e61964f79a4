#pragma once
// Sums energy term families into a global energy, gradient and sparse
// Hessian over the free DoFs of a model. The sparsity pattern (lower
// triangle, column-major, the layout CHOLMOD takes) is built once per
// topology and DoF layout; assembly refills its values in place.
#include <functional>
#include <string>
#include <vector>

#include <Eigen/Sparse>

#include "sim/model.hpp"

namespace knitcal {

struct AssemblyResult {
  double energy = 0;
  std::vector<std::pair<std::string, double>> term_energy;
};

class Assembler {
 public:
  explicit Assembler(Model& model);

  // Rebinds to the model's current layout and terms (after prescribing DoFs
  // or rebuilding terms) and rebuilds the pattern.
  void rebuild();

  // Energy of all terms; gradient (size num_free) and Hessian values are
  // overwritten when requested.
  // `only`, when given, restricts assembly to the families it accepts.
  AssemblyResult assemble(const Eigen::VectorXd& config, Need need, Eigen::VectorXd* gradient,
                          bool project_psd = false,
                          const std::function<bool(const std::string&)>& only = {});
  // ∂V/∂(every configuration entry), size of the configuration; `only` as
  // in assemble(). The entries of prescribed DoFs are the forces a clamp
  // applies to hold them (reactions).
  Eigen::VectorXd full_gradient(const Eigen::VectorXd& config,
                                const std::function<bool(const std::string&)>& only = {}) const;
  // The Hessian from the last assemble() with Need::Hessian (lower triangle).
  const Eigen::SparseMatrix<double>& hessian() const { return hessian_; }
  // (∇²V · direction) on the free rows, `direction` over the full
  // configuration; `only` as in assemble().
  Eigen::VectorXd hessian_product(const Eigen::VectorXd& config, const Eigen::VectorXd& direction,
                                  bool project_psd,
                                  const std::function<bool(const std::string&)>& only = {}) const;
  // (∇²V · direction) on every configuration row, exact Hessian.
  Eigen::VectorXd full_hessian_product(const Eigen::VectorXd& config, const Eigen::VectorXd& direction,
                                       const std::function<bool(const std::string&)>& only = {}) const;
  // (M · direction) on the free rows, likewise.
  Eigen::VectorXd mass_product(const Eigen::VectorXd& config, const Eigen::VectorXd& direction) const;
  // The mass matrix (MODEL.md §4) at `config`, in the same pattern.
  const Eigen::SparseMatrix<double>& assemble_mass(const Eigen::VectorXd& config);

  // Node-block structure of the Hessian (both triangles, diagonal included),
  // over nodes that have free DoFs.
  long long nonzero_blocks() const { return nonzero_blocks_; }
  int max_blocks_per_row() const { return max_blocks_per_row_; }
  long long nonzeros_lower() const { return hessian_.nonZeros(); }

  const Model& model() const { return model_; }

 private:
  int locate(int row, int col) const;
  Model& model_;
  Eigen::SparseMatrix<double> hessian_, mass_;
  std::vector<std::array<int, 64>> mass_offsets_;
  long long nonzero_blocks_ = 0;
  int max_blocks_per_row_ = 0;
};

}  // namespace knitcal
