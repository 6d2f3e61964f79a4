// Analytic sensitivities of quasi-static tensile curves (issue 5): the
// implicit-function derivative d y / d ln θ for θ = k_b, k_w, Y against
// central differences of whole protocol runs, on a fixed strain grid (no
// force target, so every run samples the same strains), through the
// zero-force mount search. The worst relative disagreement is printed.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "protocols/protocol.hpp"
#include "sim/errors.hpp"
#include "sim/presets.hpp"

namespace knitcal {
namespace {

struct Family {
  const char* name;
  double Material::*field;
};
const Family kFamilies[] = {{"bending", &Material::bending_stiffness_N_m2},
                            {"wrapping", &Material::wrapping_stiffness_N},
                            {"stretch", &Material::youngs_modulus_Pa}};

ProtocolOptions options(const std::string& direction, double mount_tolerance) {
  ProtocolOptions o;
  for (const std::string s : {"protocol=tensile", "max_force_N_per_m=1e9", "max_strain=0.2", "load_steps=4",
                              "unload=false", "tolerance=1e-10", "frames=0"})
    set_protocol_option(o, s);
  set_protocol_option(o, "direction=" + direction);
  o.mount_tolerance_N_per_m = mount_tolerance;
  return o;
}

Effects frictionless() {
  Effects e = protocol_effects(ProtocolOptions{});
  e.friction = false;
  return e;
}

void compare(const std::string& direction, double mount_tolerance) {
  const SwatchSpec spec = preset_swatch("sweater", "garter", 4, 4);
  Material base = preset("sweater").material;
  base.youngs_modulus_Pa = 1e6;  // a softer yarn, so that stretch moves the curve too
  ProtocolOptions o = options(direction, mount_tolerance);
  o.sensitivities = {"bending", "wrapping", "stretch"};
  const ProtocolResult r = run_protocol(spec, base, frictionless(), o);
  ASSERT_GE(r.curve.size(), 4u);
  ASSERT_EQ(r.sensitivity.size(), 3u);
  const double h = 1e-3;  // in ln θ
  for (size_t k = 0; k < 3; ++k) {
    const Family& f = kFamilies[k];
    ASSERT_EQ(r.sensitivity[k].first, f.name);
    ASSERT_EQ(r.sensitivity[k].second.size(), r.curve.size());
    Material up = base, down = base;
    up.*(f.field) *= std::exp(h);
    down.*(f.field) *= std::exp(-h);
    const ProtocolOptions plain = options(direction, mount_tolerance);
    const ProtocolResult a = run_protocol(spec, up, frictionless(), plain);
    const ProtocolResult b = run_protocol(spec, down, frictionless(), plain);
    ASSERT_EQ(a.curve.size(), r.curve.size());
    ASSERT_EQ(b.curve.size(), r.curve.size());
    double scale = 0, worst = 0;
    for (size_t i = 0; i < r.curve.size(); ++i) {
      ASSERT_DOUBLE_EQ(a.curve.x[i], r.curve.x[i]);
      scale = std::max(scale, std::abs((a.curve.y[i] - b.curve.y[i]) / (2 * h)));
    }
    ASSERT_GT(scale, 0) << f.name << " does not move the curve";
    for (size_t i = 0; i < r.curve.size(); ++i) {
      const double fd = (a.curve.y[i] - b.curve.y[i]) / (2 * h);
      worst = std::max(worst, std::abs(r.sensitivity[k].second[i] - fd) / scale);
    }
    std::printf("  %s, mount tolerance %.0e N/m: d y / d ln %s, max |dy| %.4e N/m, worst relative disagreement "
                "with central differences %.2e\n",
                direction.c_str(), mount_tolerance, f.name, scale, worst);
    EXPECT_LE(worst, 1e-4) << f.name;
  }
}

// The course pull of a 4 × 4 garter from its zero-force mount: a smooth
// case (the wale pull of this swatch is not: its forward and backward
// differences disagree by 12.6 %; and a layout gauge starts either pull in
// compression, where central differences jump).
TEST(Sensitivity, AgreesWithCentralDifferencesOnASmoothCase) { compare("course", 1e-8); }

// Guided differences (sim/solve_guide.hpp): runs at perturbed parameters
// whose static solves start from the centre run's equilibria. On the wale
// pull (whose plain differences jumped at an earlier build, above; at this
// step they no longer do) guided central differences agree with the
// implicit-function derivative at the centre, as a run that left the
// centre's branch would not; the perturbed runs start from the guide, none
// falls back, and they take a fraction of the Newton iterations.
TEST(Sensitivity, GuidedDifferencesAgreeWithTheAnalyticDerivativeInFewerIterations) {
  const SwatchSpec spec = preset_swatch("sweater", "garter", 4, 4);
  Material base = preset("sweater").material;
  base.youngs_modulus_Pa = 1e6;
  ProtocolOptions o = options("wale", 1e-8);
  o.sensitivities = {"bending", "wrapping"};
  SolveGuide guide;
  const ProtocolResult r = run_protocol(spec, base, frictionless(), o, {}, ProtocolGuide{nullptr, &guide});
  ASSERT_GE(r.curve.size(), 4u);
  ASSERT_GT(guide.size(), 0);
  const ProtocolOptions plain = options("wale", 1e-8);
  const double h = 1e-3;  // in ln θ
  for (size_t k = 0; k < 2; ++k) {
    const Family& f = kFamilies[k];
    double worst[2] = {0, 0};
    int newton[2] = {0, 0};
    for (int guided = 0; guided < 2; ++guided) {
      Material up = base, down = base;
      up.*(f.field) *= std::exp(h);
      down.*(f.field) *= std::exp(-h);
      const ProtocolGuide g{guided ? &guide : nullptr, nullptr};
      const ProtocolResult a = run_protocol(spec, up, frictionless(), plain, {}, g);
      const ProtocolResult b = run_protocol(spec, down, frictionless(), plain, {}, g);
      ASSERT_EQ(a.curve.size(), r.curve.size());
      ASSERT_EQ(b.curve.size(), r.curve.size());
      newton[guided] = a.newton_iterations + b.newton_iterations;
      if (guided) {
        EXPECT_GT(a.guided_solves, 0);
        EXPECT_EQ(a.guide_fallbacks, 0);
        EXPECT_EQ(b.guide_fallbacks, 0);
      }
      double scale = 0;
      for (double v : r.sensitivity[k].second) scale = std::max(scale, std::abs(v));
      ASSERT_GT(scale, 0);
      for (size_t i = 0; i < r.curve.size(); ++i) {
        const double fd = (a.curve.y[i] - b.curve.y[i]) / (2 * h);
        worst[guided] = std::max(worst[guided], std::abs(r.sensitivity[k].second[i] - fd) / scale);
      }
    }
    std::printf("  wale, d y / d ln %s: worst relative disagreement with the analytic derivative %.2e plain, "
                "%.2e guided; Newton iterations of the two perturbed runs %d plain, %d guided\n",
                f.name, worst[0], worst[1], newton[0], newton[1]);
    EXPECT_LE(worst[1], 1e-3) << f.name;
    EXPECT_LE(5 * newton[1], 3 * newton[0]) << f.name;  // measured 232 against 737, 394 against 779
  }
}

// Where the zero-force search stops short of its tolerance (a force that
// jumps across zero, here a tolerance out of round-off's reach) the gauge
// has no derivative: the run says so instead of returning a wrong one.
TEST(Sensitivity, RefusedWhenTheMountStopsShortOfZeroForce) {
  ProtocolOptions o = options("course", 1e-300);
  o.sensitivities = {"bending"};
  try {
    run_protocol(preset_swatch("sweater", "garter", 4, 4), preset("sweater").material, frictionless(), o);
    FAIL() << "no error";
  } catch (const NumericalError& e) {
    EXPECT_NE(std::string(e.what()).find("zero-force mount"), std::string::npos) << e.what();
  }
}

TEST(Sensitivity, RefusedWhereTheDerivativeIsNotTheEquilibriumsOwn) {
  const SwatchSpec spec = preset_swatch("sweater", "garter", 4, 4);
  ProtocolOptions o = options("wale", 0);
  o.sensitivities = {"bending"};
  // Friction: the anchors carry the path's history.
  EXPECT_THROW(run_protocol(spec, preset("sweater").material, protocol_effects(o), o), InputError);
  o.sensitivities = {"gravity"};
  EXPECT_THROW(run_protocol(spec, preset("sweater").material, frictionless(), o), InputError);
  set_protocol_option(o, "protocol=shear");
  o.sensitivities = {"bending"};
  EXPECT_THROW(run_protocol(spec, preset("sweater").material, frictionless(), o), InputError);
  // A compensated layout is relaxed with the material itself: its rest shape
  // moves with k_b, which the fixed-layout derivative leaves out. Refused
  // before the (costly) compensation runs.
  set_protocol_option(o, "protocol=tensile");
  set_protocol_option(o, "compensate=true");
  try {
    run_protocol(spec, preset("sweater").material, frictionless(), o);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("compensate"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace knitcal
