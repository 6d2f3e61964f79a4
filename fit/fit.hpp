#pragma once
// Least-squares fits of material parameters to target curves (issue 5):
// a FIT.toml names a swatch, start material, the free parameters with their
// bounds, and target curves, each with the protocol that reproduces it. The
// fit runs Ceres' trust-region Levenberg–Marquardt on
//
//   r_i = (y_sim(x_i) − y_i) · weight / scale_target,
//
// stiffness-like parameters in log space (they span decades), μ linear;
// Jacobians by central differences, the 2p runs of one Jacobian evaluated in
// parallel, or analytic (one run per target: the implicit-function
// derivative of every load step's equilibrium, see fit/README.md). Uncertainty from ceres::Covariance (DENSE_SVD) scaled by the
// residual variance, with a `determined` flag per parameter.
//
// File format (every key checked; errors are ConfigError naming the fit
// file, the key and the value):
//
//   [swatch]   the swatch table of sim/swatch_spec.hpp (preset, pattern, ...)
//   [material] the material table of sim/material.hpp (start values)
//   [[parameters]]  name = "k_b" | "k_w" | "mu" | "alpha" | "beta" | "Y" | "k_f"
//                   lower, upper (natural units), optional start, optional
//                   log = true|false (default: true except for mu)
//   [[targets]]     name, curve = "path.csv" | "path.h5" (relative paths: the
//                   fit file's folder first, then the current folder),
//                   protocol = "tensile" | { protocol = "tensile", ... } (a
//                   [protocol]-style inline table), direction, set = ["k=v"],
//                   effects = "-friction" (applied to protocol_effects),
//                   x_column, y_column (CSV), data = "force" | "recovery"
//                   (which simulated curve: the protocol curve, or a release
//                   run's recovery, time_s vs strain), branch = "load"|"unload",
//                   weight (1), scale = "rms" | "max" | "relative", x_min, x_max (crop),
//                   force_headroom (4: tensile max_force = headroom · max |y|);
//                   shear and bend run their first leg only (0 → +max |x|)
//                   unless the target reaches below zero
//   [fit]           loss = "none"|"huber"|"cauchy", loss_scale, max_iterations,
//                   jacobian = "central" | "analytic" (implicit-function
//                   sensitivities: quasi-static tensile targets without
//                   friction, parameters k_b, k_w, Y), tolerance, fd_step, threads,
//                   lm_damping = "marquardt" | "levenberg" (the step's
//                   regulariser: diag(JᵀJ), or the identity in the fitted
//                   coordinates, which keeps weakly determined parameters
//                   from taking the step), edm_tolerance (1e-2; 0: off),
//                   covariance_jacobian = "auto" | "fit" (with central
//                   differences: analytic sensitivities for the covariance
//                   where the targets admit them, or the fit's own Jacobian),
//                   guided_differences = false | true (perturbed runs start
//                   from the centre run's equilibria: FitOptions)
#include <functional>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "protocols/curve.hpp"
#include "protocols/protocol.hpp"
#include "sim/effects.hpp"
#include "sim/material.hpp"
#include "sim/swatch_spec.hpp"

