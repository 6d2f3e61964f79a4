#pragma once
// A simulation model: a built swatch, its material, the active effects, the
// DoF layout they imply, and the energy term families (only those the
// effects call for). This is what solvers, protocols and the fitter share.
#include <array>
#include <memory>
#include <string>
#include <vector>

#include "sim/dof_layout.hpp"
#include "sim/effects.hpp"
#include "sim/energies/bending.hpp"
#include "sim/energies/friction.hpp"
#include "sim/energies/gravity.hpp"
#include "sim/energies/loop_contact.hpp"
#include "sim/energies/stitch_length.hpp"
#include "sim/energies/stretch.hpp"
#include "sim/energies/yarn_contact.hpp"
#include "sim/energies/wrapping.hpp"
#include "sim/energy_term.hpp"
#include "sim/material.hpp"
#include "sim/swatch.hpp"

namespace knitcal {

using StretchTerm = StencilTerm<8, energies::StretchParams, 4>;
using GravityTerm = StencilTerm<8, energies::GravityParams>;
using BendingTerm = StencilTerm<11, energies::BendingParams, 7>;
using WrappingTerm = StencilTerm<12, energies::WrappingParams, 9>;
using StitchLengthTerm = StencilTerm<2, energies::StitchLengthParams>;
using LoopContactTerm = StencilTerm<2, energies::LoopContactParams>;
using FrictionTerm = StencilTerm<1, energies::FrictionParams>;
using YarnContactTerm = StencilTerm<12, energies::YarnContactParams, 9>;

struct Model {
  Swatch swatch;
  Material material;
  Effects effects;
  DofLayout layout;
  std::vector<std::unique_ptr<EnergyTerm>> terms;
  // Typed views of the families that later stages update (null when off).
  FrictionTerm* friction = nullptr;
  // Yarn–yarn contact (sim/yarn_contact.hpp; null unless the material's
  // stiffness is > 0) and its current segment pairs.
  YarnContactTerm* yarn_contact = nullptr;
  std::vector<std::array<int, 2>> yarn_contact_pairs;
  // Per segment, the nodes it cannot be paired with (fixed by the topology,
  // so found once: yarn_contact_neighbourhoods()).
  std::vector<std::vector<int>> yarn_contact_near;
  // The wrapping pairs of the swatch (with their rest-angle signs), computed
  // once from the layout.
  std::vector<WrappingPair> wrapping;
  // [x_a(3), s_a, x_b(3), s_b] full indices of every pass segment (mass matrix).
  std::vector<std::array<int, 8>> segment_stencils;

  const Topology& topology() const { return swatch.topology; }
  // Elastic + gravitational energy terms only (not the friction anchors).
  static bool is_elastic(const std::string& term_name) {
    return term_name != "friction" && term_name != "gravity";
  }
};

// The linear maps through which stretch, bending and wrapping see their local
// DoFs (energy_term.hpp, Reduction): exposed for tests.
Eigen::Matrix<double, 4, 8> stretch_reduction();
Eigen::Matrix<double, 7, 11> bending_reduction();
Eigen::Matrix<double, 9, 12> wrapping_reduction();
Eigen::Matrix<double, 9, 12> yarn_contact_reduction();

// Builds the model. Yarn stretch uses k_s = Y π R²; loop contact acts on
// every non-contact segment with d = min(2R, its layout material length), so
// that it is inactive in the layout and switches on when the segment shortens
// (contact segments are governed by the stitch-length term instead).
Model build_model(const Swatch& swatch, const Material& material, const Effects& effects);

// Rebuilds the term families after a change of material or effects, keeping
// the swatch, the configuration indices and any prescribed DoFs. Friction
// anchors restart at `config`'s arc coordinates.
void rebuild_terms(Model& model, const Eigen::VectorXd& config);

}  // namespace knitcal
