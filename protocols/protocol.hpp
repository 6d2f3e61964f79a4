#pragma once
// Swatch lab protocols (PROTOCOLS.md): tensile (course or wale), shear,
// pure bending, stretch–hold–release and relaxation, on any swatch.
//
// Clamps are prescribed DoFs: every DoF of every node of the gripped loops
// (two courses for a wale-direction pull, two wales for a course-direction
// pull). The measured quantity is the reaction per unit clamp width, summed
// from the internal forces (energy gradient) on the moving clamp's DoFs.
// Quasi-static by default: each load step moves the clamp and solves
// statics, halving the load step when a solve fails. With `rate` the same
// path is followed dynamically (inertia and damping on) at that rate.
#include <cstddef>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "protocols/curve.hpp"
#include "protocols/kes.hpp"
#include "protocols/regimes.hpp"
#include "sim/effects.hpp"
#include "sim/material.hpp"
#include "sim/solve_guide.hpp"
#include "sim/simulator.hpp"
#include "sim/swatch_spec.hpp"

namespace knitcal {

enum class ProtocolKind { Tensile, Shear, Bend, Release, Relax, Swing };
enum class Direction { Course, Wale };  // course: pull along the courses (across the wales)

ProtocolKind parse_protocol(const std::string& name, const std::string& source, const std::string& key);
std::string to_string(ProtocolKind kind);
Direction parse_direction(const std::string& name, const std::string& source, const std::string& key);
std::string to_string(Direction direction);

// Every option of a protocol, with its TOML / --set key in the comment.
struct ProtocolOptions {
  ProtocolKind kind = ProtocolKind::Tensile;
  Direction direction = Direction::Wale;      // direction
  // Tensile / release.
  double max_force_N_per_m = 49.0;            // max_force_N_per_m (KES sensitive F_m)
  double max_strain = 1.0;                    // max_strain: stop loading here if F_m is not reached
  bool unload = true;                         // unload: return to zero extension after loading
                                              // (shear, bend: false runs only the first leg, 0 → +max)
  // turn_at_max_strain: a strain-controlled cycle — reaching max_strain
  // before F_m turns the cycle there (complete) instead of stopping it
  // incomplete. The fitter sets it for cycle targets on a fixed strain grid.
  bool turn_at_max_strain = false;
  // preconditioning_cycles: full load–unload cycles run, unrecorded, before
  // the recorded one (the lab's conditioning of a specimen): the curve is
  // then the cycle (or, with unload = false, the loading) of a swatch that
  // has settled, starting from whatever force the last unloading left at zero
  // extension (in a dynamic run, also from its motion). The "start" frame is
  // that state. Tensile only. A cycle that fails leaves the run incomplete
  // with no curve.
  int preconditioning_cycles = 0;
  // Shear.
  double shear_angle_deg = 8.0;               // shear_angle_deg
  double pretension_N_per_m = 9.8;            // pretension_N_per_m (W, normal to the shear)
  // constant_pretension: keep the normal tension at W through the cycle (the
  // KES-FB1 dead weight; clamp B's normal place is solved for at every load
  // step); false holds the separation reached at pre-tension.
  bool constant_pretension = true;
  double pretension_tolerance = 0.01;         // pretension_tolerance: |T − W| ≤ this · W (≥ 1e-3 N/m)
  // Bending.
  double max_curvature_per_m = 250.0;         // max_curvature_per_m (2.5 cm⁻¹)
  double bend_gauge_m = 0.01;                 // bend_gauge_m: free length between the bending clamps
  // Release.
  double release_strain = 0.4;                // release_strain: stretch target
  double hold_s = 0.05;                       // hold_s (dynamic hold at the target)
  double recovery_s = 0.5;                    // recovery_s (dynamic, after release)
  // Swing (free decay of a hanging swatch): gravity along −axis, clamp B
  // (the far end) holds the swatch; clamp A (the near end, hanging free) is
  // deflected across the swatch by swing_amplitude_m, held, let go, and its
  // mean deflection is recorded for swing_s. Rayleigh's α (αM) damps this
  // mostly rigid motion, and β (βK) the bending it takes. Gravity is on and
  // along −axis whatever horizontal_rig says.
  double swing_amplitude_m = 2e-3;            // swing_amplitude_m
  double swing_s = 0.3;                       // swing_s (dynamic, after letting go)
  // Discretisation.
  int load_steps = 40;                        // load_steps per monotone leg of the path
  int max_halvings = 10;                      // max_halvings: a load step may be halved this many times
  double tolerance = 1e-6;                    // tolerance: Newton, force-scaled residual
  int max_newton = 1000;                      // max_newton per load step (slack knits: 20–90 near a snap, hundreds on 12 × 12)
  int anchor_iterations = 1;                  // anchor_iterations (friction consistency)
  bool consistent_friction = false;           // consistent_friction (stick–slip solved in the solve)
  double mount_tolerance_N_per_m = 0;         // mount_tolerance_N_per_m: zero-force mount within this (0: max(1e-3, 2e-3 F_m))
  std::string projection = "adaptive";        // projection: PSD projection of term Hessians (adaptive, always, never, shifted)
  double exact_below = 1e-2;                  // exact_below: adaptive projection switches to the exact Hessian here
  int max_expansions = 4;                     // max_expansions: static line search doubles an accepted full step up to this often
  // Load-step warm start (quasi-static): "affine" (the path's guess: every
  // node moved by its position between the clamps) or "tangent" (the
  // equilibrium's first-order motion with the clamps, one exact-Hessian
  // factorisation per step; the affine guess where that Hessian is not
  // positive definite). Tangent takes a third fewer Newton iterations
  // without friction, but the path then passes the snaps between
  // equilibria differently (README, Protocols), so it is not the default.
  std::string predictor = "affine";
  // mount_flow_steps, mount_flow_h0_s: > 0: the mount relaxes from the
  // layout along an implicit gradient flow (Simulator::relax_flow, h from h0
  // growing 30 % per step; 40 steps reach 36 s) before its static solve. The
  // mounted state then moves continuously over small changes of the
  // material (k_b × 1.002), though not over 1 % steps (fit/README.md has the
  // counts and why it is not the default). 0: one static Newton solve from
  // the layout.
  int mount_flow_steps = 0;
  double mount_flow_h0_s = 1e-3;
  std::optional<double> rate;                 // rate (1/s strain, deg/s, 1/m/s): dynamic when set
  double time_step_s = 1e-3;                  // dt (dynamic)
  // Swatch preparation.
  bool compensate = false;                    // compensate: rest-shape compensated layout (see README)
  bool regimes = false;                       // regimes: fit three line pieces to the loading curve
  // horizontal_rig: the swatch lies on a horizontal rig, so gravity (when
  // switched on, `--effects +gravity`) acts along −z, across the swatch's
  // x–y plane, with the material's |g|. false: the material's own vector
  // (a vertical rig; the sweater preset's points along −y, the wale pull).
  bool horizontal_rig = true;
  int frames = 3;                             // frames: states saved (start, extreme, end; 0: none)
  KesOptions kes;                             // kes.* keys
  // Whether kes.max_force_N_per_m was given on its own (a key, not a
  // default): then max_force_N_per_m no longer sets it, in whichever order
  // the two keys come.
  bool kes_max_force_set = false;
  // Whether the protocol key was given (a file or --set), not defaulted.
  bool kind_set = false;
  // Analytic sensitivities of the curve (not a file key; the fitter sets
  // it): energy families whose energy is linear in one material parameter
  // ("bending": k_b, "wrapping": k_w, "stretch": Y). Quasi-static tensile
  // runs without friction or compensate only (run_protocol throws
  // InputError otherwise).
  std::vector<std::string> sensitivities;

