// Small, fast fits (4 × 4 and 3 × 3 garters, few load steps, one or two
// iterations) that check how the fitter treats failed simulations,
// checkpoints and its history; fit_recovery_test holds the long recovery fits.
#include "fit/fit.hpp"

#include <gtest/gtest.h>

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "sim/errors.hpp"
#include "sim/hdf5_io.hpp"

namespace knitcal {
namespace {

namespace fs = std::filesystem;

class FitRun : public testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("knitcal_fit_run_" + std::string(testing::UnitTest::GetInstance()->current_test_info()->name()) + "_" +
            std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  void write(const std::string& name, const std::string& text) { std::ofstream(dir_ / name) << text; }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }

  // A tensile CSV with the given strains and forces.
  void write_curve(const std::string& name, const std::vector<double>& x, const std::vector<double>& y) {
    std::ostringstream s;
    s.precision(17);
    s << "strain,force_N_per_m\n";
    for (size_t i = 0; i < x.size(); ++i) s << x[i] << "," << y[i] << "\n";
    write(name, s.str());
  }

  FitProblem load(const std::string& text) {
    write("fit.toml", text);
    return load_fit_file(path("fit.toml"));
  }

  // k_w of a 3 × 3 acrylic-geometry garter's wale pull (a fixed strain
  // grid, no zero-force search: it runs at every k_w), a fraction of a
  // second a run.
  FitProblem load_small(const std::string& fit = "", const std::string& bounds = "lower = 0.01\nupper = 1\n");

