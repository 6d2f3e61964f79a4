// Protocol physics on small swatches (PROTOCOLS.md): tensile, shear, bend,
// release and the rib's regimes, plus the protocol's bad-input errors. The
// figures each test measures are printed.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <map>

#include "protocols/protocol.hpp"
#include "sim/configuration.hpp"
#include "sim/errors.hpp"
#include "sim/hdf5_io.hpp"
#include "sim/presets.hpp"

namespace knitcal {
namespace {

Material sweater() { return preset("sweater").material; }

ProtocolResult run(const std::string& pattern, int courses, int wales, const std::vector<std::string>& sets,
                   const std::string& effects = "", const Material& material = sweater()) {
  ProtocolOptions o;
  for (const std::string& s : sets) set_protocol_option(o, s);
  Effects e = protocol_effects(o);
  if (!effects.empty()) e.apply(effects);
  const ProtocolResult r = run_protocol(preset_swatch("sweater", pattern, courses, wales), material, e, o);
  std::printf("%s %s %d×%d [%s] effects %s: %zu samples, %d load steps, %d Newton iterations, %d failed solves, "
              "%.2f s%s%s\n",
              to_string(o.kind).c_str(), to_string(o.direction).c_str(), courses, wales, pattern.c_str(),
              e.to_string().c_str(), r.curve.size(), r.load_steps, r.newton_iterations, r.failed_solves, r.wall_s,
              r.complete ? "" : ", incomplete: ", r.stop_reason.c_str());
  return r;
}

// Cached runs shared by several tests (each costs seconds).
const ProtocolResult& cached(const std::string& key, const std::function<ProtocolResult()>& make) {
  static std::map<std::string, ProtocolResult> cache;
  auto it = cache.find(key);
  if (it == cache.end()) it = cache.emplace(key, make()).first;
  return it->second;
}

double kes(const ProtocolResult& r, const std::string& name) {
  for (const KesFigure& k : r.kes)
    if (k.name == name) return k.value;
  return NAN;
}

const std::vector<std::string> kTensile = {"protocol=tensile", "direction=wale", "max_force_N_per_m=5",
                                           "load_steps=15"};

const ProtocolResult& tensile_frictionless() {
  return cached("tensile-off", [] { return run("garter", 6, 6, kTensile, "-friction"); });
}
const ProtocolResult& tensile_friction() {
  return cached("tensile-on", [] { return run("garter", 6, 6, kTensile); });
}

// The loading branch starts at ≈ 0 force (the mount finds the zero-force
// gauge) and rises monotonically to F_m.
TEST(Tensile, LoadingStartsAtZeroAndIsMonotone) {
  const ProtocolResult& r = tensile_frictionless();
  ASSERT_TRUE(r.complete) << r.stop_reason;
  const Curve load = r.curve.select(Branch::Load);
  ASSERT_GE(load.size(), 15u);
  const double fm = 5.0;
  std::printf("  force at zero strain %.4f N/m; at the end %.3f N/m, strain %.4f\n", load.y.front(), load.y.back(),
              load.x.back());
  EXPECT_LT(std::abs(load.y.front()), 0.02 * fm);
  double worst_drop = 0;
  for (size_t i = 1; i < load.size(); ++i) {
    EXPECT_GT(load.x[i], load.x[i - 1]);
    worst_drop = std::max(worst_drop, load.y[i - 1] - load.y[i]);
  }
  std::printf("  largest force drop between loading samples %.4f N/m\n", worst_drop);
  EXPECT_LE(worst_drop, 0.01 * fm) << "loading curve is not monotone";
  EXPECT_GE(load.y.back(), fm * 0.999);
  EXPECT_LE(load.y.back(), fm * 1.02);
  EXPECT_FALSE(r.curve.select(Branch::Unload).empty());
}

// Newton iterations of a run's own solves (restored stages excluded, as in
// ProtocolResult::newton_iterations) or of all of them.
int logged_iterations(const ProtocolResult& r, bool with_restored = false) {
  int n = 0;
  for (const SolveRecord& s : r.solves)
    if (with_restored || !s.restored) n += s.newton_iterations;
  return n;
}

// The solve log accounts for every Newton iteration of the run, in order:
// the mount first (before any sample), then the load steps, each tied to
// the sample it led to; and it is written to /solves.
TEST(Tensile, SolveLogAccountsForEveryNewtonIteration) {
  const ProtocolResult& r = tensile_frictionless();
  ASSERT_TRUE(r.complete) << r.stop_reason;
  ASSERT_FALSE(r.solves.empty());
  EXPECT_EQ(logged_iterations(r), r.newton_iterations);
  EXPECT_EQ(r.solves.front().sample, 0) << "the mount comes before the first sample";
  int failed = 0, most = 0;
  size_t most_at = 0;
  for (size_t i = 0; i < r.solves.size(); ++i) {
    const SolveRecord& s = r.solves[i];
    EXPECT_FALSE(s.dynamic || s.restored);
    EXPECT_LE(s.sample, static_cast<int>(r.curve.size()));
    if (i > 0) EXPECT_GE(s.sample, r.solves[i - 1].sample);
    if (s.converged) EXPECT_LE(s.residual, 1e-6);
    failed += s.converged ? 0 : 1;
    if (s.sample > 0 && s.newton_iterations > most) {
      most = s.newton_iterations;
      most_at = i;
    }
  }
  EXPECT_GE(failed, r.failed_solves);
  // Every recorded sample after the first was preceded by a converged solve.
  for (size_t k = 1; k < r.curve.size(); ++k)
    EXPECT_TRUE(std::any_of(r.solves.begin(), r.solves.end(),
                            [&](const SolveRecord& s) { return s.sample == static_cast<int>(k) && s.converged; }))
        << "sample " << k;
  std::printf("  %zu solves, %d Newton iterations (mount %d); the largest load step %d, at strain %.3f\n",
              r.solves.size(), r.newton_iterations, r.solves.front().newton_iterations, most,
              r.curve.x[std::min<size_t>(r.solves[most_at].sample, r.curve.size() - 1)]);

  const std::string path = ::testing::TempDir() + "solve_log.h5";
  write_protocol_result(path, r, "test");
  const h5::File f = h5::File::open(path);
  const std::vector<std::int32_t> its = f.read_ints("/solves/newton_iterations");
  const std::vector<std::int32_t> sample = f.read_ints("/solves/sample");
  const std::vector<double> residual = f.read_doubles("/solves/residual");
  std::remove(path.c_str());
  ASSERT_EQ(its.size(), r.solves.size());
  ASSERT_EQ(sample.size(), r.solves.size());
  ASSERT_EQ(residual.size(), r.solves.size());
  long sum = 0;
  for (size_t i = 0; i < its.size(); ++i) {
    sum += its[i];
    EXPECT_EQ(sample[i], r.solves[i].sample);
    EXPECT_EQ(residual[i], r.solves[i].residual);
  }
  EXPECT_EQ(sum, r.newton_iterations);
}

// Without friction the cycle is nearly reversible; with friction it shows a
// clear hysteresis. Measured: RT 92 % without friction (the residual loss is
// elastic snap-through between neighbouring equilibria, README), ≈ 10 % with it.
TEST(Tensile, FrictionMakesTheHysteresis) {
  const ProtocolResult& off = tensile_frictionless();
  const ProtocolResult& on = tensile_friction();
  ASSERT_TRUE(off.complete && on.complete);
  const double rt_off = kes(off, "RT"), rt_on = kes(on, "RT");
  std::printf("  RT without friction %.1f %%, with friction %.1f %%; EMT %.2f %% / %.2f %%\n", rt_off, rt_on,
              100 * kes(off, "EMT"), 100 * kes(on, "EMT"));
  EXPECT_GE(rt_off, 85.0);
  EXPECT_LE(rt_off, 101.0);
  EXPECT_LT(rt_on, rt_off - 30.0);
}

// Preconditioning cycles (a lab's conditioning of a specimen) run the same
// cycle unrecorded first. The first recorded loading then starts where a
// plain run's unloading ended (the same path, so the same state), and after
// one cycle the frictionless swatch has settled: its recorded cycle closes on
// itself, where the plain run's first cycle does not return to its start
// (the elastic snaps of the README's findings leave it in another state).
TEST(Tensile, PreconditionedCycleStartsWhereTheFirstEndedAndCloses) {
  const ProtocolResult& plain = tensile_frictionless();
  std::vector<std::string> sets = kTensile;
  sets.push_back("preconditioning_cycles=1");
  const ProtocolResult pre = run("garter", 6, 6, sets, "-friction");
  ASSERT_TRUE(plain.complete && pre.complete) << pre.stop_reason;
  const Curve pl = plain.curve.select(Branch::Load), pu = plain.curve.select(Branch::Unload);
  const Curve ql = pre.curve.select(Branch::Load), qu = pre.curve.select(Branch::Unload);
  const double fm = 5.0;
  std::printf("  force at zero strain, N/m: plain %.5f → %.5f; preconditioned %.5f → %.5f; RT %.2f %% → %.2f %%\n",
              pl.y.front(), pu.y.back(), ql.y.front(), qu.y.back(), kes(plain, "RT"), kes(pre, "RT"));
  EXPECT_GT(std::abs(pu.y.back() - pl.y.front()), 1e-3 * fm)
      << "the plain first cycle closes: this case no longer shows what preconditioning changes";
  EXPECT_NEAR(ql.y.front(), pu.y.back(), 1e-3 * fm) << "preconditioning did not run the plain cycle";
  EXPECT_NEAR(qu.y.back(), ql.y.front(), 1e-3 * fm) << "the preconditioned cycle does not close";
  // Its load steps are the recorded cycle's plus about as many as the plain cycle took.
  const int recorded_steps = static_cast<int>(ql.size() - 1 + qu.size());
  EXPECT_NEAR(pre.load_steps - recorded_steps, plain.load_steps, 0.1 * plain.load_steps);
}

const std::vector<std::string> kShear = {"protocol=shear", "load_steps=8", "shear_angle_deg=8"};
const ProtocolResult& shear_frictionless() {
  return cached("shear-off", [] { return run("garter", 6, 6, kShear, "-friction"); });
}

// Shear of garter is odd-symmetric: F(−φ) ≈ −F(φ) (measured within 5.3 % of
// the peak without friction).
TEST(Shear, GarterIsOddSymmetric) {
  const ProtocolResult& r = shear_frictionless();
  ASSERT_TRUE(r.complete) << r.stop_reason;
  auto at = [&](double phi) {
    for (size_t i = 0; i < r.curve.size(); ++i)
      if (std::abs(r.curve.x[i] - phi) < 1e-9 && r.curve.branch[i] == Branch::Load) return r.curve.y[i];
    return std::nan("");
  };
  const double peak = std::max(std::abs(at(8)), std::abs(at(-8)));
  ASSERT_GT(peak, 0);
  for (double phi : {2.0, 4.0, 8.0}) {
    const double asym = std::abs(at(phi) + at(-phi)) / peak;
    std::printf("  F(%+.0f°) = %.4f, F(%+.0f°) = %.4f N/m, asymmetry %.1f %% of the peak\n", phi, at(phi), -phi,
                at(-phi), 100 * asym);
    EXPECT_LT(asym, 0.15);
  }
  EXPECT_GT(at(8), 0);
  EXPECT_GT(kes(r, "G"), 0);
  std::printf("  G %.4f N/m/deg, 2HG %.4f, 2HG5 %.4f N/m\n", kes(r, "G"), kes(r, "2HG"), kes(r, "2HG5"));
}

const std::vector<double>& column(const ProtocolResult& r, const std::string& name) {
  for (const auto& [n, values] : r.extra_columns)
    if (n == name) return values;
  static const std::vector<double> none;
  return none;
}

// KES-FB1 shears under a constant pre-tension W (a dead weight): the normal
// reaction stays at W through the whole cycle, and clamp B comes in as the
// clamps' offset grows, the specimen keeping its length along the diagonal
// (1 − cos 8° = 0.97 % of the separation). Holding the separation instead
// lengthens the specimen by 1/cos φ − 1 and the tension rises several-fold
// (measured 51.7 N/m at 8° from W = 9.8), its sideways component then
// most of the "shear force".
TEST(Shear, DeadWeightHoldsThePretension) {
  const ProtocolResult& r = shear_frictionless();
  ASSERT_TRUE(r.complete) << r.stop_reason;
  std::vector<std::string> sets = kShear;
  sets.push_back("constant_pretension=false");
  const ProtocolResult held = run("garter", 6, 6, sets, "-friction");
  ASSERT_TRUE(held.complete) << held.stop_reason;
  const double W = r.options.pretension_N_per_m, tol = r.options.pretension_tolerance * W;
  const std::vector<double>& t = column(r, "normal_force_N_per_m");
  const std::vector<double>& n = column(r, "normal_strain");
  const std::vector<double>& t_held = column(held, "normal_force_N_per_m");
  ASSERT_EQ(t.size(), r.curve.size());
  ASSERT_EQ(n.size(), r.curve.size());
  ASSERT_EQ(t_held.size(), held.curve.size());
  EXPECT_EQ(r.pretension_misses, 0);
  double worst = 0, peak_held = 0;
  for (double v : t) worst = std::max(worst, std::abs(v - W));
  for (double v : t_held) peak_held = std::max(peak_held, v);
  EXPECT_LE(worst, tol * (1 + 1e-9));
  const double contraction = 1 - std::cos(8 * M_PI / 180);
  double n8 = NAN, f8 = NAN, f8_held = NAN;
  for (size_t i = 0; i < r.curve.size(); ++i)
    if (std::abs(r.curve.x[i] - 8) < 1e-9 && r.curve.branch[i] == Branch::Load) {
      n8 = n[i];
      f8 = r.curve.y[i];
      f8_held = held.curve.y[i];
    }
  std::printf("  constant W: |T − W| ≤ %.3f N/m over the cycle (%d corrections), clamp B's normal strain at 8° %.5f "
              "(1 − cos 8° = %.5f), F(8°) %.3f N/m, G %.4f; held separation: T up to %.2f N/m, F(8°) %.3f N/m, "
              "G %.4f\n",
              worst, r.pretension_corrections, n8, contraction, f8, kes(r, "G"), peak_held, f8_held, kes(held, "G"));
  EXPECT_LT(n8, -0.5 * contraction);
  EXPECT_GT(n8, -1.5 * contraction);
  EXPECT_GT(peak_held, 2 * W) << "the held separation no longer raises the tension: the contrast is gone";
  EXPECT_LT(f8, 0.5 * f8_held);

  // A dynamic run (--rate) retakes a corrected step: T stays at W there too,
  // from a pre-tension hung on statically.
  const ProtocolResult dyn =
      run("garter", 4, 4, {"protocol=shear", "load_steps=4", "unload=false", "rate=20"}, "-friction");
  ASSERT_TRUE(dyn.complete) << dyn.stop_reason;
  const std::vector<double>& t_dyn = column(dyn, "normal_force_N_per_m");
  ASSERT_EQ(t_dyn.size(), dyn.curve.size());
  double worst_dyn = 0;
  for (double v : t_dyn) worst_dyn = std::max(worst_dyn, std::abs(v - W));
  std::printf("  dynamic (4 × 4, 20 deg/s): |T − W| ≤ %.3f N/m, %d corrections, %d misses\n", worst_dyn,
              dyn.pretension_corrections, dyn.pretension_misses);
  EXPECT_EQ(dyn.pretension_misses, 0);
  EXPECT_GT(dyn.pretension_corrections, 0) << "no dynamic step was retaken: the retake is not exercised";
  EXPECT_LE(worst_dyn, tol * (1 + 1e-9));
  EXPECT_NEAR(dyn.pretension_max_deviation_N_per_m, worst_dyn, 1e-12);

  // With friction (the protocol's own effects) each correction solves with
  // the anchors of the step's start: the tension is held there too.
  const ProtocolResult fr = run("garter", 6, 6, kShear);
  ASSERT_TRUE(fr.complete) << fr.stop_reason;
  const std::vector<double>& t_fr = column(fr, "normal_force_N_per_m");
  ASSERT_EQ(t_fr.size(), fr.curve.size());
  double worst_fr = 0;
  for (double v : t_fr) worst_fr = std::max(worst_fr, std::abs(v - W));
  std::printf("  friction on (6 × 6): |T − W| ≤ %.3f N/m, %d corrections, %d misses, G %.4f\n", worst_fr,
              fr.pretension_corrections, fr.pretension_misses, kes(fr, "G"));
  EXPECT_EQ(fr.pretension_misses, 0);
  EXPECT_LE(worst_fr, tol * (1 + 1e-9));
}

// A dead weight of zero leaves clamp B nowhere in particular along the pull
// of a slack knit: refused, naming the key.
TEST(ProtocolErrors, ZeroDeadWeightIsRefused) {
  ProtocolOptions o;
  set_protocol_option(o, "protocol=shear");
  set_protocol_option(o, "pretension_N_per_m=0");
  const std::string why = o.validate();
  EXPECT_NE(why.find("pretension_N_per_m"), std::string::npos) << why;
  set_protocol_option(o, "constant_pretension=false");
  EXPECT_EQ(o.validate(), "");
}

// unload = false runs shear and bending's first leg only (0 → +max, what a
// fit of the loading curve needs), and that leg is the full cycle's first
// leg sample for sample: the same path, three legs fewer.
TEST(Shear, WithoutUnloadRunsTheFirstLegOnly) {
  for (const char* protocol : {"protocol=shear", "protocol=bend"}) {
    const bool shear = std::string(protocol) == "protocol=shear";
    const std::vector<std::string> sets = {protocol, "load_steps=4",
                                           shear ? "shear_angle_deg=6" : "max_curvature_per_m=200"};
    const ProtocolResult full = run("garter", 4, 4, sets, "-friction");
    std::vector<std::string> one_leg = sets;
    one_leg.push_back("unload=false");
    const ProtocolResult first = run("garter", 4, 4, one_leg, "-friction");
    ASSERT_TRUE(full.complete && first.complete) << full.stop_reason << first.stop_reason;
    EXPECT_EQ(full.load_steps - first.load_steps, 3 * 4);  // (shear's pre-tension steps count in both)
    ASSERT_EQ(first.curve.size(), 5u);
    double peak = 0;
    for (double y : full.curve.y) peak = std::max(peak, std::abs(y));
    for (size_t i = 0; i < first.curve.size(); ++i) {
      EXPECT_EQ(first.curve.branch[i], Branch::Load);
      EXPECT_EQ(first.curve.x[i], full.curve.x[i]);
      EXPECT_NEAR(first.curve.y[i], full.curve.y[i], 1e-9 * peak) << protocol << " sample " << i;
    }
    EXPECT_GT(first.curve.x.back(), 0);
    // Frames: the start and the extreme (no "end" back at zero).
    ASSERT_EQ(first.frames.size(), 2u);
    EXPECT_EQ(first.frames[0].label, "start");
    EXPECT_EQ(first.frames[1].label, "extreme");
    // KES: the slope from the + side; no hysteresis without the return leg.
    const double slope = kes(first, shear ? "G" : "B"), width = kes(first, shear ? "2HG" : "2HB");
    EXPECT_TRUE(std::isfinite(slope) && slope > 0) << slope;
    EXPECT_TRUE(std::isnan(width)) << width;
    std::printf("  %s: first leg %.2f s against %.2f s for the cycle; %s %.4g (cycle %.4g)\n", protocol, first.wall_s,
                full.wall_s, shear ? "G" : "B", slope, kes(full, shear ? "G" : "B"));
  }
}

// Pure bending of garter is odd-symmetric and gives a positive rigidity of
// the magnitude knits have (KES B ≈ 0.01–0.1 gf·cm²/cm).
TEST(Bend, GarterIsOddSymmetric) {
  const ProtocolResult r = run("garter", 5, 5, {"protocol=bend", "load_steps=6"});
  ASSERT_TRUE(r.complete) << r.stop_reason;
  // The 1 cm gauge on 5 loops of 3 mm: clamps one row deep, 4 loops (12 mm)
  // free, which the result records (the mounted swatch's own length).
  ASSERT_TRUE(r.bend_gauge_effective_m.has_value());
  std::printf("  free length between the clamps %.3f mm\n", 1e3 * *r.bend_gauge_effective_m);
  EXPECT_NEAR(*r.bend_gauge_effective_m, 12e-3, 1.5e-3);
  double plus = NAN, minus = NAN;
  for (size_t i = 0; i < r.curve.size(); ++i) {
    if (r.curve.branch[i] != Branch::Load) continue;
    if (std::abs(r.curve.x[i] - 250) < 1e-9) plus = r.curve.y[i];
    if (std::abs(r.curve.x[i] + 250) < 1e-9) minus = r.curve.y[i];
  }
  const double asym = std::abs(plus + minus) / std::max(std::abs(plus), std::abs(minus));
  std::printf("  M(+2.5/cm) = %.3g, M(−2.5/cm) = %.3g N·m/m, asymmetry %.1f %%; B = %.3g N·m²/m (%.4f gf·cm²/cm)\n",
              plus, minus, 100 * asym, kes(r, "B"), kes(r, "B") / kGfCm2PerCm_in_N_m2_per_m);
  EXPECT_GT(plus, 0);
  EXPECT_LT(minus, 0);
  EXPECT_LT(asym, 0.25);
  EXPECT_GT(kes(r, "B"), 0);
}

// 2×2 rib stretched across the wales: three regimes, each slope clearly
// above the previous one.
TEST(Tensile, RibAcrossTheWalesHasThreeRegimes) {
  const ProtocolResult r = run("rib2x2", 6, 8,
                               {"protocol=tensile", "direction=course", "max_force_N_per_m=1000", "max_strain=1.0",
                                "load_steps=8", "unload=false", "regimes=true"},
                               "-friction");
  // Driven to 100 % strain (the force target is out of reach on purpose).
  ASSERT_NEAR(r.curve.x.back(), 1.0, 1e-9) << r.stop_reason;
  ASSERT_TRUE(r.regimes.has_value());
  const Regimes& g = *r.regimes;
  std::printf("  breaks at strain %.3f and %.3f; slopes %.4g, %.4g, %.4g N/m (ratios %.2f, %.2f)\n", g.breaks[0],
              g.breaks[1], g.slopes[0], g.slopes[1], g.slopes[2], g.slopes[1] / g.slopes[0],
              g.slopes[2] / g.slopes[1]);
  EXPECT_GT(g.slopes[0], 0);
  EXPECT_GT(g.slopes[1], 2 * g.slopes[0]);
  EXPECT_GT(g.slopes[2], 2 * g.slopes[1]);
}

// predictor = "tangent" warm-starts each load step with the equilibrium's
// first-order motion. On a small, reversible cycle (one equilibrium branch)
// it follows the affine predictor's path to within the mount's zero-force
// tolerance (1e-3 N/m) in fewer Newton iterations; an unknown predictor is
// refused.
TEST(Tensile, TangentPredictorFollowsTheSamePathInFewerIterations) {
  const std::vector<std::string> sets = {"protocol=tensile", "max_force_N_per_m=0.2", "load_steps=10"};
  std::vector<std::string> tangent_sets = sets;
  tangent_sets.push_back("predictor=tangent");
  const ProtocolResult affine = run("garter", 4, 4, sets, "-friction");
  const ProtocolResult tangent = run("garter", 4, 4, tangent_sets, "-friction");
  ASSERT_TRUE(affine.complete && tangent.complete);
  ASSERT_EQ(affine.curve.size(), tangent.curve.size());
  double dx = 0, dy = 0;
  for (size_t i = 0; i < affine.curve.size(); ++i) {
    dx = std::max(dx, std::abs(affine.curve.x[i] - tangent.curve.x[i]));
    dy = std::max(dy, std::abs(affine.curve.y[i] - tangent.curve.y[i]));
  }
  std::printf("  affine %d, tangent %d Newton iterations; curves differ by ≤ %.2g in strain, %.2g N/m\n",
              affine.newton_iterations, tangent.newton_iterations, dx, dy);
  EXPECT_LT(dx, 1e-4);
  EXPECT_LT(dy, 1e-3);
  EXPECT_LT(tangent.newton_iterations, affine.newton_iterations);
  ProtocolOptions o;
  EXPECT_THROW(set_protocol_option(o, "predictor=quadratic"), ConfigError);
}

// Swing: a 4 × 12 garter hanging from its top clamp, its bottom deflected
// across the swatch by 5 mm and let go, decays towards the hanging state,
// and Rayleigh's α (αM, which damps nearly rigid motion) changes the curve
// by a few per cent of the amplitude — against ~1e-4 of the curve in the
// tensile rates (README, Fitting). Without gravity it is refused.
TEST(Swing, HangingSwatchDecaysAndAlphaShowsInTheCurve) {
  auto swing = [](double alpha) {
    ProtocolOptions o;
    for (const char* s : {"protocol=swing", "load_steps=5", "swing_amplitude_m=0.005", "swing_s=0.3", "frames=0"})
      set_protocol_option(o, s);
    Effects e = protocol_effects(o);
    EXPECT_TRUE(e.gravity && e.inertia && e.damping);
    e.apply("-friction");
    Material m = sweater();
    m.bending_stiffness_N_m2 = 5e-9;
    m.wrapping_stiffness_N = 0.03;
    m.rayleigh_alpha_per_s = alpha;
    return run_protocol(preset_swatch("sweater", "garter", 12, 4), m, e, o);
  };
  const ProtocolResult a = swing(10), b = swing(20);
  ASSERT_TRUE(a.complete && b.complete) << a.stop_reason << b.stop_reason;
  EXPECT_EQ(a.curve.x_name, "time_s");
  EXPECT_EQ(a.curve.y_name, "deflection_m");
  ASSERT_EQ(a.curve.size(), b.curve.size());
  ASSERT_GT(a.curve.size(), 250u);
  EXPECT_NEAR(a.curve.y.front(), 0.005, 1e-6);  // let go from the deflected clamp
  EXPECT_NEAR(a.curve.x.back(), 0.3, 1e-9);
  EXPECT_LT(std::abs(a.curve.y.back()), 0.5 * a.curve.y.front());  // decays towards the hanging state
  double gap = 0;
  for (size_t i = 0; i < a.curve.size(); ++i) gap = std::max(gap, std::abs(a.curve.y[i] - b.curve.y[i]));
  std::printf("  swing: deflection %.3f → %.3f mm in 0.3 s; α 10 → 20 1/s changes it by up to %.3f mm (%.1f %% of the "
              "amplitude)\n",
              1e3 * a.curve.y.front(), 1e3 * a.curve.y.back(), 1e3 * gap, 100 * gap / 0.005);
  EXPECT_GT(gap, 0.02 * 0.005);

  ProtocolOptions o;
  set_protocol_option(o, "protocol=swing");
  Effects e = protocol_effects(o);
  e.apply("-gravity");
  EXPECT_THROW(run_protocol(preset_swatch("sweater", "garter", 6, 4), sweater(), e, o), ConfigError);
}

// Swing across the wales (clamps on the first and last wale): the swatch
// hangs along −x, decays the same way, and the result file records the
// gravity vector the run simulated (turned along the swatch), not the
// material's.
TEST(Swing, CourseDirectionHangsAlongTheCoursesAndRecordsItsGravity) {
  ProtocolOptions o;
  for (const char* s : {"protocol=swing", "direction=course", "load_steps=5", "swing_amplitude_m=0.005",
                        "swing_s=0.3", "frames=1"})
    set_protocol_option(o, s);
  Effects e = protocol_effects(o);
  e.apply("-friction");
  Material m = sweater();
  m.gravity_m_per_s2 = Vec3(0, 0, -9.81);
  const ProtocolResult r = run_protocol(preset_swatch("sweater", "garter", 4, 12), m, e, o);
  ASSERT_TRUE(r.complete) << r.stop_reason;
  ASSERT_GT(r.curve.size(), 250u);
  EXPECT_NEAR(r.curve.y.front(), 0.005, 1e-6);
  EXPECT_LT(std::abs(r.curve.y.back()), 0.5 * r.curve.y.front());
  // It hangs in its plane along −x: the hanging state ("start") spans far
  // more in x than in z (under −z gravity the free end would hang down in z).
  ASSERT_FALSE(r.frames.empty());
  ASSERT_EQ(r.frames.front().label, "start");
  const Eigen::VectorXd& hang = r.frames.front().config;
  double lo[3] = {1e9, 1e9, 1e9}, hi[3] = {-1e9, -1e9, -1e9};
  for (int n = 0; n < static_cast<int>(hang.size() / kNodeStride); ++n)
    for (int d = 0; d < 3; ++d) {
      lo[d] = std::min(lo[d], hang[kNodeStride * n + d]);
      hi[d] = std::max(hi[d], hang[kNodeStride * n + d]);
    }
  std::printf("  course swing: deflection %.3f → %.3f mm in 0.3 s; hanging extent x %.1f mm, z %.1f mm\n",
              1e3 * r.curve.y.front(), 1e3 * r.curve.y.back(), 1e3 * (hi[0] - lo[0]), 1e3 * (hi[2] - lo[2]));
  EXPECT_LT(hi[2] - lo[2], 0.25 * (hi[0] - lo[0]));

  const std::string path = ::testing::TempDir() + "swing_course.h5";
  write_protocol_result(path, r, "test");
  const std::string config = h5::File::open(path).read_attr_string("/", "config");
  std::remove(path.c_str());
  EXPECT_NE(config.find("gravity_m_per_s2 = [-9.81, 0.0, 0.0]"), std::string::npos) << config;
}

// A run that differs from an earlier one only in Rayleigh damping (α, β)
// or the rate restores the earlier run's static stages from a shared
// StaticPrefixCache (the mount; release's stretch; swing's hang and
// deflection) and gives bitwise the curve, frames and figures it gives
// without the cache, with fewer Newton iterations of its own. Another
// material (k_b one part in 1e12 off) or a quasi-static run reuses nothing.
TEST(StaticPrefixCache, RunsThatDifferInDampingOrRateReuseTheStaticStagesBitwise) {
  struct Case {
    const char* name;
    int courses, wales;
    std::vector<std::string> sets;
    const char* effects;
    const char* second_rate;  // the second run's rate ("" keeps the first's)
    int stages;               // static stages kept: the mount, and release's or swing's own
  };
  const std::vector<Case> cases = {
      {"swing", 8, 3, {"protocol=swing", "load_steps=3", "swing_amplitude_m=0.003", "swing_s=0.02", "frames=1"},
       "-friction", "", 2},
      {"tensile at a rate", 4, 4,
       {"protocol=tensile", "direction=wale", "max_force_N_per_m=0.5", "load_steps=4", "rate=5", "frames=1"}, "",
       "rate=20", 1},
      {"release", 4, 4,
       {"protocol=release", "load_steps=4", "release_strain=0.2", "hold_s=0.004", "recovery_s=0.01", "frames=1"},
       "", "", 2},
  };
  auto same = [](const ProtocolResult& a, const ProtocolResult& b) {
    bool frames = a.frames.size() == b.frames.size();
    for (size_t i = 0; frames && i < a.frames.size(); ++i)
      frames = a.frames[i].label == b.frames[i].label && a.frames[i].x == b.frames[i].x &&
               a.frames[i].config == b.frames[i].config;
    const bool release = a.release.has_value() == b.release.has_value() &&
                         (!a.release || (a.release->residual_strain_after_recovery ==
                                             b.release->residual_strain_after_recovery &&
                                         a.release->recovery.y == b.release->recovery.y));
    return a.curve.x == b.curve.x && a.curve.y == b.curve.y && a.curve.branch == b.curve.branch &&
           a.term_energy == b.term_energy && a.load_steps == b.load_steps && a.complete == b.complete &&
           frames && release;
  };
  for (const Case& c : cases) {
    Material first = sweater(), second = sweater();
    second.rayleigh_alpha_per_s = 3 * first.rayleigh_alpha_per_s;
    second.rayleigh_beta_s = first.rayleigh_beta_s / 3;
    ProtocolOptions o1, o2;
    for (const std::string& s : c.sets) set_protocol_option(o1, s);
    o2 = o1;
    if (*c.second_rate) set_protocol_option(o2, c.second_rate);
    Effects e = protocol_effects(o1);
    if (*c.effects) e.apply(c.effects);
    const SwatchSpec spec = preset_swatch("sweater", "garter", c.courses, c.wales);
    const ProtocolResult plain1 = run_protocol(spec, first, e, o1), plain2 = run_protocol(spec, second, e, o2);
    StaticPrefixCache prefixes;
    const ProtocolResult cached1 = run_protocol(spec, first, e, o1, {}, {}, &prefixes);
    const int stored = prefixes.stores();
    const ProtocolResult cached2 = run_protocol(spec, second, e, o2, {}, {}, &prefixes);
    const int hits = prefixes.hits();
    Material other = second;
    other.bending_stiffness_N_m2 *= 1 + 1e-12;
    const ProtocolResult cached3 = run_protocol(spec, other, e, o2, {}, {}, &prefixes);
    std::printf("  %s: %zu samples; stages stored %d, restored %d; Newton iterations %d plain, %d with the stages "
                "restored; another k_b restored %d more\n",
                c.name, plain2.curve.size(), stored, hits, plain2.newton_iterations, cached2.newton_iterations,
                prefixes.hits() - hits);
    ASSERT_TRUE(plain1.complete && plain2.complete) << c.name << ": " << plain1.stop_reason << plain2.stop_reason;
    EXPECT_FALSE(same(plain1, plain2)) << c.name << ": α, β (or the rate) do not change this run";
    EXPECT_TRUE(same(cached1, plain1)) << c.name;
    EXPECT_TRUE(same(cached2, plain2)) << c.name;
    EXPECT_EQ(stored, c.stages) << c.name;
    EXPECT_EQ(hits, c.stages) << c.name << ": not every stage was restored";
    EXPECT_LT(cached2.newton_iterations, plain2.newton_iterations) << c.name;
    EXPECT_EQ(prefixes.hits(), hits) << c.name << ": another material restored a stage";
    EXPECT_TRUE(cached3.complete) << c.name;
    // The restored run's solve log is the plain run's, solve for solve: the
    // stages' solves flagged restored, and its own iterations the rest.
    for (const ProtocolResult* x : {&plain1, &plain2, &cached1, &cached2, &cached3})
      EXPECT_EQ(logged_iterations(*x), x->newton_iterations) << c.name;
    EXPECT_EQ(logged_iterations(cached2, true), plain2.newton_iterations) << c.name;
    ASSERT_EQ(cached2.solves.size(), plain2.solves.size()) << c.name;
    size_t restored = 0;
    for (size_t i = 0; i < cached2.solves.size(); ++i) {
      const SolveRecord &a = cached2.solves[i], &b = plain2.solves[i];
      EXPECT_TRUE(a.newton_iterations == b.newton_iterations && a.residual == b.residual &&
                  a.sample == b.sample && a.dynamic == b.dynamic && a.converged == b.converged)
          << c.name << ": solve " << i;
      EXPECT_FALSE(b.restored || cached1.solves[std::min(i, cached1.solves.size() - 1)].restored) << c.name;
      if (a.restored) {
        EXPECT_EQ(i, restored) << c.name << ": restored solves come first";
        ++restored;
      }
    }
    EXPECT_GT(restored, 0u) << c.name;
    EXPECT_LT(restored, cached2.solves.size()) << c.name;
  }
  // A quasi-static run keeps nothing: its curve does not depend on α, β.
  ProtocolOptions o;
  for (const char* s : {"protocol=tensile", "max_force_N_per_m=0.5", "load_steps=3"}) set_protocol_option(o, s);
  StaticPrefixCache prefixes;
  run_protocol(preset_swatch("sweater", "garter", 4, 4), sweater(), protocol_effects(o), o, {}, {}, &prefixes);
  EXPECT_EQ(prefixes.stores(), 0);
}

// Stretch past sliding onset, release: friction keeps a residual strain
// that recovery does not raise; without friction, or with friction large
// enough that nothing slides, the swatch returns to its free length (the
// reference: the specimen relaxed with friction holding nothing).
TEST(Release, FrictionLeavesResidualStrain) {
  const std::vector<std::string> sets = {"protocol=release", "load_steps=10", "release_strain=0.3",
                                         "recovery_s=0.1", "hold_s=0.01"};
  const ProtocolResult on = run("garter", 6, 6, sets);
  const ProtocolResult off = run("garter", 6, 6, sets, "-friction");
  Material sticky = sweater();
  sticky.friction_coefficient = 5;
  const ProtocolResult high = run("garter", 6, 6, sets, "", sticky);
  ASSERT_TRUE(on.complete && off.complete && high.complete);
  ASSERT_TRUE(on.release && off.release && high.release);
  for (const auto& [what, r] : {std::pair<const char*, const ProtocolResult*>{"friction on", &on},
                                {"friction off", &off}, {"mu = 5", &high}})
    std::printf("  %s: residual strain %.4f at release, %.4f after recovery, mean sliding %.3g mm\n", what,
                r->release->residual_strain_at_release, r->release->residual_strain_after_recovery,
                1e3 * r->release->mean_sliding_m);
  EXPECT_GT(on.release->residual_strain_after_recovery, 0.05);
  EXPECT_LE(on.release->residual_strain_after_recovery, on.release->residual_strain_at_release + 1e-3);
  EXPECT_LT(std::abs(off.release->residual_strain_after_recovery), 0.01);
  // Measured −0.014: nothing slides (mean sliding 2e-4 mm); the loaded
  // swatch comes back on a neighbouring equilibrium (Protocols, RT < 100 %).
  EXPECT_LT(std::abs(high.release->residual_strain_after_recovery), 0.03);
  EXPECT_LT(high.release->mean_sliding_m, 0.01 * on.release->mean_sliding_m);
  EXPECT_GT(on.release->recovery.size(), 50u);
}

// With consistent friction (stick and slip solved within each solve) the
// recovery only lets the residual strain fall, as a knit's does.
TEST(Release, ConsistentFrictionResidualStrainFallsDuringRecovery) {
  const ProtocolResult r = run("garter", 6, 6,
                               {"protocol=release", "load_steps=10", "release_strain=0.3", "recovery_s=0.1",
                                "hold_s=0.01", "consistent_friction=true"});
  ASSERT_TRUE(r.complete && r.release);
  const Curve& rec = r.release->recovery;
  double largest_rise = 0;
  for (size_t i = 1; i < rec.size(); ++i) largest_rise = std::max(largest_rise, rec.y[i] - rec.y[i - 1]);
  std::printf("  consistent friction: residual strain %.4f at release, %.4f after recovery, mean sliding %.3g mm; "
              "largest rise between recovery samples %.2e\n",
              r.release->residual_strain_at_release, r.release->residual_strain_after_recovery,
              1e3 * r.release->mean_sliding_m, largest_rise);
  EXPECT_GT(r.release->residual_strain_at_release, 0.05);
  EXPECT_LT(r.release->residual_strain_after_recovery, r.release->residual_strain_at_release - 0.05);
  EXPECT_LT(largest_rise, 1e-4);
}

TEST(ProtocolErrors, UnreachableForceKeepsThePartialCurve) {
  const ProtocolResult r = run("garter", 4, 4,
                               {"protocol=tensile", "max_force_N_per_m=1e6", "max_strain=0.1", "load_steps=4"},
                               "-friction");
  EXPECT_FALSE(r.complete);
  EXPECT_NE(r.stop_reason.find("did not reach the target force"), std::string::npos) << r.stop_reason;
  EXPECT_GE(r.curve.size(), 4u);
  EXPECT_NEAR(r.curve.x.back(), 0.1, 1e-12);
}

// A stop requested mid-run (what `knitcal run` does on SIGINT) ends the run
// at its next load step, incomplete, with the curve loaded so far.
TEST(ProtocolErrors, StopRequestKeepsTheCurveSoFar) {
  ProtocolOptions o;
  for (const char* s : {"protocol=tensile", "max_force_N_per_m=5", "load_steps=10", "frames=0"})
    set_protocol_option(o, s);
  Effects e = protocol_effects(o);
  e.apply("-friction");
  int loading_calls = 0;
  const ProtocolResult r =
      run_protocol(preset_swatch("sweater", "garter", 4, 4), sweater(), e, o, [&](double, const std::string& m) {
        if (m == "loading" && ++loading_calls == 3) request_protocol_stop();
      });
  EXPECT_TRUE(protocol_stop_requested());
  clear_protocol_stop();
  EXPECT_FALSE(r.complete);
  EXPECT_NE(r.stop_reason.find("interrupted"), std::string::npos) << r.stop_reason;
  EXPECT_GE(r.curve.size(), 3u);
  EXPECT_GT(r.curve.x.back(), 0);
  for (Branch b : r.curve.branch) EXPECT_EQ(b, Branch::Load);  // it stopped while loading
  // And a run after clear_protocol_stop() goes to the end.
  const ProtocolResult again = run_protocol(preset_swatch("sweater", "garter", 4, 4), sweater(), e, o);
  EXPECT_TRUE(again.complete) << again.stop_reason;
}

// turn_at_max_strain: the same unreachable force, but the cycle turns at
// max_strain and unloads through the loading strains, complete.
TEST(Tensile, StrainControlledCycleTurnsAtMaxStrain) {
  const ProtocolResult r = run("garter", 4, 4,
                               {"protocol=tensile", "max_force_N_per_m=1e6", "max_strain=0.1", "load_steps=4",
                                "turn_at_max_strain=true"},
                               "-friction");
  EXPECT_TRUE(r.complete) << r.stop_reason;
  int load = 0, unload = 0;
  double top = 0;
  for (size_t i = 0; i < r.curve.size(); ++i) {
    (r.curve.branch[i] == Branch::Load ? load : unload)++;
    top = std::max(top, r.curve.x[i]);
  }
  EXPECT_NEAR(top, 0.1, 1e-12);
  EXPECT_EQ(unload, load - 1);  // every loading strain but the turn, back to zero
  EXPECT_NEAR(r.curve.x.back(), 0.0, 1e-12);
}

// A dynamic run is mounted as a quasi-static one: the zero-force search is
// static whatever the rate, so the curve starts from the same state and
// force. (It used to follow the rate: 0.0006 against −0.0011 N/m here.)
TEST(Tensile, DynamicRunMountsAsTheQuasiStaticOne) {
  const std::vector<std::string> sets = {"protocol=tensile", "direction=wale", "max_force_N_per_m=5",
                                         "max_strain=0.002", "load_steps=2", "unload=false", "frames=0"};
  std::vector<std::string> dynamic = sets;
  dynamic.push_back("rate=1");
  const ProtocolResult qs = run("garter", 4, 4, sets, "-friction,-gravity");
  const ProtocolResult dyn = run("garter", 4, 4, dynamic, "-friction,-gravity");
  ASSERT_FALSE(qs.curve.x.empty());
  ASSERT_FALSE(dyn.curve.x.empty());
  EXPECT_TRUE(dyn.effects.inertia);
  std::printf("[measured] mount force: quasi-static %.3g N/m, at 1 strain/s %.3g N/m\n", qs.curve.y[0], dyn.curve.y[0]);
  EXPECT_EQ(dyn.curve.x[0], 0.0);
  EXPECT_NEAR(dyn.curve.y[0], qs.curve.y[0], 1e-9);
  EXPECT_LE(std::abs(qs.curve.y[0]), 2e-3 * 5);  // the mount's tolerance
}

// The mount's relaxation flow (mount_flow_steps) makes the mounted state
// move continuously with the material where a static Newton solve from the
// layout jumps basin: a 4 × 4 garter wale pull on the fitter's fixed strain
// grid, friction off, at k_b = 1.5e-9 N·m², k_w = 0.09 N (a point of
// scripts/branch_scan where the Newton mount's curve moved by 14 % of its
// maximum for k_b × 1.002). The flow's curve must move by O(0.2 %).
TEST(Tensile, MountFlowMovesContinuouslyWithTheMaterial) {
  auto curve = [](double kb, int flow) {
    Material m = sweater();
    m.bending_stiffness_N_m2 = kb;
    m.wrapping_stiffness_N = 0.09;
    ProtocolOptions o;
    for (const std::string& s : {"protocol=tensile", "direction=wale", "max_force_N_per_m=1e9", "max_strain=0.25",
                                 "load_steps=5", "unload=false", "frames=0"})
      set_protocol_option(o, s);
    o.mount_flow_steps = flow;
    Effects e = protocol_effects(o);
    e.apply("-friction");
    return run_protocol(preset_swatch("sweater", "garter", 4, 4), m, e, o);
  };
  auto change = [](const ProtocolResult& a, const ProtocolResult& b) {
    EXPECT_EQ(a.curve.size(), b.curve.size());
    double top = 0, d = 0;
    for (size_t i = 0; i < std::min(a.curve.size(), b.curve.size()); ++i) {
      top = std::max(top, std::abs(a.curve.y[i]));
      d = std::max(d, std::abs(a.curve.y[i] - b.curve.y[i]));
    }
    return d / top;
  };
  const ProtocolResult f1 = curve(1.5e-9, 40), f2 = curve(1.5e-9 * 1.002, 40);
  const ProtocolResult n1 = curve(1.5e-9, 0), n2 = curve(1.5e-9 * 1.002, 0);
  const double flow = change(f1, f2), newton = change(n1, n2);
  std::printf("[measured] k_b x 1.002 moves the curve by %.2f %% of its maximum with the flow mount "
              "(%d Newton iterations), %.2f %% with the Newton mount (%d)\n",
              100 * flow, f1.newton_iterations, 100 * newton, n1.newton_iterations);
  EXPECT_LT(flow, 0.005);
  ASSERT_FALSE(f1.curve.y.empty());
  EXPECT_TRUE(std::isfinite(f1.curve.y.back()));
}

// On a horizontal rig (the default) gravity, when switched on, pulls the
// swatch across its plane (−z, the material's |g|); on a vertical one
// (horizontal_rig=false) it pulls along the material's vector, −y for the
// sweater preset. Checked on the rig's material, and on the mean node
// displacement at the mount, gravity on minus off: the swatch sags along
// the rig's gravity (its in-plane shifts come from the mount settling in
// another equilibrium, so only the sign along g is asserted).
TEST(Tensile, GravityActsAcrossAHorizontalRig) {
  ProtocolOptions o;
  Material tilted = sweater();
  tilted.gravity_m_per_s2 = Vec3(3, -4, 0);
  EXPECT_EQ(protocol_material(tilted, o).gravity_m_per_s2, Vec3(0, 0, -5));
  o.horizontal_rig = false;
  EXPECT_EQ(protocol_material(tilted, o).gravity_m_per_s2, Vec3(3, -4, 0));

  auto mean_shift = [](bool horizontal) {
    std::vector<std::string> sets = {"protocol=tensile", "direction=course", "max_force_N_per_m=5", "max_strain=0.02",
                                     "load_steps=2", "unload=false", "frames=1"};
    sets.push_back(std::string("horizontal_rig=") + (horizontal ? "true" : "false"));
    const ProtocolResult off = run("garter", 4, 4, sets, "-friction");
    const ProtocolResult on = run("garter", 4, 4, sets, "-friction,+gravity");
    EXPECT_FALSE(off.frames.empty());
    EXPECT_FALSE(on.frames.empty());
    Eigen::Vector3d d = Eigen::Vector3d::Zero();
    if (off.frames.empty() || on.frames.empty()) return d;
    const Eigen::VectorXd& a = off.frames.front().config;
    const Eigen::VectorXd& b = on.frames.front().config;
    const int nodes = static_cast<int>(a.size()) / kNodeStride;
    for (int n = 0; n < nodes; ++n) d += (b.segment<3>(x_index(n)) - a.segment<3>(x_index(n))) / nodes;
    return d;
  };
  const Eigen::Vector3d h = mean_shift(true), v = mean_shift(false);
  std::printf("[measured] mean shift at the mount with gravity, mm: horizontal rig (%.4f, %.4f, %.4f), "
              "vertical (%.4f, %.4f, %.4f)\n",
              1e3 * h.x(), 1e3 * h.y(), 1e3 * h.z(), 1e3 * v.x(), 1e3 * v.y(), 1e3 * v.z());
  EXPECT_LT(h.z(), 0);
  EXPECT_LT(v.y(), 0);
}

TEST(ProtocolErrors, BadOptionsNameTheKey) {
  ProtocolOptions o;
  auto message = [&](const std::string& set) {
    try {
      set_protocol_option(o, set);
      const std::string p = o.validate();
      o = ProtocolOptions{};
      return p;
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
  };
  EXPECT_NE(message("no_such_key=1").find("no_such_key"), std::string::npos);
  EXPECT_NE(message("direction=diagonal").find("diagonal"), std::string::npos);
  EXPECT_NE(message("protocol=twist").find("twist"), std::string::npos);
  EXPECT_NE(message("shear_angle_deg=60").find("shear_angle_deg"), std::string::npos);
  EXPECT_NE(message("max_curvature_per_m=-1").find("max_curvature_per_m"), std::string::npos);
  EXPECT_NE(message("load_steps=1").find("load_steps"), std::string::npos);
  EXPECT_NE(message("max_force_N_per_m=nan").find("max_force_N_per_m"), std::string::npos);
  EXPECT_NE(message("rate=-2").find("rate"), std::string::npos);
  EXPECT_NE(message("mount_flow_steps=-1").find("mount_flow_steps"), std::string::npos);
  EXPECT_NE(message("mount_flow_h0_s=0").find("mount_flow_h0_s"), std::string::npos);
  EXPECT_NE(message("mount_flow_h0_s=inf").find("mount_flow_h0_s"), std::string::npos);
  EXPECT_NE(message("preconditioning_cycles=-1").find("preconditioning_cycles"), std::string::npos);
  EXPECT_NE(message("swing_amplitude_m=-0.001").find("swing_amplitude_m"), std::string::npos);
  EXPECT_NE(message("swing_s=0").find("swing_s"), std::string::npos);
  EXPECT_NE(message("preconditioning_cycles=101").find("[0, 100]"), std::string::npos);
  {  // Preconditioning is a tensile cycle: not for shear; loading-only runs may have it.
    ProtocolOptions p;
    set_protocol_option(p, "preconditioning_cycles=2");
    set_protocol_option(p, "unload=false");
    EXPECT_EQ(p.validate(), "");
    set_protocol_option(p, "protocol=shear");
    const std::string why = p.validate();
    EXPECT_NE(why.find("preconditioning_cycles"), std::string::npos) << why;
    EXPECT_NE(why.find("shear"), std::string::npos) << why;
  }
}

TEST(ProtocolErrors, CurvatureOutOfRangeForTheSwatch) {
  ProtocolOptions o;
  set_protocol_option(o, "protocol=bend");
  set_protocol_option(o, "max_curvature_per_m=1500");
  try {
    run_protocol(preset_swatch("sweater", "garter", 8, 4), sweater(), protocol_effects(o), o);
    FAIL() << "expected an error";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("max_curvature_per_m"), std::string::npos) << e.what();
  }
}

// The clamps grip whole loops, so a 5 × 5 swatch of 3 mm loops bends 6 or
// 12 mm free; a gauge more than a loop outside that is refused before any
// run, naming the key, its value and the range (it was silently clamped).
TEST(ProtocolErrors, BendGaugeTheSwatchCannotGive) {
  for (const char* gauge : {"bend_gauge_m=0.05", "bend_gauge_m=0.0029"}) {
    ProtocolOptions o;
    set_protocol_option(o, "protocol=bend");
    set_protocol_option(o, gauge);
    try {
      run_protocol(preset_swatch("sweater", "garter", 5, 5), sweater(), protocol_effects(o), o);
      FAIL() << "expected an error for " << gauge;
    } catch (const ConfigError& e) {
      const std::string what = e.what();
      EXPECT_EQ(e.key(), "bend_gauge_m") << what;
      EXPECT_EQ(e.value(), std::string(gauge).substr(13)) << what;
      EXPECT_NE(what.find("6 to 12 mm"), std::string::npos) << what;
      EXPECT_NE(what.find("5 loops of 3 mm along the wale"), std::string::npos) << what;
    }
  }
  // Along the courses it is the wales that count.
  ProtocolOptions o;
  set_protocol_option(o, "protocol=bend");
  set_protocol_option(o, "direction=course");
  set_protocol_option(o, "bend_gauge_m=0.03");
  try {
    run_protocol(preset_swatch("sweater", "garter", 12, 4), sweater(), protocol_effects(o), o);
    FAIL() << "expected an error";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("9 to 9 mm"), std::string::npos) << e.what();
  }
}

TEST(ProtocolErrors, TomlFileErrorsNameFileAndKey) {
  try {
    parse_protocol_toml("[protocol]\nprotocol = \"tensile\"\nload_step = 10\n", "p.toml");
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("p.toml"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("load_step"), std::string::npos);
  }
  const ProtocolOptions o =
      parse_protocol_toml("[protocol]\nprotocol = \"shear\"\nload_steps = 12\n[protocol.kes]\nhg_at_deg = 1.0\n", "q");
  EXPECT_EQ(o.kind, ProtocolKind::Shear);
  EXPECT_EQ(o.load_steps, 12);
  EXPECT_DOUBLE_EQ(o.kes.hg_at_deg, 1.0);
  // The written options read back to the same text.
  EXPECT_EQ(protocol_options_toml(parse_protocol_toml(protocol_options_toml(o), "r")), protocol_options_toml(o));
  // A file gives each key its TOML type (--set text stays lenient): an
  // integer is a number, but not a boolean, and 2.0 is not a count.
  for (const char* bad : {"unload = 1", "load_steps = 2.0", "max_strain = \"0.3\"", "direction = 1"}) {
    try {
      parse_protocol_toml(std::string("[protocol]\n") + bad + "\n", "t.toml");
      ADD_FAILURE() << bad << " was accepted";
    } catch (const ConfigError& e) {
      const std::string key = std::string(bad).substr(0, std::string(bad).find(' '));
      EXPECT_NE(std::string(e.what()).find("t.toml"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
    }
  }
  EXPECT_DOUBLE_EQ(parse_protocol_toml("[protocol]\nmax_force_N_per_m = 49\n", "t.toml").max_force_N_per_m, 49);
  ProtocolOptions lenient;
  set_protocol_option(lenient, "unload=0");
  EXPECT_FALSE(lenient.unload);
}

// The tensile F_m is the KES F_m unless kes.max_force_N_per_m is given on
// its own, and then that one holds whichever key comes first (toml++ reads
// a file's [protocol.kes] table before the keys after it).
TEST(ProtocolOptions, KesMaxForceGivenOnItsOwnIsKept) {
  const ProtocolOptions file = parse_protocol_toml(
      "[protocol]\nmax_force_N_per_m = 490\n[protocol.kes]\nmax_force_N_per_m = 49\n", "p.toml");
  EXPECT_DOUBLE_EQ(file.max_force_N_per_m, 490);
  EXPECT_DOUBLE_EQ(file.kes.max_force_N_per_m, 49);
  for (const bool kes_first : {true, false}) {
    ProtocolOptions o;
    if (kes_first) set_protocol_option(o, "kes.max_force_N_per_m=7");
    set_protocol_option(o, "max_force_N_per_m=20");
    if (!kes_first) set_protocol_option(o, "kes.max_force_N_per_m=7");
    EXPECT_DOUBLE_EQ(o.max_force_N_per_m, 20);
    EXPECT_DOUBLE_EQ(o.kes.max_force_N_per_m, 7) << "kes key first: " << kes_first;
  }
  ProtocolOptions plain;
  set_protocol_option(plain, "max_force_N_per_m=20");
  EXPECT_DOUBLE_EQ(plain.kes.max_force_N_per_m, 20);
}

TEST(ProtocolEffects, QuasiStaticRunsDropInertiaAndGravity) {
  ProtocolOptions o;
  Effects e = protocol_effects(o);
  EXPECT_FALSE(e.inertia);
  EXPECT_FALSE(e.damping);
  EXPECT_FALSE(e.gravity);
  EXPECT_TRUE(e.friction);
  o.rate = 1.0;
  EXPECT_TRUE(protocol_effects(o).inertia);
  o.rate.reset();
  o.kind = ProtocolKind::Release;
  EXPECT_TRUE(protocol_effects(o).inertia);
  o.kind = ProtocolKind::Relax;
  EXPECT_FALSE(protocol_effects(o).friction);
}

}  // namespace
}  // namespace knitcal
