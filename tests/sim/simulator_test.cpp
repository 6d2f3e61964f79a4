// The implicit solver's energy behaviour and basics (MODEL.md §4–5):
// backward Euler's first-order energy dissipation without damping, static
// equilibrium, the one-linearised-step scheme's convergence to Newton as
// h → 0, friction anchors under stretch and release, and Rayleigh damping
// under a moving clamp. Every test prints the figures it checks.
#include "sim/scenes.hpp"
#include "sim/simulator.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "sim/configuration.hpp"
#include "sim/errors.hpp"
#include "sim/friction_model.hpp"
#include "sim/linear_solver.hpp"
#include "sim/model.hpp"
#include "sim/presets.hpp"
#include "sim/swatch.hpp"

#include <Eigen/SparseCholesky>

namespace knitcal {
namespace {

Model make_model(int courses, int wales, const Material& material, const Effects& effects,
                 const std::string& pattern = "garter") {
  return build_model(build_swatch(preset_swatch("sweater", pattern, courses, wales)), material,
                     effects);
}

Material sweater() { return preset("sweater").material; }

std::vector<int> course_heads(const Model& m, int course) {
  return course_nodes(m.topology(), course);
}

SimulatorOptions options_for(const Model& m, double h) {
  SimulatorOptions o;
  o.newton.force_scale = characteristic_force(m);
  o.time_step = h;
  return o;
}

int num_nodes(const Model& m) { return static_cast<int>(m.topology().nodes.size()); }

// Static relaxation from the (far from equilibrium) layout needs well over
// the default 50 Newton iterations (see the stability notes); relaxations
// here raise the cap, then restore the caller's options.
StepStats relax(Simulator& sim, int max_iterations = 1000) {
  const int saved = sim.options().newton.max_iterations;
  sim.options().newton.max_iterations = max_iterations;
  const StepStats st = sim.solve_static();
  sim.options().newton.max_iterations = saved;
  return st;
}

// ---------------------------------------------------------------------------
// (1) Without damping, backward Euler dissipates energy at first order in h.
//
// Garter 4×4, bind-off row pinned, no gravity, no friction (Coulomb slip is
// a physical, h-independent dissipation and would mask the numerical one),
// damping off, inertia on. "Plucked": the swatch is relaxed statically under
// a load of 9.81 m/s² across its plane (−z), the load is removed and the
// swatch swings freely from that deflected shape, which excites mostly its
// lowest modes. The energy available is E0 − V_eq (V_eq: the elastic energy
// of the unloaded equilibrium); drift = (E0 − E(T)) / (E0 − V_eq) over
// T = 20 ms at h = 1, 0.5, 0.25 ms. Tolerance, shrinking with h:
// drift ≤ kDriftPerSecond · h with kDriftPerSecond = 100 /s (10 % at 1 ms,
// 2.5 % at 0.25 ms); the drift must decrease strictly with h, roughly halving
// (ratio in [1.4, 2.6]); and the energy must never grow from one step to the
// next by more than 1e-9 relative.

struct Plucked {
  Effects fx;
  Model model;
  Eigen::VectorXd deflected;  // initial configuration
  double v_eq = 0;            // J, elastic energy of the unloaded equilibrium
};

void pluck(Plucked& p) {
  p.fx = Effects::all();
  p.fx.set("gravity", false);
  p.fx.set("friction", false);
  p.fx.set("damping", false);
  Material mat = sweater();
  mat.gravity_m_per_s2 = Vec3(0, 0, -9.81);
  p.model = make_model(4, 4, mat, p.fx);
  Model& m = p.model;
  m.layout.prescribe_nodes(course_heads(m, 3));
  Simulator sim(m, options_for(m, 1e-3));
  sim.layout_changed();
  const StepStats a = relax(sim);
  ASSERT_TRUE(a.converged) << "unloaded relaxation: residual " << a.residual;
  p.v_eq = sim.energy().elastic;
  const Eigen::VectorXd equilibrium = sim.config;
  m.effects.gravity = true;
  rebuild_terms(m, sim.config);
  sim.layout_changed();
  const StepStats b = relax(sim);
  ASSERT_TRUE(b.converged) << "loaded relaxation: residual " << b.residual;
  m.effects.gravity = false;
  rebuild_terms(m, sim.config);
  p.deflected = sim.config;
  double deflection = 0;
  for (int k = 0; k < num_nodes(m); ++k)
    deflection = std::max(deflection, std::abs(p.deflected[x_index(k) + 2] - equilibrium[x_index(k) + 2]));
  std::printf("[pluck] relaxations: %d and %d Newton iterations; deflection %.3e m, V_eq %.6e J\n",
              a.newton_iterations, b.newton_iterations, deflection, p.v_eq);
}

struct DriftRun {
  double drift = 0;              // (E0 − E_end) / (E0 − V_eq)
  double max_step_increase = 0;  // relative to E_k, max (E_{k+1} − E_k)/E_k
  int steps = 0;
};

DriftRun swing(Plucked& p, double h, double duration) {
  Simulator sim(p.model, options_for(p.model, h));
  sim.layout_changed();
  sim.config = p.deflected;
  const EnergyBreakdown e0 = sim.energy();
  DriftRun r;
  r.max_step_increase = -1e300;
  double prev = e0.total();
  const int steps = static_cast<int>(std::lround(duration / h));
  for (int i = 0; i < steps; ++i) {
    StepStats s;
    try {
      s = sim.step();
    } catch (const NumericalError& err) {
      ADD_FAILURE() << "h = " << h << ": " << err.what();
      break;
    }
    EXPECT_EQ(s.retries, 0) << "h = " << h << " step " << i;
    const double now = sim.energy().total();
    EXPECT_TRUE(std::isfinite(now));
    r.max_step_increase = std::max(r.max_step_increase, (now - prev) / prev);
    prev = now;
    ++r.steps;
  }
  EXPECT_NEAR(sim.time, duration, 1e-12);
  r.drift = (e0.total() - prev) / (e0.total() - p.v_eq);
  std::printf("[swing] h %.2e s: steps %d  E0 %.8e J (E0 − V_eq %.4e J)  E_end %.8e J  drift %.4e "
              "(of E0: %.3e)  max relative step increase %.3e\n",
              h, r.steps, e0.total(), e0.total() - p.v_eq, prev, r.drift,
              (e0.total() - prev) / e0.total(), r.max_step_increase);
  std::fflush(stdout);
  return r;
}

TEST(Simulator, UndampedEnergyDriftIsFirstOrderInTimeStep) {
  constexpr double kDriftPerSecond = 100.0;
  Plucked p;
  pluck(p);
  if (HasFatalFailure()) return;
  const double duration = 20e-3, h = 1e-3;
  const DriftRun a = swing(p, h, duration);
  const DriftRun b = swing(p, h / 2, duration);
  const DriftRun c = swing(p, h / 4, duration);
  std::printf("[swing] drift ratios: h/(h/2) %.3f, (h/2)/(h/4) %.3f (first order: 2)\n",
              a.drift / b.drift, b.drift / c.drift);
  for (const DriftRun* r : {&a, &b, &c}) {
    EXPECT_GT(r->drift, 0);  // backward Euler loses energy
    EXPECT_LE(r->max_step_increase, 1e-9);
  }
  EXPECT_LE(a.drift, kDriftPerSecond * h);
  EXPECT_LE(b.drift, kDriftPerSecond * h / 2);
  EXPECT_LE(c.drift, kDriftPerSecond * h / 4);
  EXPECT_LT(c.drift, b.drift);
  EXPECT_LT(b.drift, a.drift);
  EXPECT_GT(a.drift / b.drift, 1.4);
  EXPECT_LT(a.drift / b.drift, 2.6);
  EXPECT_GT(b.drift / c.drift, 1.4);
  EXPECT_LT(b.drift / c.drift, 2.6);
}

// ---------------------------------------------------------------------------
// (2) Statics: garter 4×4, cast-on row clamped, gravity on. With the default
// options (50 Newton iterations) solve_static must converge; if it does not,
// the test goes on from where it stopped with a cap of 1000 to report what
// convergence takes, and checks the equilibrium there. The check: the
// force-scaled ∞-norm of the gradient over the free DoFs, at the returned
// configuration, is below the Newton tolerance. With friction on and the
// default single anchor projection, solve_static projects the anchors after
// converging, which by design leaves a residual of up to k_f × (anchor
// change); that residual is printed, and consistency is checked with
// iterated anchors below.

double scaled_gradient(Simulator& sim, bool with_friction) {
  Eigen::VectorXd g;
  sim.assembler().assemble(sim.config, Need::Gradient, &g, false,
                           [&](const std::string& name) { return with_friction || name != "friction"; });
  return g.size() ? g.cwiseAbs().maxCoeff() / sim.options().newton.force_scale : 0.0;
}

TEST(Simulator, StaticEquilibriumWithClampedBottomRowAndGravity) {
  for (const bool friction : {false, true}) {
    Effects fx = Effects::all();
    fx.set("friction", friction);
    Model m = make_model(4, 4, sweater(), fx);
    m.layout.prescribe_nodes(course_heads(m, 0));
    Simulator sim(m, options_for(m, 1e-3));
    sim.layout_changed();
    const StepStats st = sim.solve_static();
    std::printf("[statics] friction %d, default options: converged %d newton %d line-search %d "
                "residual %.3e\n",
                friction ? 1 : 0, st.converged ? 1 : 0, st.newton_iterations,
                st.line_search_steps, st.residual);
    EXPECT_TRUE(st.converged) << "friction " << friction << ": residual " << st.residual
                              << " after " << st.newton_iterations << " Newton iterations";
    StepStats fin = st;
    if (!st.converged) {
      fin = relax(sim);
      std::printf("[statics] friction %d, continued with a cap of 1000: converged %d after %d "
                  "more iterations, residual %.3e\n",
                  friction ? 1 : 0, fin.converged ? 1 : 0, fin.newton_iterations, fin.residual);
    }
    ASSERT_TRUE(fin.converged);
    EXPECT_LE(fin.residual, sim.options().newton.tolerance);
    EXPECT_TRUE(sim.config.allFinite());
    const double g = scaled_gradient(sim, true);
    std::printf("[statics] friction %d: anchors moved by the final projection %d; |grad|/F at the "
                "returned configuration %.3e (tolerance %.1e)\n",
                friction ? 1 : 0, fin.anchors_moved, g, sim.options().newton.tolerance);
    if (!friction || fin.anchors_moved == 0) {
      EXPECT_LE(g, sim.options().newton.tolerance) << "friction " << friction;
    }
    // The swatch stands on its clamped row: its top stays above the clamp.
    double y_clamp = -1e9, y_top = -1e9;
    for (int k : course_heads(m, 0)) y_clamp = std::max(y_clamp, sim.config[x_index(k) + 1]);
    for (int k = 0; k < num_nodes(m); ++k) y_top = std::max(y_top, sim.config[x_index(k) + 1]);
    EXPECT_GT(y_top, y_clamp);
  }
}

// The relaxation flow (Simulator::relax_flow) is an implicit gradient flow:
// each step minimises V + ‖q − q_n‖²_M/(2h²), so V never rises from step to
// step (up to the Newton tolerance), and after 40 steps with h growing 30 %
// per step the state is a static equilibrium (the static solve from it
// needs few iterations, against hundreds from the layout). The flow leaves
// the run's clock, step size, damping and anchor projection as they were.
TEST(Simulator, RelaxationFlowDescendsToAnEquilibrium) {
  Effects fx = Effects::all();
  fx.set("gravity", false);
  fx.set("inertia", true);
  Model m = make_model(4, 4, sweater(), fx);
  m.layout.prescribe_nodes(course_heads(m, 0));
  m.layout.prescribe_nodes(course_heads(m, 3));
  Simulator sim(m, options_for(m, 1e-3));
  sim.layout_changed();
  const double e_layout = sim.energy().elastic;
  double e_prev = e_layout, h = 1e-3, worst_rise = 0;
  int newton = 0;
  for (int k = 0; k < 40; ++k, h *= 1.3) {
    const StepStats st = sim.relax_flow(1, h, 1.3);
    ASSERT_TRUE(st.converged);
    newton += st.newton_iterations;
    const double e = sim.energy().elastic;
    worst_rise = std::max(worst_rise, (e - e_prev) / e_layout);
    e_prev = e;
  }
  const double e_flow = e_prev;
  std::printf("[flow] elastic energy %.4g J at the layout, %.4g J after 40 flow steps (%d Newton "
              "iterations); largest rise between steps %.2e of the layout's\n",
              e_layout, e_flow, newton, worst_rise);
  EXPECT_LT(e_flow, 0.5 * e_layout);
  EXPECT_LT(worst_rise, 1e-7);  // measured 4.3e-9: the end of the flow, at Newton tolerance
  EXPECT_EQ(sim.time, 0.0);
  EXPECT_EQ(sim.options().time_step, 1e-3);
  EXPECT_TRUE(sim.model().effects.damping);
  EXPECT_TRUE(sim.options().project_static_anchors);
  EXPECT_EQ(sim.velocity.cwiseAbs().maxCoeff(), 0.0);
  const StepStats st = sim.solve_static();
  std::printf("[flow] static solve after the flow: converged %d in %d Newton iterations\n", st.converged ? 1 : 0,
              st.newton_iterations);
  EXPECT_TRUE(st.converged);
  EXPECT_LE(st.newton_iterations, 10);
}

// The Levenberg–Marquardt mode (exact Hessian, adaptive diagonal shift, no
// PSD projection) reaches a static equilibrium that is a strict local
// minimum, not a saddle: the exact Hessian there is positive definite.
TEST(Simulator, ShiftedNewtonReachesAMinimumNotASaddle) {
  Effects fx = Effects::all();
  fx.friction = false;
  Model m = make_model(4, 4, sweater(), fx);
  m.layout.prescribe_nodes(course_heads(m, 0));
  SimulatorOptions o = options_for(m, 1e-3);
  o.newton.projection = Projection::Shifted;
  Simulator sim(m, o);
  sim.layout_changed();
  const StepStats st = sim.solve_static();
  std::printf("[statics] shifted Newton: converged %d, %d iterations, residual %.3e\n", st.converged ? 1 : 0,
              st.newton_iterations, st.residual);
  ASSERT_TRUE(st.converged);
  EXPECT_LE(scaled_gradient(sim, false), o.newton.tolerance);
  Eigen::VectorXd g;
  sim.assembler().assemble(sim.config, Need::Hessian, &g, false);
  const Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>, Eigen::Lower> ldlt(sim.assembler().hessian());
  ASSERT_EQ(ldlt.info(), Eigen::Success);
  const double smallest = ldlt.vectorD().minCoeff(), largest = ldlt.vectorD().maxCoeff();
  std::printf("[statics] shifted Newton: LDLᵀ pivots of the exact Hessian in [%.3e, %.3e]\n", smallest, largest);
  EXPECT_GT(smallest, 0);
}

// With the anchors iterated to consistency (anchor_iterations > 1) the final
// configuration is an equilibrium with the final anchors, up to k_f times the
// anchor tolerance. (Cap raised to 1000, as above.)
TEST(Simulator, StaticEquilibriumWithIteratedAnchors) {
  Model m = make_model(4, 4, sweater(), Effects::all());
  m.layout.prescribe_nodes(course_heads(m, 0));
  SimulatorOptions o = options_for(m, 1e-3);
  o.anchor_iterations = 20;
  o.newton.max_iterations = 1000;
  Simulator sim(m, o);
  sim.layout_changed();
  const StepStats st = sim.solve_static();
  const double g = scaled_gradient(sim, true);
  const double bound =
      o.anchor_tolerance * m.material.friction_stiffness_N_per_m / o.newton.force_scale +
      o.newton.tolerance;
  std::printf("[statics iterated anchors] converged %d newton %d residual %.3e anchors moved %d "
              "|grad|/F %.3e (bound %.3e)\n",
              st.converged ? 1 : 0, st.newton_iterations, st.residual, st.anchors_moved, g, bound);
  EXPECT_TRUE(st.converged);
  EXPECT_LE(g, bound);
}

// The consistent scheme solves stick and slip in one solve: the result is an
// equilibrium with the projected anchors (the projection only records the
// slip solved for), every anchor force is within its Coulomb bound μN (N
// lagged to the start of the solve), and the held-anchor scheme iterated
// from the same mount approaches it.
TEST(Simulator, ConsistentFrictionReachesCoulombEquilibriumInOneSolve) {
  // A 4 × 4 garter between clamped bottom and top rows, mounted (a static
  // solve), then stretched by 20 % in one static load step: enough to slip.
  auto model = [] {
    Model m = make_model(4, 4, sweater(), Effects::all());
    std::vector<int> clamp = course_heads(m, 0);
    for (int k : course_heads(m, 3)) clamp.push_back(k);
    m.layout.prescribe_nodes(clamp);
    return m;
  };
  auto options = [](const Model& m, bool consistent, int anchor_iterations) {
    SimulatorOptions o = options_for(m, 1e-3);
    o.consistent_friction = consistent;
    o.anchor_iterations = anchor_iterations;
    o.newton.max_iterations = 1000;
    return o;
  };
  auto report = [](const char* what, const StepStats& st) {
    std::printf("[consistent friction] %s: converged %d, newton %d, anchors moved %d, residual %.2e\n", what,
                st.converged ? 1 : 0, st.newton_iterations, st.anchors_moved, st.residual);
    EXPECT_TRUE(st.converged) << what;
  };
  auto mount_and_stretch = [&](Model& m, Simulator& sim, const char* what) {
    sim.layout_changed();
    report(what, sim.solve_static());
    double yb = 0, yt = 0;
    for (int k : course_heads(m, 0)) yb += sim.config[x_index(k) + 1];
    for (int k : course_heads(m, 3)) yt += sim.config[x_index(k) + 1];
    const double n = course_heads(m, 0).size();
    for (int k : course_heads(m, 3)) sim.config[x_index(k) + 1] += 0.2 * (yt - yb) / n;
  };
  Model m = model();
  Simulator sim(m, options(m, true, 1));
  mount_and_stretch(m, sim, "consistent, mount");
  const std::vector<double> normal = normal_compression(m, sim.config);
  report("consistent, stretched 20 % in one solve", sim.solve_static());
  const double g = scaled_gradient(sim, true);
  std::printf("[consistent friction] |grad|/F with the projected anchors %.3e (tolerance %.1e)\n", g,
              sim.options().newton.tolerance);
  EXPECT_LE(g, 10 * sim.options().newton.tolerance);
  const auto& ps = m.friction->params();
  const auto& st = m.friction->stencils();
  int slipping = 0;
  double worst = -1;
  for (size_t i = 0; i < ps.size(); ++i) {
    const double limit = m.material.friction_coefficient * normal[node_of_index(st[i][0])];
    const double force = std::abs(ps[i].k_f * (sim.config[st[i][0]] - ps[i].anchor));
    worst = std::max(worst, force - limit);
    if (limit > 0 && force >= limit * (1 - 1e-9)) ++slipping;
    EXPECT_TRUE(std::isinf(ps[i].slip_radius));  // held again after the solve
  }
  std::printf("[consistent friction] %d of %zu anchors at their Coulomb bound; largest force above it %.2e N\n",
              slipping, ps.size(), worst);
  EXPECT_LE(worst, 1e-12);
  EXPECT_GT(slipping, 0);

  // The held-anchor scheme from the same mount, iterated: it approaches the
  // consistent solve's result only slowly (each projection moves an anchor by
  // its excess over μN/k_f, and the soft sliding directions hardly move back).
  std::vector<double> distance;
  for (const int passes : {5, 40, 200}) {
    Model mi = model();
    Simulator iterated(mi, options(mi, true, 1));
    mount_and_stretch(mi, iterated, "mount");
    iterated.options().consistent_friction = false;
    iterated.options().anchor_iterations = passes;
    const StepStats it = iterated.solve_static();
    EXPECT_TRUE(it.converged);
    double ds = 0;
    for (int n = 0; n < num_nodes(m); ++n)
      for (int k = 3; k < kNodeStride; ++k)
        ds = std::max(ds, std::abs(sim.config[kNodeStride * n + k] - iterated.config[kNodeStride * n + k]));
    std::printf("[consistent friction] held anchors, %d projections: newton %d, anchor moves %d; largest arc "
                "difference from the consistent solve %.3e m\n", passes, it.newton_iterations, it.anchors_moved, ds);
    distance.push_back(ds);
  }
  // Measured 4.2e-4, 3.6e-4, 3.1e-4 m after 5, 40, 200 projections (still
  // about 24 anchors moving per pass at 200): closer with every count, never
  // there.
  EXPECT_LT(distance[1], distance[0]);
  EXPECT_LT(distance[2], distance[1]);
}

// ---------------------------------------------------------------------------
// (3) The one-linearised-step scheme: a trajectory whose distance from the
// converged-Newton one shrinks with h. Garter 4×4 hanging from its pinned
// bind-off row under gravity (all effects), 20 ms at h = 2, 1, 0.5 ms.

Eigen::VectorXd hang(double h, double duration, bool single_step, int* max_newton) {
  Model m = make_model(4, 4, sweater(), Effects::all());
  m.layout.prescribe_nodes(course_heads(m, 3));
  SimulatorOptions o = options_for(m, h);
  o.newton.single_step = single_step;
  Simulator sim(m, o);
  sim.layout_changed();
  *max_newton = 0;
  const int steps = static_cast<int>(std::lround(duration / h));
  for (int i = 0; i < steps; ++i) {
    StepStats st;
    try {
      st = sim.step();
    } catch (const NumericalError& err) {
      ADD_FAILURE() << "h = " << h << " single " << single_step << ": " << err.what();
      break;
    }
    EXPECT_TRUE(st.converged);
    *max_newton = std::max(*max_newton, st.newton_iterations);
    if (single_step) {
      EXPECT_LE(st.newton_iterations, 1 + st.retries);
    }
  }
  EXPECT_TRUE(sim.config.allFinite());
  EXPECT_NEAR(sim.time, duration, 1e-12);
  return sim.config;
}

TEST(Simulator, SingleLinearisedStepConvergesToNewtonAsStepShrinks) {
  const double duration = 20e-3;
  std::vector<double> diffs;
  for (const double h : {2e-3, 1e-3, 0.5e-3}) {
    int it_newton = 0, it_single = 0;
    const Eigen::VectorXd a = hang(h, duration, false, &it_newton);
    const Eigen::VectorXd b = hang(h, duration, true, &it_single);
    double d = 0;
    for (int k = 0; k < a.size() / kNodeStride; ++k)
      d = std::max(d, (a.segment<3>(x_index(k)) - b.segment<3>(x_index(k))).cwiseAbs().maxCoeff());
    double ds = 0;
    for (int k = 0; k < a.size(); ++k)
      if (k % kNodeStride >= 3) ds = std::max(ds, std::abs(a[k] - b[k]));
    diffs.push_back(d);
    std::printf("[single step] h %.2e s: max |x_single − x_newton| %.4e m, max arc difference "
                "%.4e m (Newton ≤ %d iterations per step)\n",
                h, d, ds, it_newton);
  }
  std::printf("[single step] ratios %.3f %.3f\n", diffs[0] / diffs[1], diffs[1] / diffs[2]);
  EXPECT_LT(diffs[1], diffs[0]);
  EXPECT_LT(diffs[2], diffs[1]);
}

// Inexact Newton (NewtonOptions::linear_forcing): the reused factor's CG
// stops at a relative residual of 1e-4 on a step's first solve instead of
// 1e-8. A 6 × 6 garter hanging for 20 steps of 1 ms, all effects on, CG
// preconditioned by a reused factor as at the sweater size: the trajectory
// moves by far less than the linearised scheme's own error, for fewer CG
// iterations.
struct Hung {
  Eigen::VectorXd config;
  long cg_iterations = 0;
};

Hung hang_reusing(bool single_step, double forcing) {
  Model m = make_model(6, 6, sweater(), Effects::all());
  m.layout.prescribe_nodes(course_heads(m, 5));
  SimulatorOptions o = options_for(m, 1e-3);
  o.newton.single_step = single_step;
  o.newton.linear.kind = LinearSolverKind::Reuse;
  o.newton.linear.reuse_by_cost = false;  // when to refactorise by iterations, not timings: deterministic
  o.newton.linear_forcing = forcing;
  Simulator sim(m, o);
  sim.layout_changed();
  for (int i = 0; i < 20; ++i) EXPECT_TRUE(sim.step().converged) << "step " << i;
  return {sim.config, sim.linear_solver().total_iterations()};
}

double max_position_gap(const Eigen::VectorXd& a, const Eigen::VectorXd& b) {
  double d = 0;
  for (int k = 0; k < a.size() / kNodeStride; ++k)
    d = std::max(d, (a.segment<3>(x_index(k)) - b.segment<3>(x_index(k))).cwiseAbs().maxCoeff());
  return d;
}

TEST(Simulator, InexactLinearSolvesKeepTheTrajectory) {
  const Hung newton = hang_reusing(false, 0), newton_inexact = hang_reusing(false, 1e-4);
  const Hung single = hang_reusing(true, 0), single_inexact = hang_reusing(true, 1e-4);
  const double scheme_error = max_position_gap(single.config, newton.config);
  const double newton_gap = max_position_gap(newton_inexact.config, newton.config);
  const double single_gap = max_position_gap(single_inexact.config, single.config);
  std::printf("[inexact] after 20 ms: converged Newton moves %.3e m (CG its %ld → %ld), the linearised scheme "
              "%.3e m (CG its %ld → %ld); the linearised scheme's own error %.3e m\n",
              newton_gap, newton.cg_iterations, newton_inexact.cg_iterations, single_gap, single.cg_iterations,
              single_inexact.cg_iterations, scheme_error);
  EXPECT_LT(newton_gap, 0.01 * scheme_error);
  EXPECT_LT(single_gap, 0.01 * scheme_error);
  EXPECT_LT(newton_inexact.cg_iterations, newton.cg_iterations);
  EXPECT_LT(single_inexact.cg_iterations, single.cg_iterations);
}

// ---------------------------------------------------------------------------
// (4) Friction: stretch and release. Garter 5×5, cast-on and bind-off rows
// clamped, no gravity, relaxed statically; the top clamp is raised by 40 % of
// the clamp distance in 4 quasi-static load steps and lowered back in 4.
// μ = 5 holds the arc coordinates (the anchors hardly move); μ = 0.3 lets them
// slip (anchors_moved > 0) and leaves them displaced.

struct StretchRelease {
  int anchors_moved = 0;         // during stretch and release (not the relaxation)
  double max_anchor_change = 0;  // m, relative to after the relaxation
  double max_arc_change = 0;     // m, final arc coordinates vs after the relaxation
  bool converged = true;
};

StretchRelease stretch_release(double mu) {
  Material mat = sweater();
  mat.friction_coefficient = mu;
  Effects fx = Effects::all();
  fx.set("gravity", false);
  Model m = make_model(5, 5, mat, fx);
  const std::vector<int> bottom = course_heads(m, 0), top = course_heads(m, 4);
  std::vector<int> clamp = bottom;
  clamp.insert(clamp.end(), top.begin(), top.end());
  m.layout.prescribe_nodes(clamp);
  Simulator sim(m, options_for(m, 1e-3));
  sim.layout_changed();
  const StepStats r0 = relax(sim);
  EXPECT_TRUE(r0.converged) << "mu " << mu << ": relaxation residual " << r0.residual;
  // Unloading steps need 45–125 Newton iterations (more than the default 50);
  // the cap is raised so that the friction figures are not confounded with that.
  sim.options().newton.max_iterations = 1000;
  const Eigen::VectorXd c0 = sim.config;
  std::vector<double> a0;
  for (const auto& p : m.friction->params()) a0.push_back(p.anchor);
  double yb = 0, yt = 0;
  for (int k : bottom) yb += c0[x_index(k) + 1];
  for (int k : top) yt += c0[x_index(k) + 1];
  const double height = yt / top.size() - yb / bottom.size();
  StretchRelease out;
  const int n = 4;
  for (int k = 0; k < 2 * n; ++k) {
    const double dy = (k < n ? 1 : -1) * 0.4 * height / n;
    for (int node : top) sim.config[x_index(node) + 1] += dy;
    const StepStats st = sim.solve_static();
    out.anchors_moved += st.anchors_moved;
    out.converged = out.converged && st.converged;
    EXPECT_TRUE(st.converged) << "mu " << mu << " load step " << k << ": residual " << st.residual;
    std::printf("[friction mu=%.1f] load step %d (top %+.0f %%): converged %d newton %d residual "
                "%.2e anchors moved %d\n",
                mu, k, 100 * (k < n ? k + 1 : 2 * n - k - 1) * 0.4 / n, st.converged ? 1 : 0,
                st.newton_iterations, st.residual, st.anchors_moved);
  }
  const auto& ps = m.friction->params();
  for (size_t i = 0; i < ps.size(); ++i)
    out.max_anchor_change = std::max(out.max_anchor_change, std::abs(ps[i].anchor - a0[i]));
  for (int k = 0; k < num_nodes(m); ++k)
    for (int slot = 0; slot < 2; ++slot) {
      const int i = arc_index(k, slot);
      if (m.layout.kind(i) == DofKind::Free)
        out.max_arc_change = std::max(out.max_arc_change, std::abs(sim.config[i] - c0[i]));
    }
  std::printf("[friction mu=%.1f] anchors moved %d, max anchor change %.4e m, max final arc "
              "change %.4e m (loop width %.1e m)\n",
              mu, out.anchors_moved, out.max_anchor_change, out.max_arc_change,
              m.swatch.spec.loop_width_m);
  std::fflush(stdout);
  return out;
}

TEST(Simulator, FrictionHoldsArcCoordinatesOnlyWhenLarge) {
  const StretchRelease high = stretch_release(5.0);
  const StretchRelease low = stretch_release(0.3);
  EXPECT_GT(low.anchors_moved, 0);
  // μ = 5 slides far less than μ = 0.3: measured 9.5e-5 m against 5.3e-4 m
  // (a 5.5× reduction, not the 17× of the μ ratio, because the normal force
  // estimate is small where yarn tension is low at the first load step).
  // Asserted: under a quarter of the μ = 0.3 slide, and under 5 % of a loop width.
  EXPECT_LT(high.max_anchor_change, 0.25 * low.max_anchor_change);
  EXPECT_LT(high.max_anchor_change, 0.05 * 3e-3);
  EXPECT_LT(high.max_arc_change, 0.25 * low.max_arc_change);
  EXPECT_LT(high.max_arc_change, 0.05 * 3e-3);
}

// ---------------------------------------------------------------------------
// Rayleigh damping D = αM + βK acts on rates of deformation: a swatch that
// translates rigidly together with its clamp must keep translating rigidly
// (α = 0, so only the stiffness-proportional part is active; K annihilates
// translations). Garter 5×5, bind-off row prescribed, relaxed statically,
// then every position entry (clamp and free) given v_y = 0.1 m/s; 10 steps
// of 1 ms. With β = 0 the motion is rigid to round-off; with the preset
// β = 0.01 s it must be too.

struct RigidRun {
  double deviation = 0;     // m, max |x − x0 − v t| over all nodes
  double elastic_gain = 0;  // J
};

RigidRun rigid_translation(double beta) {
  Material mat = sweater();
  mat.rayleigh_alpha_per_s = 0;
  mat.rayleigh_beta_s = beta;
  Effects fx = Effects::all();
  fx.set("gravity", false);
  fx.set("friction", false);
  Model m = make_model(5, 5, mat, fx);
  m.layout.prescribe_nodes(course_heads(m, 4));
  Simulator sim(m, options_for(m, 1e-3));
  sim.layout_changed();
  const StepStats r0 = relax(sim);
  EXPECT_TRUE(r0.converged);
  const Eigen::VectorXd c0 = sim.config;
  const double e0 = sim.energy().elastic;
  const double v = 0.1;
  for (int k = 0; k < num_nodes(m); ++k) sim.velocity[x_index(k) + 1] = v;
  for (int i = 0; i < 10; ++i) {
    try {
      sim.step();
    } catch (const NumericalError& err) {
      ADD_FAILURE() << err.what();
      break;
    }
  }
  RigidRun r;
  for (int k = 0; k < num_nodes(m); ++k)
    for (int d = 0; d < 3; ++d)
      r.deviation = std::max(r.deviation, std::abs(sim.config[x_index(k) + d] - c0[x_index(k) + d] -
                                                   (d == 1 ? v * sim.time : 0.0)));
  r.elastic_gain = sim.energy().elastic - e0;
  std::printf("[rigid clamp motion] beta %.3f s: max deviation from rigid motion %.3e m, "
              "elastic energy gain %.3e J (of %.3e J)\n",
              beta, r.deviation, r.elastic_gain, e0);
  std::fflush(stdout);
  return r;
}

TEST(Simulator, StiffnessDampingDoesNotResistRigidClampMotion) {
  const RigidRun undamped = rigid_translation(0.0);
  EXPECT_LT(undamped.deviation, 1e-12);
  const RigidRun damped = rigid_translation(0.01);
  EXPECT_LT(damped.deviation, 1e-9)
      << "stiffness-proportional damping acts on the free DoFs' absolute velocity, "
         "not on the deformation rate, next to a moving clamp";
  EXPECT_LT(std::abs(damped.elastic_gain), 1e-9);
}

}  // namespace
}  // namespace knitcal
