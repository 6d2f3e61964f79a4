// Hard cases stay stable (MODEL.md §4–5): the implicit solver, on small
// garter swatches with the sweater preset, must neither produce NaN/Inf nor
// fail a step (Simulator::step throws NumericalError only when even the
// smallest halving fails; a throw is a failure here), and in unforced damped
// dynamics (no gravity, no prescribed motion) the total energy
// EnergyBreakdown::total() = elastic + gravitational + kinetic must not
// increase from one step to the next by more than round-off:
//   E_{k+1} − E_k ≤ kEnergyTolerance · |E_k|,  kEnergyTolerance = 1e-9.
// Each case prints steps, retries, the largest Newton iteration count and
// the largest energy increase seen, so that the log records the margins.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "sim/configuration.hpp"
#include "sim/energies/bending.hpp"
#include "sim/errors.hpp"
#include "sim/model.hpp"
#include "sim/presets.hpp"
#include "sim/scenes.hpp"
#include "sim/simulator.hpp"
#include "sim/swatch.hpp"

namespace knitcal {
namespace {

constexpr double kEnergyTolerance = 1e-9;  // relative to |E_k|

Model make_model(int courses, int wales, const Material& material, const Effects& effects,
                 const std::string& pattern = "garter") {
  return build_model(build_swatch(preset_swatch("sweater", pattern, courses, wales)), material,
                     effects);
}

Material sweater() { return preset("sweater").material; }

Effects unforced_effects() {
  Effects fx = Effects::all();
  fx.set("gravity", false);
  return fx;
}

// Head nodes of every loop of `course` (course 0: cast-on; courses−1: bind-off).
std::vector<int> course_heads(const Model& m, int course) {
  return course_nodes(m.topology(), course);
}

// Head nodes of every loop of column `wale`.
std::vector<int> wale_heads(const Model& m, int wale) {
  std::vector<int> out;
  for (const Loop& l : m.topology().loops)
    if (l.wale == wale)
      for (int k : l.head) out.push_back(k);
  return out;
}

SimulatorOptions options_for(const Model& m, double h) {
  SimulatorOptions o;
  o.newton.force_scale = characteristic_force(m);
  o.time_step = h;
  return o;
}

bool energy_finite(const EnergyBreakdown& e) {
  if (!std::isfinite(e.elastic) || !std::isfinite(e.gravity) || !std::isfinite(e.kinetic) ||
      !std::isfinite(e.friction))
    return false;
  for (const auto& [name, v] : e.terms)
    if (!std::isfinite(v)) return false;
  return true;
}

double term_energy(const EnergyBreakdown& e, const std::string& name) {
  for (const auto& [n, v] : e.terms)
    if (n == name) return v;
  return 0;
}

// The largest turning angle between consecutive segments over every pass.
double max_turning_angle(const Model& m, const Eigen::VectorXd& config) {
  double out = 0;
  for (const YarnPass& pass : m.topology().passes)
    for (size_t i = 1; i + 1 < pass.visits.size(); ++i) {
      const Vec3 a = node_position(config, pass.visits[i - 1].node);
      const Vec3 b = node_position(config, pass.visits[i].node);
      const Vec3 c = node_position(config, pass.visits[i + 1].node);
      out = std::max(out, energies::turning_angle(b - a, c - b));
    }
  return out;
}

// The smallest material length of any segment (must stay > 0).
double min_material_length(const Model& m, const Eigen::VectorXd& config) {
  double out = std::numeric_limits<double>::infinity();
  for (const Segment& s : m.topology().segments)
    out = std::min(out, arc_coordinate(config, s.b.node, s.b.slot) -
                            arc_coordinate(config, s.a.node, s.a.slot));
  return out;
}

struct CaseReport {
  int steps = 0;
  int retries = 0;
  int max_newton = 0;
  int anchors_moved = 0;
  double max_increase = -std::numeric_limits<double>::infinity();  // J, max E_{k+1} − E_k
  double max_rel_increase = -std::numeric_limits<double>::infinity();
  double max_increase_with_friction = -std::numeric_limits<double>::infinity();
  double e_start = 0, e_end = 0;
  double max_loop_contact = 0;
  double max_angle = 0;
  double min_material = std::numeric_limits<double>::infinity();
  double max_slide = 0;  // m, largest change of a free arc coordinate from the start
  bool ok = true;  // every step converged, everything finite
};

void print_report(const std::string& name, const CaseReport& r) {
  std::printf(
      "[%s] steps %d retries %d max_newton %d anchors_moved %d  E %.6e -> %.6e  "
      "max dE %.3e J (rel %.3e; with friction energy %.3e J)  max loop_contact %.3e J  "
      "max turning angle %.3f rad  min material length %.3e m  max slide %.3e m%s\n",
      name.c_str(), r.steps, r.retries, r.max_newton, r.anchors_moved, r.e_start, r.e_end,
      r.max_increase, r.max_rel_increase, r.max_increase_with_friction, r.max_loop_contact,
      r.max_angle, r.min_material, r.max_slide, r.ok ? "" : "  FAILED");
  std::fflush(stdout);
}

// Runs `steps` dynamic steps. With `monotone`, asserts the energy never
// increases by more than kEnergyTolerance relative. `before_step` may change
// the prescribed velocity (clamp motion) before each step.
CaseReport run_dynamics(Simulator& sim, int steps, bool monotone, const std::string& name,
                        const std::function<void(Simulator&, int)>& before_step = {}) {
  CaseReport r;
  EnergyBreakdown e = sim.energy();
  EXPECT_TRUE(energy_finite(e)) << name << ": energy not finite at the start";
  r.e_start = e.total();
  double prev = e.total(), prev_f = e.total() + e.friction;
  r.max_angle = max_turning_angle(sim.model(), sim.config);
  r.min_material = min_material_length(sim.model(), sim.config);
  const Eigen::VectorXd start = sim.config;
  const DofLayout& layout = sim.model().layout;
  for (int i = 0; i < steps; ++i) {
    if (before_step) before_step(sim, i);
    StepStats st;
    try {
      st = sim.step();
    } catch (const NumericalError& err) {
      ADD_FAILURE() << name << ": step " << i << " threw NumericalError: " << err.what();
      r.ok = false;
      break;
    }
    ++r.steps;
    r.retries += st.retries;
    r.max_newton = std::max(r.max_newton, st.newton_iterations);
    r.anchors_moved += st.anchors_moved;
    EXPECT_TRUE(st.converged) << name << ": step " << i;
    const bool finite = sim.config.allFinite() && sim.velocity.allFinite();
    e = sim.energy();
    if (!finite || !energy_finite(e)) {
      ADD_FAILURE() << name << ": non-finite state after step " << i;
      r.ok = false;
      break;
    }
    const double now = e.total(), now_f = e.total() + e.friction;
    r.max_increase = std::max(r.max_increase, now - prev);
    r.max_rel_increase = std::max(r.max_rel_increase, (now - prev) / std::abs(prev));
    r.max_increase_with_friction = std::max(r.max_increase_with_friction, now_f - prev_f);
    if (monotone) {
      EXPECT_LE(now - prev, kEnergyTolerance * std::abs(prev))
          << name << ": total energy increased at step " << i << " (t = " << sim.time
          << " s): " << prev << " -> " << now << " J (elastic " << e.elastic << ", kinetic "
          << e.kinetic << ", friction " << e.friction << ")";
    }
    prev = now;
    prev_f = now_f;
    r.max_loop_contact = std::max(r.max_loop_contact, term_energy(e, "loop_contact"));
    r.max_angle = std::max(r.max_angle, max_turning_angle(sim.model(), sim.config));
    r.min_material = std::min(r.min_material, min_material_length(sim.model(), sim.config));
    for (int k = 0; k < layout.full_size(); ++k)
      if (k % kNodeStride >= 3 && layout.kind(k) == DofKind::Free)
        r.max_slide = std::max(r.max_slide, std::abs(sim.config[k] - start[k]));
  }
  r.e_end = prev;
  EXPECT_GT(r.min_material, 0) << name << ": a segment's material length became ≤ 0";
  print_report(name, r);
  return r;
}

// Unforced damped dynamics from the (non-equilibrium) layout, no gravity, no
// prescribed DoFs; the layout's elastic energy drives the motion.
void unforced_case(const std::string& name, const Material& material, double h, int steps,
                   int n = 5, Effects fx = unforced_effects()) {
  Model m = make_model(n, n, material, fx);
  Simulator sim(m, options_for(m, h));
  const CaseReport r = run_dynamics(sim, steps, true, name);
  EXPECT_EQ(r.steps, steps) << name;
  EXPECT_GT(r.e_start, 0) << name << ": the layout should hold elastic energy";
  EXPECT_LT(r.e_end, r.e_start) << name << ": damped dynamics should lose energy";
}

// ---------------------------------------------------------------------------
// Time step extremes.

TEST(Stability, TimeStepTenthOfAMillisecond) {
  unforced_case("h=0.1ms", sweater(), 1e-4, 30);
}

TEST(Stability, TimeStepTwentyMilliseconds) {
  unforced_case("h=20ms", sweater(), 20e-3, 20);
}

// ---------------------------------------------------------------------------
// Yarn Young's modulus extremes (k_s = Y π R²).

TEST(Stability, SoftYarnYoungsModulus1e5) {
  Material mat = sweater();
  mat.youngs_modulus_Pa = 1e5;
  unforced_case("Y=1e5", mat, 1e-3, 30);
}

TEST(Stability, StiffYarnYoungsModulus1e10) {
  Material mat = sweater();
  mat.youngs_modulus_Pa = 1e10;
  unforced_case("Y=1e10", mat, 1e-3, 30);
}

// ---------------------------------------------------------------------------
// Bending and wrapping stiffness at 1e-3× and 1e3× the preset.

TEST(Stability, BendingStiffnessTimesOneThousandth) {
  Material mat = sweater();
  mat.bending_stiffness_N_m2 *= 1e-3;
  unforced_case("k_b*1e-3", mat, 1e-3, 30);
}

TEST(Stability, BendingStiffnessTimesOneThousand) {
  Material mat = sweater();
  mat.bending_stiffness_N_m2 *= 1e3;
  unforced_case("k_b*1e3", mat, 1e-3, 30);
}

TEST(Stability, WrappingStiffnessTimesOneThousandth) {
  Material mat = sweater();
  mat.wrapping_stiffness_N *= 1e-3;
  unforced_case("k_w*1e-3", mat, 1e-3, 30);
}

TEST(Stability, WrappingStiffnessTimesOneThousand) {
  Material mat = sweater();
  mat.wrapping_stiffness_N *= 1e3;
  unforced_case("k_w*1e3", mat, 1e-3, 30);
}

// ---------------------------------------------------------------------------
// Forced cases: clamps moved with a prescribed velocity.
//
// Note (finding, see the simulator test StiffnessDampingDoesNotResistRigid-
// ClampMotion): the stiffness-proportional Rayleigh damping βK is assembled
// over the free DoFs only, so next to a moving clamp it damps the free
// nodes' absolute velocity instead of the deformation rate. With the preset
// β = 0.01 s this drags the yarn next to the clamp and collapses a segment's
// material length within ~10–15 ms of a 0.2 m/s pull. Each forced dynamic
// case therefore runs twice: with the preset (the case as asked) and with
// β = 0 (α = 10 /s kept), which isolates the rest of the solver from that
// defect. Both must pass.

enum class Pull { Course, Wale };

// Clamps: Course — the heads of the first and last wale columns, the right
// one moved in +x; Wale — the cast-on and bind-off heads, the top moved in +y.
// `stretch` is the imposed change of the clamp distance over `steps` × h.
CaseReport pull_case(const std::string& name, const Material& material, const Effects& fx,
                     Pull pull, double stretch, int steps, double h) {
  Model m = make_model(5, 5, material, fx);
  std::vector<int> fixed, moving;
  if (pull == Pull::Course) {
    fixed = wale_heads(m, 0);
    moving = wale_heads(m, 4);
  } else {
    fixed = course_heads(m, 0);
    moving = course_heads(m, 4);
  }
  std::vector<int> clamp = fixed;
  clamp.insert(clamp.end(), moving.begin(), moving.end());
  m.layout.prescribe_nodes(clamp);
  Simulator sim(m, options_for(m, h));
  sim.layout_changed();
  const int axis = pull == Pull::Course ? 0 : 1;
  const double length = 4 * (pull == Pull::Course ? m.swatch.spec.loop_width_m
                                                  : m.swatch.spec.loop_height_m);
  for (int node : moving) sim.velocity[x_index(node) + axis] = stretch * length / (steps * h);
  const CaseReport r = run_dynamics(sim, steps, false, name);
  EXPECT_EQ(r.steps, steps) << name;
  return r;
}

Material without_stiffness_damping(Material m) {
  m.rayleigh_beta_s = 0;
  return m;
}

// Friction coefficient extremes: unforced (energy check) and a course pull
// by +50 % of the width in 30 ms, which makes the yarn slide.
void friction_case(const std::string& name, double mu) {
  Material mat = sweater();
  mat.friction_coefficient = mu;
  unforced_case(name + " unforced", mat, 1e-3, 30);
  for (const bool preset_beta : {true, false}) {
    const std::string label = name + (preset_beta ? " pull" : " pull beta=0");
    const CaseReport r = pull_case(label, preset_beta ? mat : without_stiffness_damping(mat),
                                   unforced_effects(), Pull::Course, 0.5, 30, 1e-3);
    if (mu == 0) {
      EXPECT_GT(r.anchors_moved, 0) << label << ": with μ = 0 every slide moves anchors";
    }
  }
}

TEST(Stability, FrictionCoefficientZero) { friction_case("mu=0", 0.0); }

TEST(Stability, FrictionCoefficientFive) { friction_case("mu=5", 5.0); }

// ---------------------------------------------------------------------------
// 100 % imposed stretch: cast-on and bind-off heads clamped, the top clamp
// moved up until the clamp-to-clamp height has doubled.

double clamp_height(const Eigen::VectorXd& config, const std::vector<int>& bottom,
                    const std::vector<int>& top) {
  double yb = 0, yt = 0;
  for (int k : bottom) yb += config[x_index(k) + 1];
  for (int k : top) yt += config[x_index(k) + 1];
  return yt / top.size() - yb / bottom.size();
}

// Quasi-static: relaxed first (static relaxation from the layout needs ~170
// Newton iterations, more than the default 50, so the relaxation alone runs
// with a cap of 1000), then 10 load steps of +10 % with the default options.
// (Observed: from 1.7× on, the head segments H2→H3 squeezed between the legs
// of the loop above collapse — material length ~1e-7 m — since loop contact's
// ½k_c(d − L)²/d is bounded by ½k_c·d at L = 0 and cannot hold L away from 0
// against the stretch; Newton then stalls at residuals of 60–330.)
TEST(Stability, HundredPercentStretchQuasiStatic) {
  Model m = make_model(5, 5, sweater(), unforced_effects());
  const std::vector<int> bottom = course_heads(m, 0), top = course_heads(m, 4);
  std::vector<int> clamp = bottom;
  clamp.insert(clamp.end(), top.begin(), top.end());
  m.layout.prescribe_nodes(clamp);
  Simulator sim(m, options_for(m, 1e-3));
  sim.layout_changed();
  sim.options().newton.max_iterations = 1000;
  const StepStats r0 = sim.solve_static();
  sim.options().newton.max_iterations = SimulatorOptions().newton.max_iterations;
  std::printf("[stretch static] relaxation: converged %d newton %d residual %.2e\n",
              r0.converged ? 1 : 0, r0.newton_iterations, r0.residual);
  ASSERT_TRUE(r0.converged);
  const double h0 = clamp_height(sim.config, bottom, top);
  const int load_steps = 10;
  int max_newton = 0, anchors = 0, failures = 0;
  double max_lc = 0;
  for (int k = 1; k <= load_steps; ++k) {
    for (int node : top) sim.config[x_index(node) + 1] += h0 / load_steps;
    const StepStats st = sim.solve_static();
    max_newton = std::max(max_newton, st.newton_iterations);
    anchors += st.anchors_moved;
    const EnergyBreakdown e = sim.energy();
    max_lc = std::max(max_lc, term_energy(e, "loop_contact"));
    std::printf("[stretch static] load %d height %.2f x  converged %d newton %d residual %.2e "
                "anchors %d  elastic %.4e J  stretch %.4e J  loop_contact %.3e J  min material "
                "length %.3e m\n",
                k, clamp_height(sim.config, bottom, top) / h0, st.converged ? 1 : 0,
                st.newton_iterations, st.residual, st.anchors_moved, e.elastic,
                term_energy(e, "stretch"), term_energy(e, "loop_contact"),
                min_material_length(m, sim.config));
    EXPECT_TRUE(st.converged) << "load step " << k << " residual " << st.residual;
    if (!st.converged) ++failures;
    EXPECT_TRUE(sim.config.allFinite()) << "load step " << k;
    EXPECT_TRUE(energy_finite(e)) << "load step " << k;
    if (!sim.config.allFinite()) break;
  }
  EXPECT_NEAR(clamp_height(sim.config, bottom, top), 2 * h0, 1e-12);
  EXPECT_GT(min_material_length(m, sim.config), 0);
  std::printf("[stretch static] load steps %d failures %d max_newton %d anchors %d max "
              "loop_contact %.3e J\n",
              load_steps, failures, max_newton, anchors, max_lc);
}

// Dynamic: the top clamp moves at constant velocity, doubling the clamp
// distance (12 mm → 24 mm) in 40 steps of 1 ms.
TEST(Stability, HundredPercentStretchDynamic) {
  pull_case("stretch dynamic", sweater(), unforced_effects(), Pull::Wale, 1.0, 40, 1e-3);
}

TEST(Stability, HundredPercentStretchDynamicWithoutStiffnessDamping) {
  pull_case("stretch dynamic beta=0", without_stiffness_damping(sweater()), unforced_effects(),
            Pull::Wale, 1.0, 40, 1e-3);
}

// ---------------------------------------------------------------------------
// Bending past jamming: the swatch folded by 170° about a horizontal line
// across the legs of the middle course, so that turning angles at the crease
// far exceed θ_j = π/2; then released (unforced damped dynamics).

TEST(Stability, FoldedPastJamming) {
  Model m = make_model(5, 5, sweater(), unforced_effects());
  const double H = m.swatch.spec.loop_height_m;
  const double y_c = 2.5 * H;  // between the head rows, across course 2's legs
  const double phi = 170.0 * M_PI / 180.0;
  // The swatch (and so the rest lengths, wrapping signs) keeps its layout;
  // only the simulator's configuration is folded.
  Simulator sim(m, options_for(m, 1e-3));
  Eigen::VectorXd& c = sim.config;
  for (int node = 0; node < static_cast<int>(m.topology().nodes.size()); ++node) {
    const double y = c[x_index(node) + 1] - y_c, z = c[x_index(node) + 2];
    if (y <= 0) continue;
    c[x_index(node) + 1] = y_c + std::cos(phi) * y - std::sin(phi) * z;
    c[x_index(node) + 2] = std::sin(phi) * y + std::cos(phi) * z;
  }
  const double angle0 = max_turning_angle(m, c);
  std::printf("[folded] initial max turning angle %.3f rad (θ_j = %.3f)\n", angle0,
              m.material.jamming_angle_rad);
  ASSERT_GT(angle0, m.material.jamming_angle_rad + 0.5);
  const CaseReport r = run_dynamics(sim, 30, true, "folded 170deg");
  EXPECT_EQ(r.steps, 30);
}

// ---------------------------------------------------------------------------
// Nodes sliding into loop contact: friction off, the right column pulled in
// the course direction by +60 % of the width in 30 ms; the yarn slides and
// loop contact must engage (its energy > 0 at some step).

void loop_contact_case(const std::string& name, const Material& mat) {
  Effects fx = unforced_effects();
  fx.set("friction", false);
  const CaseReport r = pull_case(name, mat, fx, Pull::Course, 0.6, 30, 1e-3);
  EXPECT_GT(r.max_loop_contact, 0) << name << ": loop contact never engaged";
  EXPECT_GT(r.max_slide, 0) << name << ": no arc coordinate slid";
}

TEST(Stability, SlidingIntoLoopContact) { loop_contact_case("loop contact pull", sweater()); }

TEST(Stability, SlidingIntoLoopContactWithoutStiffnessDamping) {
  loop_contact_case("loop contact pull beta=0", without_stiffness_damping(sweater()));
}

// ---------------------------------------------------------------------------
// A straight yarn: the bind-off heads of each loop placed exactly on the line
// between that loop's L_t and R_t (same y and z, so the cross products are
// exactly zero): turning angle exactly 0 at those nodes. Gradients and
// Hessians must be finite there, and dynamics from it stable.

TEST(Stability, StraightYarn) {
  Model m = make_model(5, 5, sweater(), unforced_effects());
  Simulator sim(m, options_for(m, 1e-3));
  Eigen::VectorXd& c = sim.config;
  const Topology& t = m.topology();
  int straight_nodes = 0;
  for (const Loop& top : t.loops) {
    if (top.course != t.courses - 1) continue;
    const Loop& below = t.loops[t.loop_index(top.course - 1, top.wale)];
    const Vec3 a = node_position(c, below.head[1]);  // L_t
    const Vec3 b = node_position(c, below.head[2]);  // R_t
    ASSERT_EQ(a.y(), b.y());
    ASSERT_EQ(a.z(), b.z());
    for (int k = 0; k < 4; ++k) {
      c[x_index(top.head[k])] = a.x() + (k + 1) * (b.x() - a.x()) / 5;
      c[x_index(top.head[k]) + 1] = a.y();
      c[x_index(top.head[k]) + 2] = a.z();
      ++straight_nodes;
    }
  }
  // Count exactly zero turning angles.
  int zero_angles = 0;
  for (const YarnPass& pass : t.passes)
    for (size_t i = 1; i + 1 < pass.visits.size(); ++i) {
      const Vec3 pa = node_position(c, pass.visits[i - 1].node);
      const Vec3 pb = node_position(c, pass.visits[i].node);
      const Vec3 pc = node_position(c, pass.visits[i + 1].node);
      if (energies::turning_angle(pb - pa, pc - pb) == 0.0) ++zero_angles;
    }
  std::printf("[straight yarn] %d nodes placed on lines, %d exactly zero turning angles\n",
              straight_nodes, zero_angles);
  ASSERT_GE(zero_angles, 4 * (t.wales));

  Eigen::VectorXd g;
  sim.assembler().assemble(sim.config, Need::Hessian, &g, false);
  EXPECT_TRUE(g.allFinite());
  const auto& H = sim.assembler().hessian();
  bool hfinite = true;
  for (int k = 0; k < H.nonZeros(); ++k) hfinite = hfinite && std::isfinite(H.valuePtr()[k]);
  EXPECT_TRUE(hfinite);
  const CaseReport r = run_dynamics(sim, 30, true, "straight yarn");
  EXPECT_EQ(r.steps, 30);
}

}  // namespace
}  // namespace knitcal
