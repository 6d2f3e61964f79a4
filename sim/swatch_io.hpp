#pragma once
// Writes a model (topology, initial state, parameters, effects, DoF layout)
// into an HDF5 result file, and the swatch summary the `knitcal swatch`
// command prints.
#include <string>

#include <Eigen/Core>

#include "sim/assembler.hpp"
#include "sim/hdf5_io.hpp"
#include "sim/model.hpp"

namespace knitcal {

struct SwatchSummary {
  long long loops = 0, nodes = 0, two_pass_nodes = 0, dofs = 0, free_dofs = 0, segments = 0,
            stitch_contacts = 0, wrapping_pairs = 0, hessian_nonzero_blocks = 0,
            hessian_nonzeros = 0;
  int max_blocks_per_row = 0;
  std::string to_json() const;
  std::string to_text() const;
};

SwatchSummary summarize(const Model& model, const Assembler& assembler);

// Groups /topology, /state (x, s at `config`), /parameters, /effects, /dofs.
// `effective_config` (TOML text of swatch + material + effects) is written as
// the root attribute "config".
void write_model(h5::File& file, const Model& model, const Eigen::VectorXd& config,
                 const std::string& effective_config);

// The TOML text of a model's swatch, material and effects.
std::string effective_config_toml(const Model& model);

}  // namespace knitcal
