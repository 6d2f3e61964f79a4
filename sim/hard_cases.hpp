#pragma once
// The hard-case matrix of the implicit solver (MODEL.md §4–5): time step,
// Young's modulus, bending and wrapping stiffness and friction at their
// extremes, 100 % imposed stretch (quasi-static and dynamic), a fold past
// jamming, sliding into loop contact and an exactly straight yarn, all on
// garter swatches with the sweater preset.
//
// Each case is a named function of a size (swatch courses = wales, and a
// factor on the number of steps) that runs the case and reports what
// happened; it never throws for a numerical failure (a step that fails even
// at the smallest halving is outcome Failed, with the message). The test
// (tests/sim/stability_test.cpp) runs the cases at size 5 and asserts on the
// reports; `knitcal study stability` runs them bigger and tabulates them.
//
// Energy: in unforced damped dynamics (no gravity, no prescribed motion) the
// total energy EnergyBreakdown::total() = elastic + gravitational + kinetic
// must not increase from one step to the next; the report records the
// largest relative increase max_k (E_{k+1} − E_k) / |E_k| for those cases
// (forced cases: the clamps do work, so it is not recorded).
#include <functional>
#include <limits>
#include <string>
#include <vector>

namespace knitcal {

enum class HardCaseOutcome {
  Converged,  // every step converged at its nominal size
  Recovered,  // every step converged, some only after halving the step
  Failed,     // a step failed at the smallest halving, did not converge, or went non-finite
};
std::string to_string(HardCaseOutcome outcome);

struct HardCaseSize {
  int swatch = 5;            // courses = wales of the garter swatch (≥ 4)
  double step_factor = 1.0;  // multiplies every case's number of (time or load) steps
  // Called after every step with (steps done, steps of the case), e.g. for progress.
  std::function<void(int, int)> on_step;
};

struct HardCaseReport {
  std::string name;
  HardCaseOutcome outcome = HardCaseOutcome::Converged;
  std::string message;               // why it failed; empty otherwise
  int swatch = 0;                    // courses = wales simulated
  int expected_steps = 0;            // nominal (time or load) steps of the case at this size
  int steps = 0;                     // steps completed (a halved step counts once)
  int steps_retried = 0;             // steps that needed at least one halving
  int retries = 0;                   // halvings in all
  int unconverged_steps = 0;         // steps whose solve did not converge (quasi-static: after every halving)
  bool energy_checked = false;       // unforced: the energy must not increase
  double max_energy_increase = std::numeric_limits<double>::quiet_NaN();  // relative, when checked
  double max_energy_increase_J = std::numeric_limits<double>::quiet_NaN(); // absolute, when checked
  std::string energy_note;           // the step and energies of the largest relative increase
  int newton_iterations = 0;         // in all
  int max_newton = 0;                // largest per step
  double wall_s = 0;
  bool nan_seen = false;             // a non-finite configuration, velocity or energy
  // Diagnostics the test asserts on.
  bool start_energy_finite = true;
  double e_start = 0, e_end = 0;     // J
  int anchors_moved = 0;
  double max_loop_contact = 0;       // J, largest loop-contact energy seen
  double max_yarn_contact = 0;       // J, largest yarn-contact energy seen (0 when off)
  double max_angle = 0;              // rad, largest turning angle seen
  double min_material = std::numeric_limits<double>::infinity();  // m, smallest segment material length
  double max_slide = 0;              // m, largest change of a free arc coordinate
  // Case-specific figures (NaN / 0 when not applicable).
  double initial_max_angle = std::numeric_limits<double>::quiet_NaN();  // folded: before release
  double jamming_angle = std::numeric_limits<double>::quiet_NaN();
  int zero_angles = -1;              // straight yarn: exactly zero turning angles
  int straight_nodes = 0;
  bool initial_derivatives_finite = true;  // straight yarn: gradient and Hessian at the start
  bool relaxation_converged = true;  // stretch static: the relaxation before loading
  double clamp_height_m = std::numeric_limits<double>::quiet_NaN();  // stretch static: after loading
  double clamp_height_target_m = std::numeric_limits<double>::quiet_NaN();  // twice the relaxed height
  // One line per notable event (the test prints them; the study does not).
  std::vector<std::string> log;

  // One line: steps, retries, Newton, energy margins, geometry.
  std::string summary() const;
};

struct HardCase {
  std::string name;         // e.g. "h=0.1ms", "mu=0 pull beta=0"
  std::string description;  // one line for tables
  int base_steps = 0;       // steps at step_factor 1
  std::function<HardCaseReport(const HardCaseSize&)> run;
};

// Every case, in the order of the test and the study's table.
const std::vector<HardCase>& hard_cases();
// The case called `name`; throws InputError listing the names when there is none.
const HardCase& find_hard_case(const std::string& name);
// Runs a case (fills name, swatch and wall_s).
HardCaseReport run_hard_case(const HardCase& hard_case, const HardCaseSize& size = {});

// The relative energy tolerance of the unforced cases: E_{k+1} − E_k ≤ tol · |E_k|.
constexpr double kHardCaseEnergyTolerance = 1e-9;

}  // namespace knitcal
