#pragma once
// Knit topology (MODEL.md §2): contact nodes, yarn passes, segments, stitch
// contacts, for a weft-knitted swatch of `courses` × `wales` loops.
//
// Course r is a separate yarn pass (its ends are tied, see below). Loop (r, c)
// owns four head nodes H1..H4 at the top of the loop; the legs of loop
// (r+1, c) pass through them. Along course r, inside column c, the pass
// visits  L_b, L_t (= H1, H2 of loop (r−1, c)), H1, H2, H3, H4,
// R_t, R_b (= H3, H4 of loop (r−1, c)), then a sinker segment to column c+1.
// Both passes traverse each contact segment (H1→H2, H3→H4) in the same
// direction.
//
// Boundaries, exactly:
//  * cast-on (course 0) has no loops below: it visits only its own heads,
//    H1..H4 per column (4 segments per loop instead of 8);
//  * bind-off (the top course) heads have no loop above: they are single-pass
//    nodes whose arc coordinate is tied (3 DoFs), since the yarn through them
//    has nothing to slide against;
//  * yarn ends: each course's first and last visit has its arc coordinate
//    tied (the end is fixed to that contact), so ends cannot pull through.
// Node count is exactly 4 per loop. With sliding on, DoFs are
//  20·N − 8·wales (bind-off nodes carry 3, not 5) − 2·courses (tied ends).
#include <array>
#include <cstdint>
#include <vector>

#include "sim/pattern.hpp"

namespace knitcal {

// Which arc coordinate of a node a pass uses: u (slot 0, the pass that owns
// the node as head) or v (slot 1, the pass whose leg runs through it).
enum Slot : int { kSlotU = 0, kSlotV = 1 };

struct Visit {
  int node = -1;
  int slot = kSlotU;
};

struct YarnPass {
  int course = 0;
  std::vector<Visit> visits;  // in yarn order
};

enum class HeadRole : int { H1 = 0, H2 = 1, H3 = 2, H4 = 3 };

struct ContactNode {
  int loop = -1;  // the loop whose head this node is
  HeadRole role = HeadRole::H1;
  std::array<int, 2> pass = {-1, -1};   // pass using slot u / slot v (−1: none)
  std::array<int, 2> visit = {-1, -1};  // index into that pass's visits
  bool two_pass() const { return pass[kSlotV] >= 0; }
};

struct Loop {
  int course = 0, wale = 0;
  Stitch stitch = Stitch::Knit;  // how this loop was pulled through the one below
  std::array<int, 4> head = {-1, -1, -1, -1};
};

// A straight piece of one yarn pass between consecutive visits. Contact
// segments (q0→q1 of a stitch contact) appear once per pass, each with its
// own material length.
struct Segment {
  int pass = -1;
  int visit = -1;  // the segment runs visits[visit] → visits[visit+1]
  Visit a, b;
  int stitch_contact = -1;  // ≥ 0 when this is a stitch contact's q0→q1
};

// One leg/head crossing: the head of loop (r, c) around a leg of loop
// (r+1, c), represented by its two contact nodes q0 → q1 (MODEL.md §2).
// The wrapping term uses two pairs of opposite segments (paper Fig. 6):
// (x4 = u-pass before q0, x3 = v-pass after q1) and
// (x2 = v-pass before q0, x5 = u-pass after q1); −1 where a pass ends.
struct StitchContact {
  int q0 = -1, q1 = -1;
  int pass_u = -1, pass_v = -1;
  int x2 = -1, x3 = -1, x4 = -1, x5 = -1;
  int loop = -1;  // the loop pulled through (r+1, c), whose stitch this is
  Stitch stitch = Stitch::Knit;
  bool left = true;  // left (H1,H2) or right (H3,H4) leg of that loop
};

struct Topology {
  int courses = 0, wales = 0;
  Pattern pattern;
  std::vector<Loop> loops;  // index course * wales + wale
  std::vector<ContactNode> nodes;
  std::vector<YarnPass> passes;  // index = course
  std::vector<Segment> segments;
  std::vector<StitchContact> stitch_contacts;
  std::vector<Visit> tied;  // arc coordinates held fixed (yarn ends)

  int loop_index(int course, int wale) const { return course * wales + wale; }
  int num_two_pass_nodes() const;
  bool is_tied(int node, int slot) const;
};

// Builds the topology; throws InputError for courses or wales < 2.
Topology build_topology(const Pattern& pattern, int courses, int wales);

}  // namespace knitcal
