// The fit file reader: one test per kind of bad input (each a ConfigError
// naming the file, the key and the value), and what a good file turns into
// (protocol driven over the target's range, units, scale). No simulations.
#include "fit/fit.hpp"

#include <gtest/gtest.h>

#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>

#include "sim/errors.hpp"

namespace knitcal {
namespace {

namespace fs = std::filesystem;

class FitConfig : public testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("knitcal_fit_config_" + std::string(testing::UnitTest::GetInstance()->current_test_info()->name()) +
            "_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
    write("good.csv", "strain,force_N_per_m\n0.05,1\n0.1,2\n0.2,5\n0.3,12\n");
    write("shear.csv", "shear_angle_deg,force_N_per_m\n1,0.5\n2,1\n4,2.5\n");
    write("nan.csv", "strain,force_N_per_m\n0.1,1\n0.2,nan\n0.3,3\n");
    write("nonmono.csv", "strain,force_N_per_m\n0.1,1\n0.3,2\n0.2,3\n");
    write("few.csv", "strain,force_N_per_m\n0.1,1\n0.2,2\n");
    write("real.csv", "strain,stress_N_per_m_mean,stress_N_per_m_std,n_videos\n0,0.1,0.1,4\n0.1,3,1,4\n0.2,8,1,4\n"
                      "0.4,30,2,4\n");
  }
  void TearDown() override { fs::remove_all(dir_); }

  void write(const std::string& name, const std::string& text) { std::ofstream(dir_ / name) << text; }

  static std::string base(const std::string& parameters, const std::string& targets, const std::string& fit = "") {
    return "[swatch]\npreset = \"sweater\"\npattern = \"garter\"\ncourses = 4\nwales = 4\n\n"
           "[material]\npreset = \"sweater\"\n\n" +
           parameters + "\n" + targets + "\n" + fit;
  }
  static std::string kb(const std::string& extra = "") {
    return "[[parameters]]\nname = \"k_b\"\nlower = 1e-10\nupper = 1e-7\n" + extra;
  }
  static std::string target(const std::string& curve, const std::string& extra = "") {
    return "[[targets]]\nname = \"t\"\nprotocol = \"tensile\"\ndirection = \"wale\"\ncurve = \"" + curve + "\"\n" +
           extra;
  }

  FitProblem load(const std::string& text) {
    write("fit.toml", text);
    return load_fit_file((dir_ / "fit.toml").string());
  }

  // Loading must fail with a ConfigError whose key contains `key` and whose
  // message contains every one of `words`.
  void expect_error(const std::string& text, const std::string& key, const std::vector<std::string>& words) {
    try {
      load(text);
      FAIL() << "no error for key " << key;
    } catch (const ConfigError& e) {
      const std::string what = e.what();
      EXPECT_NE(e.key().find(key), std::string::npos) << what;
      EXPECT_NE(what.find("fit.toml"), std::string::npos) << what;
      for (const auto& w : words) EXPECT_NE(what.find(w), std::string::npos) << "missing '" << w << "' in: " << what;
    }
  }

