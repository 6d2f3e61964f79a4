#pragma once
// Effects a scene can switch on or off (MODEL.md §5). Only active effects are
// assembled and only their DoFs exist.
#include <string>
#include <vector>

namespace knitcal {

struct Effects {
  bool stretch = true;   // yarn stretch
  bool bending = true;   // yarn bending
  bool jamming = true;   // bending jamming above θ_j
  bool wrapping = true;  // stitch wrapping
  bool sliding = true;   // arc-coordinate DoFs, stitch length, loop contact
  bool friction = true;  // Coulomb friction anchors on sliding (needs sliding)
  bool gravity = true;
  bool inertia = true;   // dynamics (mass matrix)
  bool damping = true;   // Rayleigh damping (needs inertia)

  static Effects all() { return Effects{}; }
  static Effects none();
  static const std::vector<std::string>& names();

  bool get(const std::string& name) const;
  void set(const std::string& name, bool on);

  // "stretch,bending,..." (the active ones, in names() order).
  std::string to_string() const;

  // Applies a spec: a comma list of names, each optionally prefixed by + or −
  // ("+gravity,-sliding"); bare names without any prefix replace the set
  // ("stretch,bending"); "all" and "none" are accepted. Dependencies are kept
  // consistent: −sliding also removes friction, +friction adds sliding,
  // −inertia removes damping, +damping adds inertia. Throws ConfigError
  // naming `source`/`key` and the bad name.
  void apply(const std::string& spec, const std::string& source = "--effects",
             const std::string& key = "effects");
};

}  // namespace knitcal