  fs::path dir_;
};

// The acrylic garter's geometry (data/fits/acrylic_garter.toml) on a small
// swatch, k_w = 0.1 N: its course pull mounts at zero force (max_force given)
// for k_b from 4.5e-8 to 8e-8 N·m² and fails to mount ("no clamp position
// within 30 % of the layout gauge gives zero force") from 9e-8 up to 1e-6
// (measured on 4 × 4, 3 load steps to strain 0.2, max_force 10 N/m); the
// 3 × 3 swatch's course pull fails at every k_b measured (1e-9 to 1e-6).
std::string acrylic_swatch(int n) {
  return "[swatch]\npattern = \"garter\"\ncourses = " + std::to_string(n) + "\nwales = " + std::to_string(n) +
         "\nloop_width_mm = 2.4\nloop_height_mm = 2.0\nyarn_radius_mm = 0.54\nyarn_length_per_stitch_mm = 10.55\n\n"
         "[material]\npreset = \"sweater\"\nwrapping_stiffness_N = 0.1\n\n";
}

std::string course_target(const std::string& curve, const std::string& extra = "") {
  return "[[targets]]\nname = \"course\"\nprotocol = \"tensile\"\ndirection = \"course\"\neffects = \"-friction\"\n"
         "set = [\"load_steps=3\", \"max_strain=0.2\", \"max_force_N_per_m=10\"]\ncurve = \"" +
         curve + "\"\n" + extra + "\n";
}

std::string wale_target(const std::string& curve, const std::string& extra = "") {
  return "[[targets]]\nname = \"wale\"\nprotocol = \"tensile\"\ndirection = \"wale\"\neffects = \"-friction\"\n"
         "set = [\"load_steps=3\"]\ncurve = \"" +
         curve + "\"\n" + extra + "\n";
}

const std::vector<double> kStrains = {0.05, 0.1, 0.15, 0.2};

FitProblem FitRun::load_small(const std::string& fit, const std::string& bounds) {
  if (!fs::exists(dir_ / "wale.csv")) write_curve("wale.csv", kStrains, {0.2, 0.5, 1.0, 1.6});
  return load(acrylic_swatch(3) + "[[parameters]]\nname = \"k_w\"\n" + bounds + "start = 0.1\n\n" +
              wale_target("wale.csv") + fit);
}

// ½ Σ r² of the problem at k_w = value (scale "rms", weight 1, no loss).
double cost_at(const FitProblem& pb, double value) {
  Material m = pb.material;
  set_parameter(m, pb.parameters[0].id, value);
  const auto y = simulate_targets(pb, m);
  double c = 0;
  for (size_t t = 0; t < pb.targets.size(); ++t)
    for (size_t i = 0; i < y[t].size(); ++i) {
      const double r = (y[t][i] - pb.targets[t].y[i]) * pb.targets[t].weight / pb.targets[t].scale_at(i);
      c += 0.5 * r * r;
    }
  return c;
}

// A start point whose simulation fails is not a fit: before, the failed run
// was scored as y = 0 (cost n/2 with scale "rms"), its zero Jacobian ended
// Ceres on the gradient test, and the fit reported "converged" there. Now
// the fit stops with a message naming the target and the failure, and the
// result (start values, NaN cost, the target incomplete) can still be written.
TEST_F(FitRun, FailedSimulationAtTheStartStopsTheFitAndSaysWhy) {
  write_curve("course.csv", kStrains, {0.5, 1.0, 1.5, 2.0});
  const FitProblem pb = load(acrylic_swatch(3) + "[[parameters]]\nname = \"k_b\"\nlower = 1e-9\nupper = 1e-6\n"
                                                 "start = 7e-8\n\n" +
                             course_target("course.csv") + "[fit]\nmax_iterations = 2\n");
  std::vector<std::string> lines;
  FitRunOptions run;
  run.log = [&](const std::string& l) { lines.push_back(l); };
  run.checkpoint = path("out.h5.checkpoint");
  const FitResult r = run_fit(pb, run);
  EXPECT_FALSE(r.converged) << r.message;
  // Said once, by the message (the caller prints it), not also in the
  // progress lines; and no checkpoint invites a --resume.
  EXPECT_TRUE(r.start_failed);
  for (const auto& l : lines) EXPECT_EQ(l.find("failed"), std::string::npos) << l;
  EXPECT_FALSE(fs::exists(run.checkpoint));
  EXPECT_NE(r.message.find("start point k_b=7e-08"), std::string::npos) << r.message;
  EXPECT_NE(r.message.find("target course"), std::string::npos) << r.message;
  EXPECT_NE(r.message.find("mounting the swatch"), std::string::npos) << r.message;
  EXPECT_TRUE(std::isnan(r.cost)) << r.cost;
  ASSERT_EQ(r.value.size(), 1u);
  EXPECT_NEAR(r.value[0], pb.parameters[0].start, 1e-12 * pb.parameters[0].start);
  EXPECT_FALSE(r.determined[0]);
  EXPECT_TRUE(std::isnan(r.std[0]));
  ASSERT_EQ(r.targets.size(), 1u);
  EXPECT_FALSE(r.targets[0].complete);
  for (double y : r.targets[0].y_fit) EXPECT_TRUE(std::isnan(y));
  // What can be written is written.
  write_fit_result(path("out.h5"), pb, r, "test");
  EXPECT_EQ(h5::File::open(path("out.h5")).read_attr_string("/fit", "message"), r.message);
  // Once the centre has failed the point cannot be scored, so the perturbed
  // runs of k_b's column not yet started are skipped (fit/job_queue.hpp):
  // on one thread none runs; with guided differences none either, as they
  // wait for the centre's recorded solves. (On two threads one starts beside
  // the centre, and which fails first is the scheduler's: not checked.)
  FitProblem serial = pb;
  serial.options.threads = 1;
  EXPECT_EQ(run_fit(serial, FitRunOptions{}).simulations, 1);
  FitProblem guided = pb;
  guided.options.guided_differences = true;
  const FitResult g = run_fit(guided, FitRunOptions{});
  EXPECT_TRUE(g.start_failed);
  EXPECT_EQ(g.simulations, 1);
}

// A candidate whose simulation fails is rejected, never accepted. Two
// targets pull k_b opposite ways: the wale curve (from k_b = 3e-7, where
// the course pull cannot mount) upwards with weight 4, the course curve
// (the negative of the start's: any failed run scored as y = 0 beats it)
// downwards. Before, the first step went up into the failing range and was
// accepted at the fake cost; now every accepted point, and the best, mounts.
TEST_F(FitRun, CandidateWhoseSimulationFailsIsNeverAccepted) {
  const std::string parameters = "[[parameters]]\nname = \"k_b\"\nlower = 4.5e-8\nupper = 1e-6\nstart = 7e-8\n\n";
  const std::vector<double> ones(kStrains.size(), 1.0);
  write_curve("course.csv", kStrains, ones);
  write_curve("wale.csv", kStrains, ones);
  const std::string text = acrylic_swatch(4) + parameters + course_target("course.csv") +
                           wale_target("wale.csv", "weight = 4\n") + "[fit]\nmax_iterations = 2\n";
  FitProblem pb = load(text);
  // The targets: course = −(the start's course curve), wale = the wale curve at k_b = 3e-7.
  std::vector<int> complete;
  const auto start = simulate_targets(pb, pb.material, &complete);
  ASSERT_EQ(complete, (std::vector<int>{1, 1}));
  Material stiff = pb.material;
  set_parameter(stiff, FitParameter::BendingStiffness, 3e-7);
  const auto truth = simulate_targets(pb, stiff, &complete);
  ASSERT_EQ(complete[1], 1);
  ASSERT_EQ(complete[0], 0) << "the course pull must fail to mount at k_b = 3e-7 for this test";
  std::vector<double> course(start[0].size());
  for (size_t i = 0; i < course.size(); ++i) course[i] = -start[0][i];
  write_curve("course.csv", kStrains, course);
  write_curve("wale.csv", kStrains, truth[1]);
  pb = load(text);

  std::vector<std::string> lines;
  FitRunOptions run;
  run.log = [&](const std::string& l) { lines.push_back(l); };
  const FitResult r = run_fit(pb, run);
  // The first step does go into the failing range (the premise of the test).
  bool failed_candidate = false;
  for (const auto& l : lines) failed_candidate = failed_candidate || l.find("the simulation failed at") != std::string::npos;
  EXPECT_TRUE(failed_candidate);
  // The best point's simulations all ran: every target complete, finite cost.
  for (const auto& t : r.targets) EXPECT_TRUE(t.complete) << t.name << " at k_b = " << r.value[0];
  EXPECT_TRUE(std::isfinite(r.cost));
  Material best = pb.material;
  set_parameter(best, FitParameter::BendingStiffness, r.value[0]);
  simulate_targets(pb, best, &complete);
  EXPECT_EQ(complete, (std::vector<int>{1, 1})) << "k_b = " << r.value[0];
  // And so did every accepted point of the history.
  for (const auto& h : r.history) {
    Material m = pb.material;
    set_parameter(m, FitParameter::BendingStiffness, h.values[0]);
    simulate_targets(pb, m, &complete);
    EXPECT_EQ(complete[0], 1) << "iteration " << h.iteration << ", k_b = " << h.values[0];
  }
}

// --resume continues only the fit that wrote the checkpoint: a checkpoint
// stores the parsed problem's signature (bounds, log flags, starts, target
// samples and options, ...) and the point in natural units; before, only the
// parameter names were compared, so a checkpoint written with log = true
// was read back with log = false as k_w = ln k_w (or with other bounds,
// other curves) without a word.
TEST_F(FitRun, ResumeRefusesACheckpointOfAnotherFit) {
  const FitProblem pb = load_small("[fit]\nmax_iterations = 0\n");
  FitRunOptions first;
  first.checkpoint = path("fit.checkpoint");
  run_fit(pb, first);
  ASSERT_TRUE(fs::exists(first.checkpoint));
  FitRunOptions resume = first;
  resume.resume = true;
  auto expect_refused = [&](const FitProblem& other, const std::string& key, const std::string& value) {
    try {
      run_fit(other, resume);
      ADD_FAILURE() << "resumed a checkpoint of another fit (" << key << ")";
    } catch (const ConfigError& e) {
      const std::string what = e.what();
      EXPECT_EQ(e.source(), first.checkpoint) << what;
      EXPECT_EQ(e.key(), key) << what;
      EXPECT_EQ(e.value(), value) << what;
      EXPECT_NE(what.find(pb.source), std::string::npos) << what;
    }
  };
  FitProblem linear = pb;
  linear.parameters[0].log = false;
  expect_refused(linear, "parameters[0].log", "true");
  FitProblem bounds = pb;
  bounds.parameters[0].upper = 2.0;
  expect_refused(bounds, "parameters[0].upper", "1");
  FitProblem curve = pb;
  curve.targets[0].y[1] *= 1.01;
  try {
    run_fit(curve, resume);
    ADD_FAILURE() << "resumed with another target curve";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.key(), "targets[0].samples") << e.what();
  }
  // The same problem resumes.
  const FitResult r = run_fit(pb, resume);
  EXPECT_TRUE(r.resumed);
  EXPECT_NEAR(r.value[0], pb.parameters[0].start, 1e-12 * pb.parameters[0].start);
}

