#pragma once
// Yarn–yarn contact between yarn segments (an extension beyond the paper's
// model, off unless the material's yarn_contact_stiffness_N is > 0).
//
// The paper's persistent stitch contacts and loop contact keep yarns apart
// only at the stitches and along a pass; elsewhere centrelines may pass
// through each other (measured on the 5 × 5 acrylic-garter swatch: README,
// *Open findings*). This term adds the penalty of energies/yarn_contact.hpp
// between pairs of segments that come closer than the contact distance D:
//  * Pairs: segments that share no node and are not joined through a third
//    segment (one sharing a node with each: the neighbours at a stitch or
//    along a pass, which stitch length, loop contact and bending govern).
//  * D = min(2R, the pair's distance in the layout), as loop contact does
//    for its distance: the term is inactive in the layout, a layout that
//    already overlaps is not pushed apart, and an overlap cannot deepen.
//  * Candidate pairs (closer than D + R) are found with a uniform grid at
//    the start of every static solve and time step and held fixed during it,
//    so that Newton sees one smooth energy; a pair that closes from farther
//    than R within one solve is caught at the next. A changed pair set
//    rebuilds the Hessian pattern (Simulator::layout_changed).
#include <array>
#include <vector>

#include <Eigen/Core>

#include "sim/energies/yarn_contact.hpp"
#include "sim/topology.hpp"
#include "sim/types.hpp"

namespace knitcal {

struct Model;

// For every segment, the sorted nodes of itself and of the segments sharing
// a node with it: a segment whose node is among them is not a pair with it.
std::vector<std::vector<int>> yarn_contact_neighbourhoods(const Topology& topology);

// Segment pairs (i < j, indices into topology.segments) that may touch:
// eligible as above and within `reach` of each other in `config`. Needs a
// model with yarn contact on (it uses Model::yarn_contact_near).
std::vector<std::array<int, 2>> yarn_contact_candidates(const Model& model, const Eigen::VectorXd& config,
                                                        double reach);

// Distance between the centrelines of segment pair `pair` in `config`, and
// the pair's contact distance D = min(2R, that distance in the layout).
double pair_distance(const Model& model, const Eigen::VectorXd& config, const std::array<int, 2>& pair);
double pair_contact_distance(const Model& model, const std::array<int, 2>& pair);

// Over the candidate pairs within `reach` in `config` whose contact distance
// is not degenerate (> 1e-3 · 2R): how many, and the smallest ratio of
// distance to contact distance (< 1: a pair overlaps; 1e9 with no pair).
struct ClosestContact {
  double ratio = 1e9;
  int pairs = 0;
};
ClosestContact closest_contact(const Model& model, const Eigen::VectorXd& config, double reach);

// Refreshes the yarn-contact term's pairs from `config`; returns whether the
// set changed (then the caller must rebuild the assembler's pattern). No-op
// (false) when the term is off.
bool update_yarn_contacts(Model& model, const Eigen::VectorXd& config);

}  // namespace knitcal