namespace knitcal {

enum class FitParameter { BendingStiffness, WrappingStiffness, Friction, Alpha, Beta, Youngs, FrictionStiffness };

// "k_b" → BendingStiffness, ...; throws ConfigError(source, key, name, ...).
FitParameter parse_fit_parameter(const std::string& name, const std::string& source, const std::string& key);
std::string to_string(FitParameter p);
double get_parameter(const Material& m, FitParameter p);
void set_parameter(Material& m, FitParameter p, double value);

struct ParameterSpec {
  FitParameter id = FitParameter::BendingStiffness;
  std::string name;            // as in the file ("k_b")
  double lower = 0, upper = 0; // natural units
  double start = 0;            // natural units (material value unless given)
  bool log = true;             // fitted as ln(value)
};

enum class CurveData { Force, Recovery };  // protocol curve or release recovery

struct TargetSpec {
  std::string name;
  ProtocolOptions protocol;    // as run (fit defaults, then the file's keys)
  Effects effects;
  CurveData data = CurveData::Force;
  Branch branch = Branch::Load;
  std::string curve_path;      // resolved
  std::string x_name, y_name;  // unit-named columns of the target
  std::vector<double> x, y;    // target samples (branch, cropped)
  double weight = 1;
  double scale = 1;            // RMS or max |y| (RMS for "relative")
  std::string scale_kind = "rms";
  // "relative": one scale per sample, max(|y_i|, 0.01 · max |y|), so that
  // residuals are relative errors (multiplicative noise: the right weights
  // for the fit and for its covariance); empty otherwise.
  std::vector<double> sample_scale;
  double scale_at(size_t i) const { return sample_scale.empty() ? scale : sample_scale[i]; }
};

struct FitOptions {
  std::string loss = "none";   // none, huber, cauchy
  double loss_scale = 1;       // in units of the scaled residual
  int max_iterations = 30;
  std::string jacobian = "central";
  std::string lm_damping = "marquardt";  // "marquardt" (D = diag JᵀJ) or "levenberg" (D = I in ln θ)
  double tolerance = 1e-5;     // Ceres function and parameter tolerances (the objective has a noise floor: Newton tolerance)
  // Converged also when the expected distance to the minimum is this small:
  // EDM = ‖J J⁺ r‖² / σ², the χ² the Gauss–Newton step would still gain,
  // in units of the residual variance σ² = 2 cost / (m − p). A curve that
  // jumps between equilibria near the optimum makes Ceres reject step
  // after step there while its cost test never passes (0: off; not used
  // with a robust loss). EDM = (m − p) × the relative cost decrease the
  // step predicts.
  double edm_tolerance = 1e-2;
  // The Jacobian of the covariance at the best point when jacobian =
  // "central": "auto" replaces the blocks that analytic sensitivities can
  // give (energy-linear parameters on targets that admit them) by those;
  // "fit" keeps the fit's central differences throughout.
  std::string covariance_jacobian = "auto";
  // Central-difference step: in ln(k) for log parameters; for a linear
  // parameter θ the step is 0.1 · fd_step · max(1, |θ|) (absolute below
  // |θ| = 1, relative above).
  double fd_step = 1e-2;
  // true: central differences start each perturbed run's static solves
  // from the centre run's equilibria (sim/solve_guide.hpp): derivatives
  // along the centre's equilibrium branch, in a fraction of the Newton
  // iterations, but blind to the jumps between branches that the centre
  // runs themselves make (fit/README.md, "Guided differences"). false: each
  // perturbed run finds its own way from the layout. No effect with
  // jacobian = "analytic" (no perturbed runs).
  bool guided_differences = false;
  int threads = 2;             // concurrent protocol runs
};

struct FitProblem {
  std::string source;          // the fit file
  SwatchSpec swatch;
  Material material;           // start (the parameters' starts applied)
  std::vector<ParameterSpec> parameters;
  std::vector<TargetSpec> targets;
  FitOptions options;
};

// Reads and validates a fit file (see the format above).
FitProblem load_fit_file(const std::string& path);
// `dir` resolves relative curve paths (then the current directory).
FitProblem parse_fit_toml(const std::string& text, const std::string& source, const std::string& dir);

// Reads one target curve (CSV or a `knitcal run` HDF5). Exposed for tests.
Curve read_target_curve(const std::string& path, CurveData data, const std::string& x_column,
                        const std::string& y_column, const std::string& source, const std::string& key);

struct FitIteration {
  int iteration = 0;
  double cost = 0;             // of the accepted point (`values`) after this iteration
  double wall_s = 0;
  std::vector<double> values;  // natural units: the accepted point
  // The step's candidate: its cost (the accepted cost when the step was
  // taken, NaN when there was no candidate or it could not be evaluated:
  // outside the box, or its simulation failed) and whether it was accepted
  // (iteration 0: the start, accepted).
  double candidate_cost = std::numeric_limits<double>::quiet_NaN();
  bool accepted = true;
};

struct TargetFit {
  std::string name, x_name, y_name;
  std::vector<double> x, y_target, y_fit;
  double rms = 0;              // RMS of y_fit − y_target, units of y
  double relative_rms = 0;     // rms / scale
  bool complete = true;        // the simulation covered the target range
};

struct FitResult {
  std::vector<std::string> names;
  std::vector<double> value, std, start, lower, upper;  // natural units; std NaN when undetermined
  std::vector<int> determined;
  // Central-difference Jacobian at the best point: max |forward − backward
  // difference| / max |central| per parameter (NaN where not measured:
  // analytic Jacobian, a bound, a zero column). Above kRoughJacobian the
  // curves jump within the step.
  std::vector<double> roughness;
  // Per parameter, where its covariance column came from: "analytic",
  // "central", "analytic+central" (some targets each) or "none".
  std::vector<std::string> std_jacobian;
  // Per parameter: 0 when the rows of the covariance's Jacobian that kept
  // their central differences are rough (> kRoughJacobian), so the std is
  // not reliable; 1 otherwise (a wholly analytic column is reliable).
  std::vector<int> std_reliable;
  std::vector<std::vector<double>> correlation;          // p × p (NaN rows for undetermined)
  std::vector<FitIteration> history;
  std::vector<TargetFit> targets;
  // Why a parameter's Jacobian column at the best point is one-sided or
  // unusable (a perturbed run failed), one line each; empty when none.
  std::vector<std::string> notes;
  bool converged = false;
  std::string message;         // Ceres' termination message (or the EDM test's)
  double edm = std::numeric_limits<double>::quiet_NaN();  // at the best point (FitOptions::edm_tolerance)
  double cost = 0;
  int simulations = 0;
  // Static solves of the perturbed runs started from a centre run's states
  // (FitOptions::guided_differences), and those that fell back to their own
  // warm start; counted by this invocation only (not checkpointed).
  int guided_solves = 0, guide_fallbacks = 0;
  // Static stages of dynamic runs (the mount, release's stretch, swing's
  // hang) restored instead of solved, because an earlier run differed only
  // in α, β or the rate (StaticPrefixCache); this invocation only.
  int static_stages_restored = 0;
  double wall_s = 0;
  double residual_sigma = 0;   // √(2 cost / (m − p)): the residual scale the covariance uses
  bool resumed = false;
  // The start (or, resumed, the checkpoint's point) could not be simulated:
  // nothing was fitted, message says which target failed and why, and no
  // checkpoint was written.
  bool start_failed = false;
};

constexpr double kRoughJacobian = 0.5;

struct FitRunOptions {
  std::string checkpoint;      // written after every iteration when not empty
  bool resume = false;         // start from `checkpoint`
  std::optional<int> max_iterations;
  std::function<void(const std::string&)> log;  // progress lines (stderr in the command)
};

// Whether a parameter enters a target's simulation at all (damping does not
// enter a quasi-static run, friction a run with friction off): when it does
// not, its Jacobian column for that target is exactly zero.
bool parameter_affects(const TargetSpec& target, FitParameter parameter);
// Empty when jacobian = "analytic" can serve the problem: every parameter
// that enters a target is energy-linear (k_b, k_w, Y) and every such target
// is a quasi-static tensile force curve without friction; else the reason.
std::string analytic_jacobian_problem(const FitProblem& problem);
// Empty when one target admits analytic sensitivities (a quasi-static
// tensile force curve without friction, fixed layout); else the reason.
std::string analytic_target_problem(const TargetSpec& target);

// Expected distance to the minimum of ½‖r‖² in χ² units: ‖J J⁺ r‖² / σ²
// with σ² = ‖r‖² / (m − p), the decrease the Gauss–Newton step predicts
// (minimum-norm where J is rank-deficient). NaN without a Jacobian or
// when m ≤ p (FitOptions::edm_tolerance).
double expected_distance_to_minimum(const Eigen::VectorXd& r, const Eigen::MatrixXd& J);

// Runs the fit. Throws InputError / NumericalError.
FitResult run_fit(const FitProblem& problem, const FitRunOptions& run = {});

// Simulated curves of every target at `material` (residual scaffolding,
// exposed for tests): y at each target x, with extrapolation beyond the
// simulated range.
std::vector<std::vector<double>> simulate_targets(const FitProblem& problem, const Material& material,
                                                  std::vector<int>* complete = nullptr);

// Result file: root attrs format = "knitcal", kind = "fit", command; /fit,
// /history, /targets/NAME (see fit/README.md). Temporary file renamed.
void write_fit_result(const std::string& path, const FitProblem& problem, const FitResult& result,
                      const std::string& command);
std::string fit_json(const FitResult& result);

}  // namespace knitcal