// Each /history row is the accepted point after that iteration with its own
// cost; a rejected step's candidate cost is kept apart (candidate_cost) and
// flagged (accepted = 0). Before, a rejected row paired the candidate's
// cost (here the largest double: the candidate left the box) with the
// accepted point's parameters. Bounds ±5 % around the start and a target 5×
// the start's curve make the first step leave the box.
TEST_F(FitRun, HistoryPairsEachPointWithItsOwnCost) {
  const std::string bounds = "lower = 0.095\nupper = 0.105\n";
  FitProblem pb = load_small("", bounds);
  const auto start = simulate_targets(pb, pb.material);
  std::vector<double> y = start[0];
  for (double& v : y) v *= 5;
  write_curve("wale.csv", kStrains, y);
  pb = load_small("[fit]\nmax_iterations = 2\n", bounds);
  const FitResult r = run_fit(pb);
  ASSERT_EQ(r.history.size(), 3u);
  EXPECT_TRUE(r.history[0].accepted);
  bool rejected = false;
  for (size_t i = 0; i < r.history.size(); ++i) {
    const FitIteration& h = r.history[i];
    EXPECT_NEAR(h.cost, cost_at(pb, h.values[0]), 1e-9 * h.cost) << "iteration " << h.iteration;
    if (h.accepted) {
      EXPECT_EQ(h.candidate_cost, h.cost) << "iteration " << h.iteration;
    } else {
      rejected = true;
      ASSERT_GT(i, 0u);
      EXPECT_EQ(h.cost, r.history[i - 1].cost);
      EXPECT_EQ(h.values, r.history[i - 1].values);
      EXPECT_FALSE(h.candidate_cost <= h.cost) << h.candidate_cost;  // NaN (not evaluated) or worse
    }
  }
  EXPECT_TRUE(rejected) << "the first step must leave the box for this test";
  // In the result file.
  write_fit_result(path("out.h5"), pb, r, "test");
  const h5::File f = h5::File::open(path("out.h5"));
  const auto accepted = f.read_ints("/history/accepted");
  const auto cost = f.read_doubles("/history/cost");
  ASSERT_EQ(accepted.size(), r.history.size());
  ASSERT_EQ(f.read_doubles("/history/candidate_cost").size(), r.history.size());
  for (size_t i = 0; i < accepted.size(); ++i) {
    EXPECT_EQ(accepted[i], r.history[i].accepted ? 1 : 0);
    EXPECT_EQ(cost[i], r.history[i].cost);
  }
}

