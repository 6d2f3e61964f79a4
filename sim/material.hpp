#pragma once
// Yarn material parameters (MODEL.md §3), SI units, and their TOML format.
#include <string>

#include "sim/types.hpp"

namespace knitcal {

struct Material {
  std::string name = "custom";
  double linear_density_kg_per_m = 5e-4;     // ρ
  double youngs_modulus_Pa = 1e7;            // Y; k_s = Y π R²
  double bending_stiffness_N_m2 = 1.767e-9;  // k_b = EI
  double jamming_angle_rad = 1.5707963267948966;  // θ_j
  double jamming_factor = 10.0;              // c_j ≥ 1
  double wrapping_stiffness_N = 1e-2;        // k_w
  double wrapping_rest_angle_rad = 1.5707963267948966;  // ψ0 (sign comes from the stitch)
  // Wrapping energy of an arm on the contact axis, as a fraction of
  // ½ k_w L_c π² (sim/energies/wrapping.hpp): 0 fades the term out there,
  // 1 makes it a barrier. Optional in files (default 0).
  double wrapping_degenerate_floor = 0.0;
  double stitch_length_stiffness_N = 10.0;   // k_l
  double loop_contact_stiffness_N = 10.0;    // k_c
  // Yarn–yarn contact between segments that share no stitch (an extension
  // beyond the paper's model, sim/yarn_contact.hpp): 0 turns it off.
  // Optional in files (default 0).
  double yarn_contact_stiffness_N = 0.0;     // k_y
  double friction_stiffness_N_per_m = 1e3;   // k_f
  double friction_coefficient = 0.3;         // μ
  double rayleigh_alpha_per_s = 10.0;        // α
  double rayleigh_beta_s = 0.01;             // β
  Vec3 gravity_m_per_s2 = Vec3(0, -9.81, 0); // g

  // Empty string when valid, else the first bad field and why ("field: problem (got v)").
  std::string validate() const;
  // The TOML text of this material (a [material] table), round-trips through load.
  std::string to_toml() const;
};

// Reads a [material] table from a TOML file. A key `preset = "sweater"` takes
// that preset's values as the base and makes every other key optional;
// without it every key is required. Unknown keys, wrong types, NaN/Inf and
// out-of-range values throw ConfigError naming the file, key and value.
Material load_material_file(const std::string& path);
Material parse_material_toml(const std::string& text, const std::string& source);

}  // namespace knitcal
