// Hard cases stay stable (MODEL.md §4–5): the implicit solver, on small
// garter swatches with the sweater preset, must neither produce NaN/Inf nor
// fail a step (Simulator::step throws NumericalError only when even the
// smallest halving fails; a throw is a failure here), and in unforced damped
// dynamics (no gravity, no prescribed motion) the total energy
// EnergyBreakdown::total() = elastic + gravitational + kinetic must not
// increase from one step to the next by more than round-off:
//   E_{k+1} − E_k ≤ kEnergyTolerance · |E_k|,  kEnergyTolerance = 1e-9.
// The cases themselves live in sim/hard_cases.cpp (shared with `knitcal
// study stability`, which runs them bigger); here they run at size 5 × 5 and
// their reports are asserted on. Each case prints steps, retries, the
// largest Newton iteration count and the largest energy increase seen, so
// that the log records the margins.
#include <gtest/gtest.h>

#include <cstdio>
#include <string>

#include "sim/hard_cases.hpp"

namespace knitcal {
namespace {

constexpr double kEnergyTolerance = kHardCaseEnergyTolerance;  // relative to |E_k|

HardCaseReport run_case(const std::string& name) {
  HardCaseSize size;  // the test's size: 5 × 5, the cases' own step counts
  size.swatch = 5;
  size.step_factor = 1.0;
  const HardCaseReport r = run_hard_case(find_hard_case(name), size);
  for (const std::string& line : r.log) std::printf("[%s] %s\n", name.c_str(), line.c_str());
  std::printf("%s\n", r.summary().c_str());
  std::fflush(stdout);
  return r;
}

// What every dynamic case asserted step by step: no NumericalError, every
// step converged, everything finite, no segment's material length ≤ 0, and
// (unforced cases) no energy increase beyond round-off.
void expect_stable(const HardCaseReport& r) {
  EXPECT_TRUE(r.start_energy_finite) << r.name << ": energy not finite at the start";
  EXPECT_TRUE(r.message.empty()) << r.name << ": " << r.message;
  EXPECT_EQ(r.unconverged_steps, 0) << r.name << ": steps that did not converge";
  EXPECT_FALSE(r.nan_seen) << r.name << ": non-finite state";
  if (r.energy_checked) {
    EXPECT_LE(r.max_energy_increase, kEnergyTolerance)
        << r.name << ": total energy increased at " << r.energy_note;
  }
  EXPECT_GT(r.min_material, 0) << r.name << ": a segment's material length became ≤ 0";
}

// Unforced damped dynamics from the (non-equilibrium) layout.
void unforced_case(const std::string& name, int steps) {
  const HardCaseReport r = run_case(name);
  expect_stable(r);
  EXPECT_EQ(r.steps, steps) << name;
  EXPECT_GT(r.e_start, 0) << name << ": the layout should hold elastic energy";
  EXPECT_LT(r.e_end, r.e_start) << name << ": damped dynamics should lose energy";
}

// ---------------------------------------------------------------------------
// Time step extremes.

TEST(Stability, TimeStepTenthOfAMillisecond) { unforced_case("h=0.1ms", 30); }

TEST(Stability, TimeStepTwentyMilliseconds) { unforced_case("h=20ms", 20); }

// ---------------------------------------------------------------------------
// Yarn Young's modulus extremes (k_s = Y π R²).

TEST(Stability, SoftYarnYoungsModulus1e5) { unforced_case("Y=1e5", 30); }

TEST(Stability, StiffYarnYoungsModulus1e10) { unforced_case("Y=1e10", 30); }

// ---------------------------------------------------------------------------
// Bending and wrapping stiffness at 1e-3× and 1e3× the preset.

TEST(Stability, BendingStiffnessTimesOneThousandth) { unforced_case("k_b*1e-3", 30); }

TEST(Stability, BendingStiffnessTimesOneThousand) { unforced_case("k_b*1e3", 30); }

TEST(Stability, WrappingStiffnessTimesOneThousandth) { unforced_case("k_w*1e-3", 30); }

TEST(Stability, WrappingStiffnessTimesOneThousand) { unforced_case("k_w*1e3", 30); }

// ---------------------------------------------------------------------------
// Forced cases: clamps moved with a prescribed velocity. Each forced dynamic
// case runs with the preset and with β = 0 (see sim/hard_cases.cpp on the
// stiffness-damping finding); both must pass.

HardCaseReport pull_case(const std::string& name, int steps) {
  const HardCaseReport r = run_case(name);
  expect_stable(r);
  EXPECT_EQ(r.steps, steps) << name;
  return r;
}

// Friction coefficient extremes: unforced (energy check) and a course pull
// by +50 % of the width in 30 ms, which makes the yarn slide.
void friction_case(const std::string& name, double mu) {
  unforced_case(name + " unforced", 30);
  for (const std::string& label : {name + " pull", name + " pull beta=0"}) {
    const HardCaseReport r = pull_case(label, 30);
    if (mu == 0) {
      EXPECT_GT(r.anchors_moved, 0) << label << ": with μ = 0 every slide moves anchors";
    }
  }
}

TEST(Stability, FrictionCoefficientZero) { friction_case("mu=0", 0.0); }

TEST(Stability, FrictionCoefficientFive) { friction_case("mu=5", 5.0); }

// ---------------------------------------------------------------------------
// 100 % imposed stretch: cast-on and bind-off heads clamped, the top clamp
// moved up until the clamp-to-clamp height has doubled; quasi-static in 10
// load steps after a relaxation, every load step converging without halving.
TEST(Stability, HundredPercentStretchQuasiStatic) {
  const HardCaseReport r = run_case("stretch static");
  ASSERT_TRUE(r.relaxation_converged);
  EXPECT_TRUE(r.message.empty()) << r.message;
  EXPECT_EQ(r.steps, 10);
  EXPECT_EQ(r.steps_retried, 0) << "load steps that needed a halving";
  EXPECT_EQ(r.unconverged_steps, 0);
  EXPECT_FALSE(r.nan_seen);
  EXPECT_NEAR(r.clamp_height_m, r.clamp_height_target_m, 1e-12);
  EXPECT_GT(r.min_material, 0);
}

// Dynamic: the top clamp moves at constant velocity, doubling the clamp
// distance (12 mm → 24 mm) in 40 steps of 1 ms.
TEST(Stability, HundredPercentStretchDynamic) { pull_case("stretch dynamic", 40); }

TEST(Stability, HundredPercentStretchDynamicWithoutStiffnessDamping) {
  pull_case("stretch dynamic beta=0", 40);
}

// ---------------------------------------------------------------------------
// Bending past jamming: folded by 170° so that turning angles at the crease
// far exceed θ_j = π/2, then released.

TEST(Stability, FoldedPastJamming) {
  const HardCaseReport r = run_case("folded 170deg");
  ASSERT_GT(r.initial_max_angle, r.jamming_angle + 0.5);
  expect_stable(r);
  EXPECT_EQ(r.steps, 30);
}

// ---------------------------------------------------------------------------
// Nodes sliding into loop contact: friction off, the right column pulled in
// the course direction by +60 % of the width in 30 ms; the yarn slides and
// loop contact must engage (its energy > 0 at some step).

void loop_contact_case(const std::string& name) {
  const HardCaseReport r = pull_case(name, 30);
  EXPECT_GT(r.max_loop_contact, 0) << name << ": loop contact never engaged";
  EXPECT_GT(r.max_slide, 0) << name << ": no arc coordinate slid";
}

TEST(Stability, SlidingIntoLoopContact) { loop_contact_case("loop contact pull"); }

TEST(Stability, SlidingIntoLoopContactWithoutStiffnessDamping) {
  loop_contact_case("loop contact pull beta=0");
}

// ---------------------------------------------------------------------------
// A straight yarn: turning angle exactly 0 at the bind-off heads; gradients
// and Hessians must be finite there, and dynamics from it stable.

// The optional yarn contact: unforced (energy check, while its pairs
// change between steps) and the 100 % wale stretch, which presses the
// loops together across the wales.
TEST(Stability, YarnContact) {
  unforced_case("yarn contact unforced", 30);
  const HardCaseReport r = pull_case("yarn contact pull", 40);
  std::printf("  largest yarn-contact energy in the pull: %.3e J\n", r.max_yarn_contact);
  EXPECT_GT(r.max_yarn_contact, 0) << "no yarn contact engaged: the case shows nothing";
}

TEST(Stability, StraightYarn) {
  const HardCaseReport r = run_case("straight yarn");
  ASSERT_TRUE(r.message.find("not level") == std::string::npos) << r.message;
  ASSERT_GE(r.zero_angles, 4 * 5);
  EXPECT_TRUE(r.initial_derivatives_finite);
  expect_stable(r);
  EXPECT_EQ(r.steps, 30);
}

}  // namespace
}  // namespace knitcal
