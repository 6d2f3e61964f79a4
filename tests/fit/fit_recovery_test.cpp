// Fits on synthetic targets (data/fits/recovery.toml: 4 × 4 garter, wale and
// course tensile from k_b = 5e-9 N·m², k_w = 0.03 N with 1 % noise, seed
// 20240501, start 3× off): recovery within 5 % with a std that covers the
// error; damping flagged undetermined from quasi-static targets; checkpoint
// and resume reach the same answer as one uninterrupted fit. The measured
// figures are printed.
#include "fit/fit.hpp"

#include <gtest/gtest.h>

#include <Eigen/Dense>

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>

#include "sim/errors.hpp"
#include "sim/hdf5_io.hpp"
#include "sim/material.hpp"

namespace knitcal {
namespace {

namespace fs = std::filesystem;

constexpr double kTrueKb = 5e-9, kTrueKw = 0.03;

FitProblem recovery_problem() {
  return load_fit_file(std::string(KNITCAL_SOURCE_DIR) + "/data/fits/recovery.toml");
}

fs::path temp(const std::string& name) {
  return fs::temp_directory_path() / ("knitcal_fit_" + name + "_" + std::to_string(::getpid()));
}

// k_b and k_w within 5 % of the truth, determined, with a std that covers
// the error (3σ: a 99.7 % interval); every target fitted to the noise level.
void expect_recovered(const FitResult& r, const char* label) {
  ASSERT_EQ(r.names, (std::vector<std::string>{"k_b", "k_w"}));
  const double truth[2] = {kTrueKb, kTrueKw};
  for (int j = 0; j < 2; ++j) {
    const double err = r.value[j] - truth[j];
    std::printf("[measured] %s: %s = %.6g (truth %.6g, start %.3g): error %+.3f %%, std %.3g (%.3f %%), "
                "|error|/std %.2f\n",
                label, r.names[j].c_str(), r.value[j], truth[j], r.start[j], 100 * err / truth[j], r.std[j],
                100 * r.std[j] / truth[j], std::abs(err) / r.std[j]);
    EXPECT_LT(std::abs(err) / truth[j], 0.05) << r.names[j];
    EXPECT_TRUE(r.determined[j]);
    EXPECT_LT(std::abs(err), 3 * r.std[j]) << r.names[j];
  }
  // Jointly: k_b and k_w are strongly anticorrelated, so the error vector is
  // judged by its Mahalanobis distance d² = eᵀ C⁻¹ e in ln-parameters (C from
  // the std and correlation); for two parameters d² < 9.21 is the 99 %
  // confidence ellipse (χ², 2 degrees of freedom), 5.99 the 95 % one.
  Eigen::Vector2d e;
  Eigen::Matrix2d c;
  for (int i = 0; i < 2; ++i) {
    e[i] = std::log(r.value[i] / truth[i]);
    for (int j = 0; j < 2; ++j) c(i, j) = r.correlation[i][j] * (r.std[i] / r.value[i]) * (r.std[j] / r.value[j]);
  }
  const double d2 = e.dot(c.ldlt().solve(e));
  std::printf("[measured] %s: correlation %.3f; joint error d² = %.2f (95 %% ellipse 5.99, 99 %% 9.21)\n", label,
              r.correlation[0][1], d2);
  EXPECT_LT(d2, 9.21);
  for (const auto& t : r.targets) {
    std::printf("[measured] %s: target %s: relative RMS %.3f %% (noise 1 %%)\n", label, t.name.c_str(),
                100 * t.relative_rms);
    EXPECT_LT(t.relative_rms, 0.03);
    EXPECT_TRUE(t.complete);
  }
  std::printf("[measured] %s: %zu iterations, %d simulations, %.1f s\n", label,
              r.history.empty() ? 0 : static_cast<size_t>(r.history.back().iteration), r.simulations, r.wall_s);
}

// The premise of every recovery: the targets are the truth's curves, as the
// fit simulates them, up to their 1 % noise. Each shipped recovery file's
// targets are simulated at the truth (data/fits/targets/recovery_truth.toml,
// the sweater preset's μ, α and β), with each log-parameter through
// exp(ln θ) as the fit has it, and compared sample by sample. With the
// static line-search expansions the protocols default to, the wale target
// of recovery.toml is 9.7 % off (relative RMS): the fit's k_w,
// exp(ln 0.03), is 1 ulp from 0.03, and the first load step (a long descent
// down a flat valley) then ends on another branch.
TEST(FitRecovery, TargetsAreTheTruthsCurvesToTheNoise) {
  const std::string dir = std::string(KNITCAL_SOURCE_DIR) + "/data/fits/";
  const Material truth = load_material_file(dir + "targets/recovery_truth.toml");
  for (const char* name : {"recovery", "recovery_analytic", "recovery_damping", "recovery_friction", "recovery_alpha"}) {
    const FitProblem pb = load_fit_file(dir + name + ".toml");
    // The truth as the fit evaluates it: a log-parameter is exp(ln θ).
    Material m = truth;
    for (const ParameterSpec& p : pb.parameters)
      if (p.log) set_parameter(m, p.id, std::exp(std::log(get_parameter(truth, p.id))));
    std::vector<int> complete;
    const std::vector<std::vector<double>> y = simulate_targets(pb, m, &complete);
    ASSERT_EQ(y.size(), pb.targets.size());
    for (size_t k = 0; k < pb.targets.size(); ++k) {
      const TargetSpec& t = pb.targets[k];
      ASSERT_EQ(y[k].size(), t.y.size());
      // The noise is multiplicative: sample by sample, target/simulated − 1
      // are the noise's draws (N(0, 1 %)) where the simulation is the one the
      // targets came from; another branch is off by several per cent.
      double ss = 0, worst = 0, ymax = 0;
      for (double v : y[k]) ymax = std::max(ymax, std::abs(v));
      for (size_t i = 0; i < t.y.size(); ++i) {
        const double d = (t.y[i] - y[k][i]) / std::max(std::abs(y[k][i]), 1e-3 * ymax);
        ss += d * d;
        worst = std::max(worst, std::abs(d));
      }
      const double rel = std::sqrt(ss / t.y.size());
      std::printf("[measured] %s, target %s at the truth: %zu samples, target/simulated - 1: RMS %.3f %%, max %.3f %% "
                  "(noise 1 %%)\n", name, t.name.c_str(), t.y.size(), 100 * rel, 100 * worst);
      EXPECT_TRUE(complete[k]) << name << " " << t.name;
      EXPECT_LT(rel, 0.015) << name << " " << t.name;
      EXPECT_LT(worst, 0.04) << name << " " << t.name;  // 4σ
    }
  }
}

// Measured (2026-12-21): +0.009 % and +0.019 % in 25 iterations, 152
// simulations. Before the targets set max_expansions=0 (no line-search
// expansions) it was fragile: the fit's k_w at the truth, 1 ulp from 0.03,
// simulated a wale curve 9.7 % off its target (the test above), and builds
// ended at −1.25 % / +1.02 % (jointly d² = 9.21), or stalled at +195 %.
TEST(FitRecovery, RecoversBendingAndWrappingWithin5Percent) {
  const FitProblem pb = recovery_problem();
  const fs::path out = temp("recovery.h5");
  FitRunOptions run;
  run.checkpoint = out.string() + ".checkpoint";
  const FitResult r = run_fit(pb, run);
  write_fit_result(out.string(), pb, r, "test");
  expect_recovered(r, "central");
  std::printf("[measured] central: converged %d (%s)\n", r.converged, r.message.c_str());
  // (Not required to "converge" by Ceres' tests: near the optimum the cost
  // has a noise floor from the Newton tolerance, and LM may end on rejected
  // steps at max_iterations; the answer is what is checked.)
  EXPECT_LT(std::abs(r.correlation[0][1]), 1.0);
  EXPECT_EQ(r.static_stages_restored, 0) << "quasi-static runs keep no static stages (α, β do not enter them)";

  // The result file's layout.
  const h5::File f = h5::File::open(out.string());
  EXPECT_EQ(f.read_attr_string("/", "format"), "knitcal");
  EXPECT_EQ(f.read_attr_string("/", "kind"), "fit");
  EXPECT_EQ(f.read_attr_string("/fit", "names"), "k_b,k_w");
  for (const char* d : {"value", "std", "start", "lower", "upper"}) EXPECT_EQ(f.read_doubles(std::string("/fit/") + d).size(), 2u);
  EXPECT_EQ(f.read_ints("/fit/determined").size(), 2u);
  EXPECT_EQ(f.read_doubles("/fit/correlation").size(), 4u);
  EXPECT_EQ(f.read_ints("/history/iteration").size(), r.history.size());
  EXPECT_EQ(f.read_doubles("/history/k_b").size(), r.history.size());
  EXPECT_EQ(f.read_doubles("/targets/wale/y_fit").size(), pb.targets[0].x.size());
  EXPECT_GT(f.read_attr_double("/targets/course", "relative_rms"), 0);
  fs::remove(out);
  fs::remove(run.checkpoint);
}

// The same recovery with analytic Jacobians (data/fits/recovery_analytic.toml):
// one run per target and Jacobian, each solving the implicit-function
// sensitivity of every load step's equilibrium, instead of two runs per
// parameter and target.
TEST(FitRecovery, AnalyticJacobianRecoversBendingAndWrappingWithin5Percent) {
  const FitProblem pb = load_fit_file(std::string(KNITCAL_SOURCE_DIR) + "/data/fits/recovery_analytic.toml");
  ASSERT_EQ(pb.options.jacobian, "analytic");
  expect_recovered(run_fit(pb), "analytic");
}

// Stiffness-proportional damping from dynamic targets
// (data/fits/recovery_damping.toml): quasi-static wale and course pulls
// plus the wale pull at 1 and 10 strain/s, start 3× off in k_b, k_w and β.
// Each std covers its error (3σ) or the fit flags it as unreliable. k_b's
// and k_w's covariance columns come from the analytic sensitivities on the
// quasi-static targets and central differences on the dynamic ones, β's
// from central differences. Measured: errors −0.54 %, +0.53 %, −0.51 %, at
// 2.8σ, 1.4σ and 1.2σ; k_b's central column is rough (1.94: the wale curves
// jump within the difference step), which the fit reports.
TEST(FitRecovery, DampingFromTwoRates) {
  const FitProblem pb = load_fit_file(std::string(KNITCAL_SOURCE_DIR) + "/data/fits/recovery_damping.toml");
  const FitResult r = run_fit(pb);
  ASSERT_EQ(r.names, (std::vector<std::string>{"k_b", "k_w", "beta"}));
  const double truth[3] = {kTrueKb, kTrueKw, 0.01};
  const double limit[3] = {0.05, 0.05, 0.10};
  for (int j = 0; j < 3; ++j) {
    const double err = r.value[j] - truth[j];
    std::printf("[measured] damping: %s = %.6g (truth %.6g, start %.3g): error %+.3f %%, std %.3g (%.3f %%), "
                "|error|/std %.2f\n",
                r.names[j].c_str(), r.value[j], truth[j], r.start[j], 100 * err / truth[j], r.std[j],
                100 * r.std[j] / truth[j], std::abs(err) / r.std[j]);
    std::printf("[measured] damping: %s: Jacobian roughness %.3g\n", r.names[j].c_str(), r.roughness[j]);
    EXPECT_LT(std::abs(err) / truth[j], limit[j]) << r.names[j];
    EXPECT_TRUE(r.determined[j]) << r.names[j];
    EXPECT_TRUE(std::isfinite(r.std[j]) && r.std[j] > 0) << r.names[j];
    EXPECT_TRUE(std::abs(err) < 3 * r.std[j] || !r.std_reliable[j]) << r.names[j];
  }
  for (const auto& t : r.targets) {
    std::printf("[measured] damping: target %s: relative RMS %.3f %% (noise 1 %%)\n", t.name.c_str(),
                100 * t.relative_rms);
    EXPECT_LT(t.relative_rms, 0.03) << t.name;
  }
  std::printf("[measured] damping: %zu iterations, %d simulations, %.1f s\n",
              r.history.empty() ? 0 : static_cast<size_t>(r.history.back().iteration), r.simulations, r.wall_s);
}

// μ from the loading branch of a strain-controlled friction cycle
// (data/fits/recovery_friction.toml), started 3× below and 3× above the
// truth 0.3: within 0.03, with a std that covers the error (3σ) or is flagged
// as rough; with plain and with guided differences (the perturbed runs
// started from the centre's equilibria, with friction's own anchors).
TEST(FitRecovery, FrictionFromACycle) {
  for (bool guided : {false, true})
  for (double start : {0.1, 0.9}) {
    FitProblem pb = load_fit_file(std::string(KNITCAL_SOURCE_DIR) + "/data/fits/recovery_friction.toml");
    ASSERT_EQ(pb.parameters.size(), 1u);
    pb.parameters[0].start = start;
    pb.options.guided_differences = guided;
    const FitResult r = run_fit(pb);
    const double err = r.value[0] - 0.3;
    std::printf("[measured] friction, %s differences: start %.2g: mu = %.5f (error %+.5f), std %.3g, |error|/std "
                "%.2f, roughness %.3g; relative RMS %.3f %%; %zu iterations, %d simulations, %d guided solves "
                "(%d fell back), %.1f s\n",
                guided ? "guided" : "plain", start, r.value[0], err, r.std[0], std::abs(err) / r.std[0],
                r.roughness[0], 100 * r.targets[0].relative_rms,
                r.history.empty() ? 0 : static_cast<size_t>(r.history.back().iteration), r.simulations,
                r.guided_solves, r.guide_fallbacks, r.wall_s);
    EXPECT_EQ(r.guided_solves > 0, guided);
    EXPECT_LT(std::abs(err), 0.03);
    EXPECT_TRUE(r.determined[0]);
    EXPECT_TRUE(std::abs(err) < 3 * r.std[0] || !r.std_reliable[0]);
    EXPECT_LT(r.targets[0].relative_rms, 0.03);
  }
}

// The EDM test (fit option edm_tolerance, default 0.01) ends a fit once the
// Gauss–Newton step would gain less than 0.01 of χ² in noise units; without
// it the same fit goes on to Ceres' own tests. Both must end at the same μ
// within a small fraction of its std, the EDM one in no more iterations.
TEST(FitRecovery, EdmTestEndsAtTheSamePointNoLater) {
  FitProblem pb = load_fit_file(std::string(KNITCAL_SOURCE_DIR) + "/data/fits/recovery_friction.toml");
  ASSERT_EQ(pb.options.edm_tolerance, 1e-2);
  const FitResult with = run_fit(pb);
  pb.options.edm_tolerance = 0;
  const FitResult without = run_fit(pb);
  const auto iterations = [](const FitResult& r) { return r.history.empty() ? 0 : r.history.back().iteration; };
  std::printf("[measured] EDM test: mu %.6f after %d iterations (%s, EDM %.3g); without: mu %.6f after %d (%s, EDM %.3g)\n",
              with.value[0], iterations(with), with.message.c_str(), with.edm, without.value[0], iterations(without),
              without.message.c_str(), without.edm);
  EXPECT_TRUE(with.converged);
  EXPECT_NE(with.message.find("EDM"), std::string::npos) << with.message;
  EXPECT_LE(with.edm, 1e-2);
  EXPECT_EQ(without.message.find("EDM"), std::string::npos) << without.message;
  EXPECT_LE(iterations(with), iterations(without));
  EXPECT_LT(std::abs(with.value[0] - without.value[0]), 0.2 * with.std[0]);
}

// Damping cannot be seen in quasi-static runs (no inertia, no damping): its
// Jacobian columns are exactly zero; alpha and beta must come out
// undetermined (std NaN), not "fitted", while k_b stays determined.
TEST(FitRecovery, DampingFromQuasiStaticTargetsIsUndetermined) {
  FitProblem pb = recovery_problem();
  pb.targets.pop_back();  // the wale target is enough
  pb.parameters.pop_back();
  for (FitParameter id : {FitParameter::Alpha, FitParameter::Beta}) {
    ParameterSpec p;
    p.id = id;
    p.name = to_string(id);
    p.lower = id == FitParameter::Alpha ? 0.1 : 1e-4;
    p.upper = id == FitParameter::Alpha ? 1000 : 1.0;
    p.start = get_parameter(pb.material, id);
    pb.parameters.push_back(p);
  }
  FitRunOptions run;
  run.max_iterations = 1;
  const FitResult r = run_fit(pb, run);
  ASSERT_EQ(r.names, (std::vector<std::string>{"k_b", "alpha", "beta"}));
  std::printf("[measured] determined: k_b %d, alpha %d, beta %d; std k_b %.3g, alpha %g, beta %g\n", r.determined[0],
              r.determined[1], r.determined[2], r.std[0], r.std[1], r.std[2]);
  EXPECT_TRUE(r.determined[0]);
  EXPECT_FALSE(r.determined[1]);
  EXPECT_FALSE(r.determined[2]);
  EXPECT_TRUE(std::isnan(r.std[1]));
  EXPECT_TRUE(std::isnan(r.std[2]));
  EXPECT_TRUE(std::isfinite(r.std[0]));
  // Untouched: no gradient, no step.
  EXPECT_NEAR(r.value[1], r.start[1], 1e-12 * r.start[1]);
  EXPECT_NEAR(r.value[2], r.start[2], 1e-12 * r.start[2]);
}

// With central differences the covariance takes its Jacobian blocks from
// the analytic sensitivities wherever a target admits them
// (covariance_jacobian = "auto"): a central difference across a jump
// between equilibria measures the jump, and its std is far too small. At
// the same point the stds and correlations are then those of the analytic
// Jacobian; a parameter that also enters a target without sensitivities (a
// dynamic one) mixes the two sources, and "fit" keeps the central ones.
TEST(FitRecovery, CovarianceUsesAnalyticSensitivitiesWhereTheTargetsAdmitThem) {
  FitProblem pb = recovery_problem();
  pb.parameters[0].start = kTrueKb * 1.02;
  pb.parameters[1].start = kTrueKw * 0.98;
  set_parameter(pb.material, FitParameter::BendingStiffness, pb.parameters[0].start);
  set_parameter(pb.material, FitParameter::WrappingStiffness, pb.parameters[1].start);
  FitRunOptions once;
  once.max_iterations = 0;
  ASSERT_EQ(pb.options.jacobian, "central");
  ASSERT_EQ(pb.options.covariance_jacobian, "auto");
  const FitResult a = run_fit(pb, once);
  FitProblem analytic = pb;
  analytic.options.jacobian = "analytic";
  const FitResult b = run_fit(analytic, once);
  FitProblem own = pb;
  own.options.covariance_jacobian = "fit";
  const FitResult c = run_fit(own, once);
  for (int j = 0; j < 2; ++j) {
    std::printf("[measured] %s at the start: std %.4g (auto, from %s), %.4g (analytic fit), %.4g (central, "
                "roughness %.3g)\n",
                a.names[j].c_str(), a.std[j], a.std_jacobian[j].c_str(), b.std[j], c.std[j], c.roughness[j]);
    EXPECT_EQ(a.std_jacobian[j], "analytic");
    EXPECT_EQ(b.std_jacobian[j], "analytic");
    EXPECT_EQ(c.std_jacobian[j], "central");
    EXPECT_TRUE(a.std_reliable[j]);
    EXPECT_NEAR(a.std[j], b.std[j], 1e-6 * b.std[j]);
  }
  EXPECT_NEAR(a.correlation[0][1], b.correlation[0][1], 1e-6);
  // A linear (not log) k_w: its block carries the chain rule 1/k, so its std
  // is k · σ_ln k, the log fit's (to the Newton tolerance: k_w = e^(ln k_w)
  // differs in its last digit, and so does the equilibrium path; measured
  // 6e-6 relative).
  FitProblem linear = pb;
  linear.parameters[1].log = false;
  const FitResult l = run_fit(linear, once);
  EXPECT_EQ(l.std_jacobian[1], "analytic");
  EXPECT_NEAR(l.std[1], a.std[1], 1e-4 * a.std[1]);
  EXPECT_NEAR(l.std[0], a.std[0], 1e-4 * a.std[0]);
  // Recorded in the result file and the JSON summary.
  const fs::path out = temp("covariance.h5");
  write_fit_result(out.string(), pb, a, "test");
  EXPECT_EQ(h5::File::open(out.string()).read_attr_string("/fit", "std_jacobian"), "analytic,analytic");
  fs::remove(out);
  EXPECT_NE(fit_json(c).find("\"std_jacobian\": \"central\""), std::string::npos);
  EXPECT_NE(fit_json(c).find("\"std_reliable\": "), std::string::npos);
  // With guided differences the covariance's sensitivity runs follow the
  // centre's recorded equilibria too, and their guided solves are counted:
  // "auto" (those runs) counts more than "fit" (none), and still retraces
  // the centre's curve (its columns stay analytic).
  FitProblem guided = pb, guided_own = own;
  guided.options.guided_differences = guided_own.options.guided_differences = true;
  const FitResult ga = run_fit(guided, once), gc = run_fit(guided_own, once);
  std::printf("[measured] guided solves at the start: %d with the covariance's sensitivity runs, %d without\n",
              ga.guided_solves, gc.guided_solves);
  EXPECT_GT(gc.guided_solves, 0);
  EXPECT_GT(ga.guided_solves, gc.guided_solves);
  EXPECT_EQ(ga.std_jacobian, (std::vector<std::string>{"analytic", "analytic"}));

  // Quasi-static and dynamic targets: k_b and k_w mix both sources, β only
  // has central differences.
  FitProblem dyn = load_fit_file(std::string(KNITCAL_SOURCE_DIR) + "/data/fits/recovery_damping.toml");
  dyn.targets.pop_back();  // the 10 strain/s pull: one rate is enough here
  const FitResult d = run_fit(dyn, once);
  ASSERT_EQ(d.names, (std::vector<std::string>{"k_b", "k_w", "beta"}));
  EXPECT_EQ(d.std_jacobian, (std::vector<std::string>{"analytic+central", "analytic+central", "central"}));
  for (int j = 0; j < 3; ++j) EXPECT_TRUE(std::isfinite(d.std[j]) && d.std[j] > 0) << d.names[j];
}

// Both Rayleigh coefficients (data/fits/recovery_alpha.toml): the free
// decay of a hanging 2 × 16 garter (swing) and its wale pull at 1 strain/s,
// α and β from 3× off. The swing is damped by α·M as well as β·K (the
// tensile rates see α at ~1e-4 of the curve), so α is recovered within 10 %
// and each std covers its error (3σ). Measured: α +4.2 % (1.1σ), β −1.5 %
// (1.1σ), correlation −0.992, 15 iterations, 120 simulations.
TEST(FitRecovery, AlphaAndBetaFromASwing) {
  const FitProblem pb = load_fit_file(std::string(KNITCAL_SOURCE_DIR) + "/data/fits/recovery_alpha.toml");
  const FitResult r = run_fit(pb);
  ASSERT_EQ(r.names, (std::vector<std::string>{"alpha", "beta"}));
  const double truth[2] = {10.0, 0.01};
  for (int j = 0; j < 2; ++j) {
    const double err = r.value[j] - truth[j];
    std::printf("[measured] swing: %s = %.6g (truth %.6g, start %.3g): error %+.2f %%, std %.3g (%.2f %%), "
                "|error|/std %.2f\n",
                r.names[j].c_str(), r.value[j], truth[j], r.start[j], 100 * err / truth[j], r.std[j],
                100 * r.std[j] / truth[j], std::abs(err) / r.std[j]);
    EXPECT_TRUE(r.determined[j]);
    EXPECT_LT(std::abs(err) / truth[j], 0.10) << r.names[j];
    EXPECT_LT(std::abs(err), 3 * r.std[j]) << r.names[j];
  }
  std::printf("[measured] swing: correlation %.3f; %d iterations, %d simulations, %.1f s; %d static stages restored\n",
              r.correlation[0][1], r.history.empty() ? 0 : r.history.back().iteration, r.simulations, r.wall_s,
              r.static_stages_restored);
  // k_b and k_w are held: every run after the first of each target restores
  // its static stages (swing: mount and hang; the rate pull: its mount).
  EXPECT_GE(r.static_stages_restored, r.simulations - 4);
  for (const auto& t : r.targets) {
    std::printf("[measured] swing: target %s: relative RMS %.3f %% (noise 1 %%)\n", t.name.c_str(),
                100 * t.relative_rms);
    EXPECT_LT(t.relative_rms, 0.03);
  }
}

// A fit cut short by max_iterations and resumed from its checkpoint ends
// where one uninterrupted fit ends. (One parameter, one target: quick.)
TEST(FitRecovery, CheckpointAndResumeGiveTheSameAnswer) {
  FitProblem pb = recovery_problem();
  pb.targets.pop_back();
  pb.parameters.pop_back();
  pb.material.wrapping_stiffness_N = kTrueKw;
  const fs::path cp = temp("resume.checkpoint");
  FitRunOptions whole;
  const FitResult a = run_fit(pb, whole);

  FitRunOptions first;
  first.checkpoint = cp.string();
  first.max_iterations = 2;
  const FitResult b1 = run_fit(pb, first);
  ASSERT_TRUE(fs::exists(cp));
  EXPECT_EQ(b1.history.back().iteration, 2);
  FitRunOptions second;
  second.checkpoint = cp.string();
  second.resume = true;
  const FitResult b = run_fit(pb, second);
  std::printf("[measured] uninterrupted k_b %.8g (%zu history rows); interrupted at 2 + resumed k_b %.8g (%zu rows)\n",
              a.value[0], a.history.size(), b.value[0], b.history.size());
  EXPECT_TRUE(b.resumed);
  EXPECT_EQ(a.converged, b.converged);
  EXPECT_NEAR(b.value[0], a.value[0], 1e-3 * a.value[0]);
  EXPECT_NEAR(b.cost, a.cost, 1e-3 * a.cost + 1e-12);
  // The history continues: iterations 0, 1, 2 from the first part, then on.
  ASSERT_GE(b.history.size(), 3u);
  for (size_t i = 0; i < b.history.size(); ++i) EXPECT_EQ(b.history[i].iteration, static_cast<int>(i));
  EXPECT_GE(b.wall_s, b1.wall_s);

  // A checkpoint of other parameters is refused.
  FitProblem other = pb;
  other.parameters[0].name = "k_w";
  other.parameters[0].id = FitParameter::WrappingStiffness;
  EXPECT_THROW(run_fit(other, second), InputError);
  fs::remove(cp);
}

}  // namespace
}  // namespace knitcal