  fs::path dir_;
};

TEST_F(FitConfig, GoodFileDrivesTheProtocolOverTheTargetRange) {
  const FitProblem pb = load(base(kb("start = 3e-9\n"), target("good.csv")));
  ASSERT_EQ(pb.parameters.size(), 1u);
  EXPECT_TRUE(pb.parameters[0].log);
  EXPECT_DOUBLE_EQ(pb.material.bending_stiffness_N_m2, 3e-9);
  ASSERT_EQ(pb.targets.size(), 1u);
  const TargetSpec& t = pb.targets[0];
  EXPECT_EQ(t.x.size(), 4u);
  EXPECT_NEAR(t.protocol.max_strain, 0.3, 1e-6);
  EXPECT_EQ(t.protocol.max_force_N_per_m, 1e9);
  EXPECT_FALSE(t.protocol.unload);
  EXPECT_FALSE(t.effects.inertia);
  EXPECT_NEAR(t.scale, std::sqrt((1 + 4 + 25 + 144) / 4.0), 1e-12);
  EXPECT_TRUE(t.sample_scale.empty());
  EXPECT_EQ(t.scale_at(2), t.scale);
}

TEST_F(FitConfig, RelativeScaleWeighsEachSampleByItsOwnSize) {
  // good.csv has y = 1, 2, 5, 12: relative residuals divide by |y_i|,
  // floored at 1 % of the largest (0.12 here, below every sample).
  write("small.csv", "strain,force_N_per_m\n0.05,0.001\n0.1,2\n0.2,5\n0.3,12\n");
  const TargetSpec t = load(base(kb(), target("good.csv", "scale = \"relative\"\n"))).targets[0];
  ASSERT_EQ(t.sample_scale.size(), 4u);
  EXPECT_EQ(t.scale_at(0), 1.0);
  EXPECT_EQ(t.scale_at(3), 12.0);
  EXPECT_NEAR(t.scale, std::sqrt((1 + 4 + 25 + 144) / 4.0), 1e-12);  // what relative_rms divides by
  const TargetSpec u = load(base(kb(), target("small.csv", "scale = \"relative\"\n"))).targets[0];
  EXPECT_NEAR(u.scale_at(0), 0.12, 1e-15);  // the floor, not 0.001
}

TEST_F(FitConfig, RealMeanColumnsAndCropping) {
  const FitProblem pb = load(base(kb(), target("real.csv", "y_column = \"stress_N_per_m_mean\"\nx_max = 0.3\n"
                                                             "set = [\"load_steps=12\"]\neffects = \"-friction\"\n")));
  const TargetSpec& t = pb.targets[0];
  EXPECT_EQ(t.x.size(), 3u);
  EXPECT_EQ(t.protocol.load_steps, 12);
  EXPECT_FALSE(t.effects.friction);
  EXPECT_NEAR(t.protocol.max_strain, 0.2, 1e-6);
}

TEST_F(FitConfig, NaNInTarget) { expect_error(base(kb(), target("nan.csv")), "targets[0].curve", {"nan.csv", "nan"}); }

// A CSV or protocol-key error re-raised against the fit file says its
// value once: before, the inner error's "(got nan)" and the fit file's
// "(got PATH)" both ended one message.
TEST_F(FitConfig, NestedErrorsGiveTheirValueOnce) {
  auto count = [](const std::string& s, const std::string& w) {
    size_t n = 0;
    for (size_t i = s.find(w); i != std::string::npos; i = s.find(w, i + 1)) ++n;
    return n;
  };
  try {
    load(base(kb(), target("nan.csv")));
    FAIL() << "no error for nan.csv";
  } catch (const ConfigError& e) {
    const std::string what = e.what();
    EXPECT_EQ(count(what, "(got "), 1u) << what;
    EXPECT_EQ(count(what, "nan.csv"), 1u) << what;
    EXPECT_NE(what.find("fit.toml"), std::string::npos) << what;
    EXPECT_EQ(e.key(), "targets[0].curve") << what;
    EXPECT_NE(e.value().find("nan.csv"), std::string::npos) << what;
    EXPECT_NE(e.value().find("column force_N_per_m: nan"), std::string::npos) << what;
  }
  try {
    load(base(kb(), target("good.csv", "set = [\"load_stepz=3\"]\n")));
    FAIL() << "no error for load_stepz=3";
  } catch (const ConfigError& e) {
    const std::string what = e.what();
    EXPECT_EQ(count(what, "(got "), 1u) << what;
    EXPECT_EQ(e.value(), "load_stepz=3") << what;
  }
}

TEST_F(FitConfig, NonMonotoneTarget) {
  expect_error(base(kb(), target("nonmono.csv")), "targets[0].curve", {"nonmono.csv", "0.2"});
}

TEST_F(FitConfig, TooFewSamples) {
  expect_error(base(kb(), target("few.csv")), "targets[0].curve", {"too few samples", "2"});
  expect_error(base(kb(), target("good.csv", "x_min = 0.25\n")), "targets[0].curve", {"too few samples"});
}

TEST_F(FitConfig, MismatchedUnits) {
  // A shear target must be force_N_per_m against shear_angle_deg.
  expect_error(base(kb(), "[[targets]]\nname = \"s\"\nprotocol = \"shear\"\ncurve = \"good.csv\"\n"),
               "targets[0].curve", {"strain", "deg", "shear_angle_deg"});
  // And a tensile target not against degrees.
  expect_error(base(kb(), target("shear.csv")), "targets[0].curve", {"shear_angle_deg", "'1'"});
  // The std column of a mean file is N/m too, but a count is not.
  expect_error(base(kb(), target("real.csv", "y_column = \"n_videos\"\n")), "targets[0]", {"n_videos"});
}

TEST_F(FitConfig, BoundsAndStart) {
  expect_error(base("[[parameters]]\nname = \"k_b\"\nlower = 1e-7\nupper = 1e-9\n", target("good.csv")),
               "parameters[0].upper", {"must exceed lower", "1e-09"});
  expect_error(base("[[parameters]]\nname = \"k_b\"\nlower = 1e-9\nupper = 1e-9\n", target("good.csv")),
               "parameters[0].upper", {"must exceed lower"});
  expect_error(base(kb("start = 1e-6\n"), target("good.csv")), "parameters[0].start", {"outside", "1e-06"});
  // The start taken from [material] must lie inside the bounds too.
  expect_error(base("[[parameters]]\nname = \"k_b\"\nlower = 1e-8\nupper = 1e-7\n", target("good.csv")),
               "parameters[0]", {"the start from [material]", "1.767e-09"});
  expect_error(base("[[parameters]]\nname = \"k_w\"\nlower = 0\nupper = 1\n", target("good.csv")),
               "parameters[0].lower", {"log parameter"});
}

TEST_F(FitConfig, UnknownParameterAndKeys) {
  expect_error(base("[[parameters]]\nname = \"stiffness\"\nlower = 1\nupper = 2\n", target("good.csv")),
               "parameters[0].name", {"unknown parameter", "stiffness", "k_b, k_w, mu"});
  expect_error(base(kb() + kb(), target("good.csv")), "parameters[1].name", {"twice"});
  expect_error(base(kb("lowr = 1\n"), target("good.csv")), "parameters[0].lowr", {"unknown key"});
  expect_error(base(kb(), target("good.csv", "wieght = 2\n")), "targets[0].wieght", {"did you mean"});
  expect_error(base(kb(), target("good.csv"), "[fitting]\n"), "fitting", {"unknown table"});
}

TEST_F(FitConfig, TargetOptions) {
  expect_error(base(kb(), target("missing.csv")), "targets[0].curve", {"missing.csv", "not found"});
  expect_error(base(kb(), target("good.csv", "weight = 0\n")), "targets[0].weight", {"positive"});
  expect_error(base(kb(), target("good.csv", "scale = \"mean\"\n")), "targets[0].scale", {"rms", "relative", "mean"});
  expect_error(base(kb(), target("good.csv", "set = [\"load_stepz=3\"]\n")), "targets[0].set[0]",
               {"load_stepz", "unknown protocol key"});
  expect_error(base(kb(), target("good.csv", "set = [\"load_steps=1\"]\n")), "targets[0].protocol.load_steps",
               {"[2, 100000]"});
  expect_error(base(kb(), target("good.csv", "data = \"recovery\"\n")), "targets[0].data", {"release"});
  expect_error(base(kb(), target("good.csv", "effects = \"-bogus\"\n")), "targets[0].effects", {"bogus"});
  expect_error(base(kb(), "[[targets]]\nname = \"t\"\nprotocol = { protocol = \"tensile\", max_strian = 1 }\n"
                          "curve = \"good.csv\"\n"),
               "targets[0].protocol.max_strian", {"unknown protocol key"});
  expect_error(base(kb(), "[[targets]]\nname = \"t\"\nprotocol = \"relax\"\ncurve = \"good.csv\"\n"),
               "targets[0].protocol", {"relax"});
}

// A shear or bend target's run covers just what the target needs: the first
// leg (unload = false, the fit's default) for angles from 0 up, the whole
// ± cycle for a loading curve that reaches below zero; the largest |x| sets
// the amplitude.
TEST_F(FitConfig, ShearTargetRunsTheLegsItNeeds) {
  write("shear_pm.csv", "shear_angle_deg,force_N_per_m\n-6,-3\n-2,-1\n2,1\n4,2.5\n");
  auto shear = [](const std::string& curve, const std::string& extra = "") {
    return "[[targets]]\nname = \"s\"\nprotocol = \"shear\"\ncurve = \"" + curve + "\"\n" + extra;
  };
  const FitProblem up = load(base(kb(), shear("shear.csv")));
  EXPECT_FALSE(up.targets[0].protocol.unload);
  EXPECT_DOUBLE_EQ(up.targets[0].protocol.shear_angle_deg, 4.0);
  const FitProblem both = load(base(kb(), shear("shear_pm.csv")));
  EXPECT_TRUE(both.targets[0].protocol.unload);
  EXPECT_DOUBLE_EQ(both.targets[0].protocol.shear_angle_deg, 6.0);
  expect_error(base(kb(), shear("shear_pm.csv", "set = [\"unload=false\"]\n")), "targets[0].curve",
               {"shear_pm.csv", "-6", "unload = true"});
  // The same for bending; an unloading target needs the return leg anyway.
  write("bend_pm.csv", "curvature_per_m,moment_N_m_per_m\n-150,-0.001\n-50,-0.0003\n50,0.0003\n100,0.0007\n");
  const FitProblem bend = load(base(
      kb(), "[[targets]]\nname = \"b\"\nprotocol = \"bend\"\ncurve = \"bend_pm.csv\"\n"));
  EXPECT_TRUE(bend.targets[0].protocol.unload);
  EXPECT_DOUBLE_EQ(bend.targets[0].protocol.max_curvature_per_m, 150.0);
  write("shear_down.csv", "shear_angle_deg,force_N_per_m,branch\n4,2.5,unload\n2,1,unload\n1,0.5,unload\n");
  EXPECT_TRUE(load(base(kb(), shear("shear_down.csv", "branch = \"unload\"\n"))).targets[0].protocol.unload);
}

// A swing target is deflection against time; its run lasts the target's
// span and lets go from the curve's deflection at time 0, unless set says.
TEST_F(FitConfig, SwingTargetRunsForTheTargetsSpan) {
  write("swing.csv", "time_s,deflection_m\n0,0.005\n0.01,0.004\n0.05,0.003\n0.12,0.002\n");
  const FitProblem pb = load(base(kb(), "[[targets]]\nname = \"w\"\nprotocol = \"swing\"\ncurve = \"swing.csv\"\n"));
  EXPECT_EQ(pb.targets[0].protocol.kind, ProtocolKind::Swing);
  EXPECT_DOUBLE_EQ(pb.targets[0].protocol.swing_s, 0.12);
  EXPECT_DOUBLE_EQ(pb.targets[0].protocol.swing_amplitude_m, 0.005);
  write("swing_late.csv", "time_s,deflection_m\n0.01,0.004\n0.05,0.003\n0.12,0.002\n");
  expect_error(base(kb(), "[[targets]]\nname = \"w\"\nprotocol = \"swing\"\ncurve = \"swing_late.csv\"\n"),
               "targets[0].set", {"swing_amplitude_m", "time_s = 0"});
  const FitProblem given = load(base(kb(), "[[targets]]\nname = \"w\"\nprotocol = \"swing\"\ncurve = \"swing_late.csv\"\n"
                                           "set = [\"swing_amplitude_m=0.006\"]\n"));
  EXPECT_DOUBLE_EQ(given.targets[0].protocol.swing_amplitude_m, 0.006);
  // A trigger before time 0, cropped away: the amplitude is still the sample at 0.
  write("swing_pre.csv", "time_s,deflection_m\n-0.01,0.005\n0,0.0049\n0.02,0.004\n0.05,0.003\n0.12,0.002\n");
  const FitProblem pre = load(base(kb(), "[[targets]]\nname = \"w\"\nprotocol = \"swing\"\ncurve = \"swing_pre.csv\"\n"
                                         "x_min = 0.01\n"));
  EXPECT_DOUBLE_EQ(pre.targets[0].protocol.swing_amplitude_m, 0.0049);
  write("swing_neg.csv", "time_s,deflection_m\n0,-0.004\n0.05,0.003\n0.12,0.002\n");
  expect_error(base(kb(), "[[targets]]\nname = \"w\"\nprotocol = \"swing\"\ncurve = \"swing_neg.csv\"\n"),
               "targets[0].curve", {"time_s = 0", "-0.004"});
  EXPECT_TRUE(pb.targets[0].effects.gravity && pb.targets[0].effects.inertia);
  expect_error(base(kb(), "[[targets]]\nname = \"w\"\nprotocol = \"swing\"\ncurve = \"good.csv\"\n"),
               "targets[0].curve", {"swing", "'s'"});
  expect_error(base(kb(), "[[targets]]\nname = \"w\"\nprotocol = \"swing\"\ncurve = \"swing.csv\"\n"
                          "effects = \"-gravity\"\n"),
               "targets[0].effects", {"gravity and inertia"});
  expect_error(base(kb(), "[[targets]]\nname = \"w\"\nprotocol = \"swing\"\ncurve = \"swing.csv\"\n"
                          "branch = \"unload\"\n"),
               "targets[0].branch", {"one branch"});
}

TEST_F(FitConfig, FitOptions) {
  expect_error(base(kb(), target("good.csv"), "[fit]\nloss = \"l1\"\n"), "fit.loss", {"huber", "l1"});
  expect_error(base(kb(), target("good.csv"), "[fit]\nloss_scale = -1\n"), "fit.loss_scale", {"positive"});
  // Analytic sensitivities exist for quasi-static tensile targets without
  // friction and energy-linear parameters only.
  expect_error(base(kb(), target("good.csv"), "[fit]\njacobian = \"analytic\"\n"), "fit.jacobian",
               {"friction on", "central"});
  expect_error(base(kb("[[parameters]]\nname = \"mu\"\nlower = 0\nupper = 1\n"), target("good.csv"),
                    "[fit]\njacobian = \"analytic\"\n"),
               "fit.jacobian", {"mu", "k_b, k_w, Y"});
  expect_error(base(kb(), target("good.csv"), "[fit]\njacobian = \"forward\"\n"), "fit.jacobian", {"forward"});
  // A compensated layout depends on the fitted parameters themselves.
  expect_error(base(kb(), target("good.csv", "effects = \"-friction\"\nset = [\"compensate=true\"]\n"),
                    "[fit]\njacobian = \"analytic\"\n"),
               "fit.jacobian", {"compensate", "central"});
  const FitProblem ok =
      load(base(kb(), target("good.csv", "effects = \"-friction\"\n"), "[fit]\njacobian = \"analytic\"\n"));
  EXPECT_EQ(ok.options.jacobian, "analytic");
  EXPECT_EQ(ok.options.lm_damping, "marquardt");
  expect_error(base(kb(), target("good.csv"), "[fit]\nlm_damping = \"nielsen\"\n"), "fit.lm_damping",
               {"nielsen", "levenberg"});
  EXPECT_EQ(load(base(kb(), target("good.csv"), "[fit]\nlm_damping = \"levenberg\"\n")).options.lm_damping,
            "levenberg");
  expect_error(base(kb(), target("good.csv"), "[fit]\nmax_iterations = -2\n"), "fit.max_iterations", {"-2"});
  expect_error(base(kb(), target("good.csv"), "[fit]\nfd_step = 2.0\n"), "fit.fd_step", {"2.0"});
  EXPECT_EQ(ok.options.edm_tolerance, 1e-2);
  EXPECT_EQ(load(base(kb(), target("good.csv"), "[fit]\nedm_tolerance = 0\n")).options.edm_tolerance, 0.0);
  expect_error(base(kb(), target("good.csv"), "[fit]\nedm_tolerance = -0.1\n"), "fit.edm_tolerance", {"-0.1"});
  expect_error(base(kb(), target("good.csv"), "[fit]\nedm_tolerance = 1.5\n"), "fit.edm_tolerance", {"1.5"});
  EXPECT_EQ(ok.options.covariance_jacobian, "auto");
  EXPECT_EQ(load(base(kb(), target("good.csv"), "[fit]\ncovariance_jacobian = \"fit\"\n")).options.covariance_jacobian,
            "fit");
  expect_error(base(kb(), target("good.csv"), "[fit]\ncovariance_jacobian = \"analytic\"\n"),
               "fit.covariance_jacobian", {"analytic", "auto"});
  EXPECT_FALSE(ok.options.guided_differences);
  EXPECT_TRUE(load(base(kb(), target("good.csv"), "[fit]\nguided_differences = true\n")).options.guided_differences);
  expect_error(base(kb(), target("good.csv"), "[fit]\nguided_differences = \"yes\"\n"), "fit.guided_differences",
               {"yes", "true or false"});
  // Nothing to guide with analytic Jacobians: refused, not silently ignored.
  expect_error(base(kb(), target("good.csv"), "[fit]\njacobian = \"analytic\"\nguided_differences = true\n"),
               "fit.guided_differences", {"true", "analytic"});
}

// The EDM of a linear least-squares problem r(θ) = J θ − y is exact: the
// Gauss–Newton step reaches the minimum, so EDM = (‖r‖² − ‖r*‖²) / σ².
TEST(FitEdm, LinearProblemGivesTheExactDecreaseInNoiseUnits) {
  Eigen::MatrixXd J(6, 2);
  J << 1, 0.1, 1, 0.4, 1, 0.9, 1, 1.3, 1, 2.0, 1, 2.2;
  Eigen::VectorXd y(6);
  y << 0.3, 0.7, 1.1, 1.8, 2.2, 2.9;
  const Eigen::VectorXd best = J.colPivHouseholderQr().solve(y);
  // At the optimum nothing is left to gain.
  EXPECT_NEAR(expected_distance_to_minimum(J * best - y, J), 0.0, 1e-20);
  // Off it by δ: the cost falls by ½‖J δ‖², i.e. EDM = ‖J δ‖² / σ² with σ²
  // from the residuals where the EDM is evaluated.
  const Eigen::Vector2d delta(0.05, -0.02);
  const Eigen::VectorXd r = J * (best + delta) - y;
  const double sigma2 = r.squaredNorm() / 4.0;
  EXPECT_NEAR(expected_distance_to_minimum(r, J), (J * delta).squaredNorm() / sigma2, 1e-12);
  const Eigen::VectorXd r_star = J * best - y;
  EXPECT_NEAR(expected_distance_to_minimum(r, J), (r.squaredNorm() - r_star.squaredNorm()) / sigma2, 1e-12);
}

// A parameter the targets do not see (a zero column, damping from
// quasi-static curves) adds nothing: the minimum-norm step ignores it.
TEST(FitEdm, ZeroColumnAndTooFewResiduals) {
  Eigen::MatrixXd J(4, 2);
  J << 1, 0, 2, 0, 3, 0, 4, 0;
  Eigen::VectorXd r(4);
  r << 0.5, 0.1, -0.2, 0.3;
  Eigen::MatrixXd J1 = J.leftCols(1);
  EXPECT_NEAR(expected_distance_to_minimum(r, J) * 3.0 / 2.0, expected_distance_to_minimum(r, J1), 1e-12)
      << "same projection, σ² with m − p = 2 against 3";
  EXPECT_TRUE(std::isnan(expected_distance_to_minimum(r.head(2), J.topRows(2))));
  EXPECT_TRUE(std::isnan(expected_distance_to_minimum(r, Eigen::MatrixXd())));
}

// A tensile run covers 0 to max_strain: samples beyond max_strain, or
// below zero by more than a lab pull's own zero (1.5 %), would be fitted
// against an extrapolation. Refused, naming the target, curve and strain.
TEST_F(FitConfig, TensileSamplesOutsideTheRunsStrainRange) {
  expect_error(base(kb(), target("good.csv", "set = [\"max_strain=0.25\"]\n")), "targets[0].curve",
               {"target \"t\"", "good.csv", "strain 0.3", "max_strain = 0.25", "x_max"});
  // In a [protocol]-style table too.
  expect_error(base(kb(), "[[targets]]\nname = \"inline\"\nprotocol = { protocol = \"tensile\", max_strain = 0.2 }\n"
                          "curve = \"good.csv\"\n"),
               "targets[0].curve", {"target \"inline\"", "strain 0.3", "max_strain = 0.2"});
  write("negative.csv", "strain,force_N_per_m\n-0.05,0\n0.1,1\n0.2,2\n0.3,4\n");
  expect_error(base(kb(), target("negative.csv")), "targets[0].curve",
               {"target \"t\"", "negative.csv", "strain -0.05", "≥ 0", "x_min"});
  // Cropped away, the samples are fine; so is a lab pull's zero a little
  // below 0 (the shipped real pulls start within −1.2 %), and a curve
  // ending exactly at max_strain.
  EXPECT_EQ(load(base(kb(), target("negative.csv", "x_min = 0\n"))).targets[0].x.size(), 3u);
  write("lab_zero.csv", "strain,force_N_per_m\n-0.012,0\n0.1,1\n0.2,2\n0.3,4\n");
  EXPECT_EQ(load(base(kb(), target("lab_zero.csv"))).targets[0].x.size(), 4u);
  EXPECT_EQ(load(base(kb(), target("good.csv", "set = [\"max_strain=0.3\"]\n"))).targets[0].x.size(), 4u);
  EXPECT_EQ(load(base(kb(), target("good.csv", "set = [\"max_strain=0.4\"]\nx_max = 0.25\n"))).targets[0].x.size(),
            3u);
  // Past the protocol's own limit of 10 (1000 %) the curve is named, not a
  // max_strain the file never gave; a curve ending at 10 itself is run to 10.
  write("far.csv", "strain,force_N_per_m\n1,1\n5,2\n12,4\n");
  expect_error(base(kb(), target("far.csv")), "targets[0].curve",
               {"target \"t\"", "far.csv", "strain 12", "at most 10", "x_max"});
  write("ten.csv", "strain,force_N_per_m\n1,1\n5,2\n10,4\n");
  EXPECT_EQ(load(base(kb(), target("ten.csv"))).targets[0].protocol.max_strain, 10.0);
}

// A bound the material refuses is an error of the fit file, found when it
// is read, not when a step of the fit first reaches it (log = false lets
// the fit reach the bound itself).
TEST_F(FitConfig, BoundsMustBeValidMaterialValues) {
  expect_error(base("[[parameters]]\nname = \"k_b\"\nlog = false\nlower = -1e-9\nupper = 1e-7\n",
                    target("good.csv")),
               "parameters[0].lower", {"-1e-09", "k_b", "bending_stiffness_N_m2", "must be positive", "log = false"});
  expect_error(base("[[parameters]]\nname = \"alpha\"\nlog = false\nlower = -1\nupper = 10\nstart = 1\n",
                    target("good.csv")),
               "parameters[0].lower", {"-1.0", "rayleigh_alpha_per_s", "non-negative"});
  // Zero is a valid damping, so a linear alpha may start its range there.
  EXPECT_NO_THROW(load(base("[[parameters]]\nname = \"alpha\"\nlog = false\nlower = 0\nupper = 10\nstart = 1\n",
                            target("good.csv"))));
}

// Every shipped fit file passes the reader's checks (its curves, bounds and
// swatch geometry included). Those reading ../shared/data/real need it.
TEST(ShippedFits, EveryFileLoads) {
  int loaded = 0;
  for (const auto& entry : fs::directory_iterator(fs::path(KNITCAL_SOURCE_DIR) / "data/fits")) {
    if (entry.path().extension() != ".toml") continue;
    std::ifstream in(entry.path());
    const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (text.find("shared/data/real") != std::string::npos &&
        !fs::exists(fs::path(KNITCAL_SOURCE_DIR) / "../shared/data/real")) {
      std::printf("  %s: skipped (no ../shared/data/real)\n", entry.path().filename().c_str());
      continue;
    }
    EXPECT_NO_THROW({
      const FitProblem pb = load_fit_file(entry.path().string());
      std::printf("  %s: %zu parameters, %zu targets\n", entry.path().filename().c_str(), pb.parameters.size(),
                  pb.targets.size());
    }) << entry.path();
    ++loaded;
  }
  EXPECT_GE(loaded, 5);
}

TEST_F(FitConfig, InlineProtocolTableAndRelativePaths) {
  fs::create_directories(dir_ / "sub");
  write("sub/here.csv", "strain,force_N_per_m\n0.1,1\n0.2,2\n0.3,4\n");
  // Relative to the fit file's folder first.
  write("sub/fit.toml", base(kb(), "[[targets]]\nname = \"t\"\nprotocol = { protocol = \"tensile\", direction = "
                                   "\"course\", load_steps = 9 }\ncurve = \"here.csv\"\n"));
  const FitProblem pb = load_fit_file((dir_ / "sub/fit.toml").string());
  EXPECT_EQ(pb.targets[0].protocol.direction, Direction::Course);
  EXPECT_EQ(pb.targets[0].protocol.load_steps, 9);
  EXPECT_EQ(fs::path(pb.targets[0].curve_path).filename(), "here.csv");
}

}  // namespace
}  // namespace knitcal