// Resuming from a checkpoint written at iteration 0 (max_iterations = 0)
// continues the history from it: iterations 0, 1, each once. Before, the
// resumed solve's iteration 0 (the checkpoint's point again) was recorded
// as a second iteration 0, since only an offset > 0 marked a resume.
TEST_F(FitRun, ResumeFromIterationZeroDoesNotRepeatIt) {
  const FitProblem pb = load_small();
  FitRunOptions first;
  first.checkpoint = path("fit.checkpoint");
  first.max_iterations = 0;
  const FitResult a = run_fit(pb, first);
  ASSERT_EQ(a.history.size(), 1u);
  FitRunOptions resume = first;
  resume.resume = true;
  resume.max_iterations = 1;
  // A fresh fit with no iterations says so, not that it resumed.
  EXPECT_EQ(a.message.find("resuming"), std::string::npos) << a.message;
  EXPECT_NE(a.message.find("max_iterations = 0"), std::string::npos) << a.message;
  const FitResult b = run_fit(pb, resume);
  ASSERT_EQ(b.history.size(), 2u);
  for (size_t i = 0; i < b.history.size(); ++i) EXPECT_EQ(b.history[i].iteration, static_cast<int>(i));
  EXPECT_EQ(b.history[0].cost, a.history[0].cost);
}

}  // namespace
}  // namespace knitcal
