#pragma once
// KES figures (PROTOCOLS.md) as functions on curves — simulated or
// measured. Integration and interpolation through GSL. All inputs and the
// `value` of every figure are SI; `kes_value` is the same figure in KES units.
//
// Tensile curve: x = strain (1), y = force per width (N/m), a loading branch
// up to F_m and an optional unloading branch back to zero extension.
//   EMT = strain at F_m (reported in %; `value` is the fraction),
//   WT  = ∫ max(F, 0) dε on loading (N/m; KES gf·cm/cm²),
//   LT  = WT / (F_m ε_m / 2),  RT = 100 · WT′ / WT (%), WT′ = ∫ max(F, 0) dε on unloading
//   (a specimen carries no compression: it buckles, and the tester reads zero),
// Shear curve: x = shear angle (deg), y = shear force per width (N/m); a
// cycle 0 → +φ → 0 → −φ → 0 (loading = |x| increasing, unloading = |x|
// decreasing).
//   G    = mean slope of loading between g_from and g_to degrees, on both
//          signs averaged (N/m/deg; KES gf/cm·deg),
//   2HG  = hysteresis width (loading − unloading force) at hg_at (default
//          0.5°), averaged over ±; 2HG5 likewise at hg5_at (default 5°).
// Bending curve: x = curvature (1/m), y = moment per width (N·m/m); cycle
// 0 → +K → 0 → −K → 0.
//   B    = mean slope of loading between b_from and b_to (default 0.5 and
//          1.5 cm⁻¹ = 50 and 150 1/m), ± averaged (N·m²/m; KES gf·cm²/cm),
//   2HB  = hysteresis width at hb_at (default 1.0 cm⁻¹ = 100 1/m), ± averaged
//          (N·m/m; KES gf·cm/cm).
// A figure that the curve cannot give (the range is not covered, there is no
// unloading branch) is NaN, with the reason in `note`. A figure computed with
// a caveat keeps its value and says so in `note`: a tensile curve that never
// reaches F_m gives its figures at the curve's maximum force; a shear or
// bending figure that only one sign of the cycle covers is that sign's value.
// The shear and bending legs are found from the x sequence (the branch column
// is not used); the tensile branches are the branch column's.
// Throws InputError for an inconsistent curve (Curve::validate) or options.
#include <string>
#include <vector>

#include "protocols/curve.hpp"

namespace knitcal {

// Conversions (PROTOCOLS.md).
constexpr double kGfPerCm_in_N_per_m = 0.980665;
constexpr double kGfCm2PerCm_in_N_m2_per_m = 9.80665e-5;
constexpr double kGfCmPerCm_in_N_m_per_m = 9.80665e-3;

struct KesFigure {
  std::string name;       // "EMT", "LT", "WT", "RT", "G", "2HG", "2HG5", "B", "2HB"
  double value = 0;       // SI
  std::string units;      // SI units ("1", "N/m", "%", "N/m/deg", "N·m²/m", "N·m/m")
  double kes_value = 0;   // in KES units
  std::string kes_units;  // "%", "gf·cm/cm²", "", "gf/cm·deg", "gf/cm", "gf·cm²/cm", "gf·cm/cm"
  std::string note;       // why it is NaN, or a caveat on its value (F_m not reached, one side only), or empty
};

struct KesOptions {
  double max_force_N_per_m = 49.0;     // F_m (tensile); ≤ 0: the curve's maximum
  double g_from_deg = 0.5, g_to_deg = 5.0;
  double hg_at_deg = 0.5, hg5_at_deg = 5.0;
  double b_from_per_m = 50, b_to_per_m = 150;
  double hb_at_per_m = 100;
  std::string validate() const;  // empty when valid, else "<field>: <problem> (got <value>)"
};

std::vector<KesFigure> tensile_figures(const Curve& curve, const KesOptions& options = {});
std::vector<KesFigure> shear_figures(const Curve& curve, const KesOptions& options = {});
std::vector<KesFigure> bending_figures(const Curve& curve, const KesOptions& options = {});

// SI ↔ KES conversion of one figure by name (round-trips); NaN stays NaN.
// Throws InputError for an unknown name.
double to_kes_units(const std::string& name, double value_si);
double from_kes_units(const std::string& name, double value_kes);

// A plain-text table (name, SI value and units, KES value and units) and a
// JSON object {"EMT": {"value":…, "units":…, "kes_value":…, "kes_units":…}, …}
// (NaN written as null).
std::string kes_table_text(const std::vector<KesFigure>& figures);
std::string kes_json(const std::vector<KesFigure>& figures);

}  // namespace knitcal