  std::string validate() const;               // empty when valid
};

// validate()'s "key: what is wrong", split into the key and the problem
// (no colon: an empty key and the whole text).
struct OptionProblem {
  std::string key, problem;
};
OptionProblem split_option_problem(const std::string& text);

// Reads a [protocol] table (the keys above; "kes" a sub-table). Throws
// ConfigError naming the file, key and value.
ProtocolOptions load_protocol_file(const std::string& path);
ProtocolOptions parse_protocol_toml(const std::string& text, const std::string& source);
// Applies one "key=value" (the same keys); throws ConfigError.
void set_protocol_option(ProtocolOptions& options, const std::string& assignment);
std::string protocol_options_toml(const ProtocolOptions& options);

// The effects a protocol needs (README table): quasi-static runs drop
// inertia, damping and gravity; bending and shear keep sliding and friction
// (their hysteresis is the point); relax drops friction.
Effects protocol_effects(const ProtocolOptions& options);

struct ReleaseFigures {
  double residual_strain_at_release = 0;
  double residual_strain_after_recovery = 0;
  double mean_sliding_m = 0;   // mean |s − s_initial| over two-pass node arcs, m of yarn
  Curve recovery;              // x = time_s, y = strain
};

struct RelaxFigures {
  double loop_width_m = 0, loop_height_m = 0;
  double width_shrinkage = 0, height_shrinkage = 0;
  LoopShape shape;
};

struct ProtocolFrame {
  std::string label;        // "start", "extreme", "end", "released", ...
  double x = 0;             // curve abscissa at the frame
  Eigen::VectorXd config;
};

// One solve of a run, in the order taken: a static solve (the mount, a step
// of its zero-force search, a load step or a retry of one, a pre-tension
// correction, release's settle of the free specimen and its solve right
// after release) or a time step (a
// dynamic load step, hold, recovery or swing; the mount's relaxation flow is
// one record for all its steps). A time step that fails even after its
// halvings stops the run and leaves no record.
struct SolveRecord {
  int sample = 0;            // curve samples recorded before it: it led to sample `sample`
  bool dynamic = false;      // a time step (or the mount's flow), else a static solve
  bool converged = false;    // a static solve that did not is retried smaller or stops the run
  bool restored = false;     // kept from an earlier run (StaticPrefixCache), not solved in this one
  int newton_iterations = 0;
  int line_search_steps = 0;  // step halvings of Newton's line search
  double residual = 0;       // force-scaled, at the end of the solve
  double wall_s = 0;
};

struct ProtocolResult {
  ProtocolOptions options;
  SwatchSpec spec;          // as simulated (compensated when asked)
  Material material;
  Effects effects;
  Curve curve;
  // Energy of each term family (J) at every curve sample, in sample order.
  std::vector<std::pair<std::string, std::vector<double>>> term_energy;
  std::vector<KesFigure> kes;
  bool complete = true;
  std::string stop_reason;  // why an incomplete run stopped
  int load_steps = 0;       // load steps taken (after halvings)
  int newton_iterations = 0;  // over the solves of this run (not the restored ones)
  int failed_solves = 0;    // solves retried with a smaller step
  std::vector<SolveRecord> solves;  // every solve, restored ones included (relax: none)
  double wall_s = 0;
  std::optional<ReleaseFigures> release;
  std::optional<RelaxFigures> relax;
  // Bending: the free length between the clamps' inner rows actually bent
  // (m): bend_gauge_m rounded to the swatch's whole loops.
  std::optional<double> bend_gauge_effective_m;
  std::vector<ProtocolFrame> frames;
  // Three regimes of a tensile loading curve (filled when options.regimes).
  std::optional<Regimes> regimes;
  // Per options.sensitivities family: d y / d ln θ at every curve sample, at
  // fixed x (the implicit-function derivative of each equilibrium, the
  // zero-force mount's gauge included).
  std::vector<std::pair<std::string, std::vector<double>>> sensitivity;
  // Further per-sample columns, unit-named (shear: normal_force_N_per_m,
  // the normal reaction T, and normal_strain, clamp B's normal motion since
  // pre-tension over the separation); written to /curve and the CSV.
  std::vector<std::pair<std::string, std::vector<double>>> extra_columns;
  // Shear with constant_pretension: correction solves taken, and load steps
  // left outside the tolerance after kMaxTensionCorrections of them.
  int pretension_corrections = 0;
  int pretension_misses = 0;
  double pretension_max_deviation_N_per_m = 0;  // largest |T − W| over the samples
  // With a guide to follow: static solves started from it, and those of
  // them that fell back to their own warm start.
  int guided_solves = 0;
  int guide_fallbacks = 0;
};

// Progress callback: fraction of the path done (0–1) and a short message.
using ProtocolProgress = std::function<void(double fraction, const std::string& message)>;

// The swatch a protocol simulates: `spec`, rest-shape compensated (an 8 × 8
// patch relaxed with `material`) when options.compensate and the protocol is
// not relax itself. Callers that run many protocols on one swatch (the
// fitter) compute it once and run with compensate = false.
SwatchSpec protocol_swatch_spec(const SwatchSpec& spec, const Material& material, const ProtocolOptions& options);

// Why the relax protocol cannot measure this swatch (too few courses or
// wales for its border and interior): the swatch key, its value and the
// problem; nullopt when it can.
struct SizeProblem {
  std::string key, value, problem;
};
std::optional<SizeProblem> relax_size_problem(const SwatchSpec& spec);

// Throws ConfigError (source "protocol", or "swatch" for relax's size) when
// the options cannot run on this swatch: too few loops along the pull, a
// bending gauge or curvature the swatch cannot take, a relax patch too small.
// run_protocol checks it first; a caller that must refuse before any output
// (a table's header) calls it itself.
void check_protocol_fits_swatch(const SwatchSpec& spec, const ProtocolOptions& options);

// The material the rig simulates: the given one, with gravity across the
// swatch plane (0, 0, −|g|) on a horizontal rig (ProtocolOptions::horizontal_rig).
Material protocol_material(const Material& material, const ProtocolOptions& options);

// Asks a running protocol to stop at the end of its current load step or
// time step, as if that step had failed: run_protocol then returns
// complete = false with the curve so far and "interrupted" in stop_reason
// (a stop during the mount has no curve yet: NumericalError). Lock-free and
// async-signal-safe, so a SIGINT handler may call it (`knitcal run` does).
// clear_protocol_stop() resets it.
void request_protocol_stop();
void clear_protocol_stop();
bool protocol_stop_requested();

// Runs the protocol. Throws InputError for an impossible protocol on this
// swatch, NumericalError when the first solve fails. A run that cannot reach
// its target returns complete = false with the partial curve.
// `guide`: the run's static solves are recorded into guide.record and start
// from guide.follow's states (sim/solve_guide.hpp); both may be null.
struct ProtocolGuide {
  const SolveGuide* follow = nullptr;
  SolveGuide* record = nullptr;
};

// The static part of dynamic runs, kept for runs that differ from it only in
// Rayleigh damping (α, β) or rate, as a fit's damping columns and the rates
// of one target set do. A dynamic run starts statically: the mount (static
// whatever the rate), release's quasi-static stretch, swing's hang and
// deflection; none of it assembles inertia or damping, so it is the same
// for every α, β and rate. run_protocol with a cache stores the state at the
// end of each such stage (the simulator's snapshot, the reference, the curve
// and frames so far) under a key of everything else the run was given (swatch,
// material with α = β = 0, effects, options without the rate; numbers in
// round-trip precision), and a later run with the same key restores it
// instead of solving it again: its curve is bitwise the one it would have
// computed (Protocol.StaticPrefixCache…). Not used for quasi-static runs
// (their curve does not depend on α, β), with a solve guide (its states are
// indexed by solve) or with analytic sensitivities. A restored stage's Newton
// iterations are not counted again in ProtocolResult::newton_iterations; its
// solves are in ProtocolResult::solves, flagged restored.
// Thread-safe; keeps the `capacity` most recent stages.
class StaticPrefixCache {
 public:
  struct Entry;  // protocol.cpp
  explicit StaticPrefixCache(std::size_t capacity = 64);
  ~StaticPrefixCache();
  std::shared_ptr<const Entry> find(const std::string& key) const;
  void store(const std::string& key, std::shared_ptr<const Entry> entry);
  int hits() const;    // stages restored
  int stores() const;  // stages stored

 private:
  mutable std::mutex mutex_;
  std::map<std::string, std::shared_ptr<const Entry>> entries_;
  std::deque<std::string> order_;  // oldest first
  std::size_t capacity_;
  mutable int hits_ = 0;
  int stores_ = 0;
};

ProtocolResult run_protocol(const SwatchSpec& spec, const Material& material, const Effects& effects,
                            const ProtocolOptions& options, const ProtocolProgress& progress = {},
                            ProtocolGuide guide = {}, StaticPrefixCache* prefixes = nullptr);

// Writes a result file (format "knitcal", kind "protocol"): the model groups
// (swatch_io), /curve {x, y, branch} with attributes x_name, y_name,
// complete, stop_reason; /kes attributes; /frames; /release or /relax groups;
// /protocol attribute options (TOML). Temporary file renamed at the end.
void write_protocol_result(const std::string& path, const ProtocolResult& result,
                           const std::string& command);

std::string protocol_json(const ProtocolResult& result);

}  // namespace knitcal
