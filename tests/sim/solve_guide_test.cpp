// SolveGuide (sim/solve_guide.hpp): which recorded state a static solve
// starts from, and that a solve falls back to its own warm start when the
// guide's state does not converge.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "sim/model.hpp"
#include "sim/presets.hpp"
#include "sim/scenes.hpp"
#include "sim/simulator.hpp"
#include "sim/solve_guide.hpp"
#include "sim/swatch.hpp"

namespace knitcal {
namespace {

// The DoF layout of a 2 × 2 garter without sliding, `prescribed` entries held.
DofLayout layout_with(const std::vector<int>& prescribed) {
  Topology t = build_topology(parse_pattern("garter"), 2, 2);
  Effects fx = Effects::none();
  fx.stretch = true;
  DofLayout layout(t, fx);
  for (int i : prescribed) layout.prescribe(i);
  return layout;
}

Eigen::VectorXd with_value(const DofLayout& layout, int index, double v) {
  Eigen::VectorXd c = Eigen::VectorXd::Zero(layout.full_size());
  c[index] = v;
  return c;
}

TEST(SolveGuide, StartsFromTheNearestStateWithinHalfItsStep) {
  const DofLayout layout = layout_with({0});
  SolveGuide g;
  for (double v : {0.0, 1.0, 2.0, 3.0}) g.record(layout, with_value(layout, 0, v));
  // The first state of a set matches only exactly.
  EXPECT_EQ(g.find(layout, with_value(layout, 0, 0.0), 0), 0);
  EXPECT_EQ(g.find(layout, with_value(layout, 0, 1e-6), 0), -1);
  // Later states: the nearest within half a step (steps of 1 here).
  EXPECT_EQ(g.find(layout, with_value(layout, 0, 1.3), 0), 1);
  EXPECT_EQ(g.find(layout, with_value(layout, 0, 1.7), 0), 2);
  EXPECT_EQ(g.find(layout, with_value(layout, 0, 3.5), 0), 3);
  EXPECT_EQ(g.find(layout, with_value(layout, 0, 3.6), 0), -1);
  // Forward from the last state used: a run going back over the same
  // placements (an unloading after a loading) is not sent back.
  EXPECT_EQ(g.find(layout, with_value(layout, 0, 1.0), 2), -1);
  EXPECT_EQ(g.find(layout, with_value(layout, 0, 2.0), 2), 2);
}

// A cycle: loading to 3 and unloading through nearly the same placements.
// A run a little off the recorded one (a perturbed gauge) is started from
// the loading state although an unloading one is nearer, and a re-solve at
// one placement (a correction) is preferred to the solve before it.
TEST(SolveGuide, FollowsTheLoadingOfACycleAndPrefersTheLatestReSolve) {
  const DofLayout layout = layout_with({0});
  SolveGuide g;
  for (double v : {0.0, 1.0, 2.0, 3.0, 3.0, 2.01, 1.01}) g.record(layout, with_value(layout, 0, v));
  EXPECT_EQ(g.find(layout, with_value(layout, 0, 1.02), 0), 1);
  EXPECT_EQ(g.find(layout, with_value(layout, 0, 2.02), 1), 2);
  EXPECT_EQ(g.find(layout, with_value(layout, 0, 3.0), 2), 4);
  EXPECT_EQ(g.find(layout, with_value(layout, 0, 2.02), 4), 5);
  EXPECT_EQ(g.find(layout, with_value(layout, 0, 1.02), 5), 6);
}

// The search looks at 64 states, the last one used and the 63 after it: a
// state further on is not found from far behind it, but is from nearer.
TEST(SolveGuide, SearchesAWindowOf64StatesPastTheLastOneUsed) {
  const DofLayout layout = layout_with({0});
  SolveGuide g;
  for (int v = 0; v < 100; ++v) g.record(layout, with_value(layout, 0, v));
  EXPECT_EQ(g.find(layout, with_value(layout, 0, 63.0), 0), 63);
  EXPECT_EQ(g.find(layout, with_value(layout, 0, 64.0), 0), -1);
  EXPECT_EQ(g.find(layout, with_value(layout, 0, 80.0), 0), -1);
  EXPECT_EQ(g.find(layout, with_value(layout, 0, 80.0), 17), 80);
  EXPECT_EQ(g.find(layout, with_value(layout, 0, 99.2), 36), 99);
}

TEST(SolveGuide, IgnoresStatesWithOtherPrescribedDofs) {
  const DofLayout a = layout_with({0}), b = layout_with({1});
  SolveGuide g;
  g.record(a, with_value(a, 0, 0.0));
  EXPECT_EQ(g.find(a, with_value(a, 0, 0.0), 0), 0);
  EXPECT_EQ(g.find(b, with_value(b, 0, 0.0), 0), -1);
}

// A guide whose states cannot converge (not finite) costs the solve its
// guided attempt only: it falls back and reaches the unguided solve's
// equilibrium exactly; a good guide reaches it within Newton's tolerance in
// far fewer iterations.
TEST(SolveGuide, FallsBackToTheWarmStartAndRecordsEachEquilibrium) {
  Effects fx = Effects::all();
  fx.inertia = false;
  fx.damping = false;
  fx.friction = false;
  Model m = build_model(build_swatch(preset_swatch("sweater", "garter", 4, 4)), preset("sweater").material, fx);
  m.layout.prescribe_nodes(course_nodes(m.topology(), 0));
  m.layout.prescribe_nodes(course_nodes(m.topology(), 3));
  SimulatorOptions so;
  so.newton.force_scale = characteristic_force(m);
  auto solve = [&](const SolveGuide* follow, SolveGuide* record, int* iterations) {
    Simulator sim(m, so);
    sim.layout_changed();
    sim.set_guide(follow, record);
    const StepStats st = sim.solve_static();
    EXPECT_TRUE(st.converged);
    if (iterations) *iterations = st.newton_iterations;
    return std::make_pair(sim.config, std::make_pair(sim.guided_solves(), sim.guide_fallbacks()));
  };
  SolveGuide recorded;
  int plain_its = 0, good_its = 0;
  const auto plain = solve(nullptr, &recorded, &plain_its);
  ASSERT_EQ(recorded.size(), 1);
  EXPECT_EQ((recorded.config(0) - plain.first).cwiseAbs().maxCoeff(), 0.0);

  SolveGuide bad;
  Eigen::VectorXd nan = plain.first;
  for (int i = 0; i < m.layout.full_size(); ++i)
    if (m.layout.kind(i) == DofKind::Free) nan[i] = std::numeric_limits<double>::quiet_NaN();
  bad.record(m.layout, nan);
  const auto fell_back = solve(&bad, nullptr, nullptr);
  EXPECT_EQ(fell_back.second.first, 1);
  EXPECT_EQ(fell_back.second.second, 1);
  EXPECT_EQ((fell_back.first - plain.first).cwiseAbs().maxCoeff(), 0.0);

  const auto good = solve(&recorded, nullptr, &good_its);
  EXPECT_EQ(good.second.first, 1);
  EXPECT_EQ(good.second.second, 0);
  EXPECT_LE(good_its, 1);
  EXPECT_GT(plain_its, 20);
  EXPECT_LT((good.first - plain.first).cwiseAbs().maxCoeff(), 1e-9);
}

}  // namespace
}  // namespace knitcal
