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
#include "sim/simulator.hpp"
#include "sim/swatch.hpp"

namespace knitcal {
namespace {

constexpr double kEnergyTolerance = 1e-9;  // relative to |E_k|

Model make_model(int courses, int wales, const Material& material, const Effects& effects,
                 const std::string& pattern = "garter") {
  const Preset p = preset("sweater");
  SwatchSpec s;
  s.pattern = parse_pattern(pattern);
  s.courses = courses;
  s.wales = wales;
  s.loop_width_m = p.loop_width_m;
  s.loop_height_m = p.loop_height_m;
  s.yarn_radius_m = p.yarn_radius_m;
  return build_model(build_swatch(s), material, effects);
}

Material sweater() { return preset("sweater").material; }

Effects unforced_effects() {
  Effects fx = Effects::all();
  fx.set("gravity", false);
  return fx;
}

// Head nodes of every loop of `course` (course 0: cast-on; courses−1: bind-off).
std::vector<int> course_heads(const Model& m, int course) {
  std::vector<int> out;
  for (const Loop& l : m.topology().loops)
    if (l.course == course)
      for (int k : l.head) out.push_back(k);
  return out;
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
  bool ok = true;  // every step converged, everything finite
};

void print_report(const std::string& name, const CaseReport& r) {
  std::printf(
      "[%s] steps %d retries %d max_newton %d anchors_moved %d  E %.6e -> %.6e  "
      "max dE %.3e J (rel %.3e; with friction energy %.3e J)  max loop_contact %.3e J  "
      "max turning angle %.3f rad  min material length %.3e m%s\n",
      name.c_str(), r.steps, r.retries, r.max_newton, r.anchors_moved, r.e_start, r.e_end,
      r.max_increase, r.max_rel_increase, r.max_increase_with_friction, r.max_loop_contact,
      r.max_angle, r.min_material, r.ok ? "" : "  FAILED");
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
// Friction coefficient extremes: unforced (energy check) and under a pull
// that makes the yarn slide.

void friction_case(const std::string& name, double mu) {
  Material mat = sweater();
  mat.friction_coefficient = mu;
  unforced_case(name + " unforced", mat, 1e-3, 30);

  // Course-direction pull: left column clamped, right column moved by +50 %
  // of the swatch width over 30 ms of prescribed motion.
  Model m = make_model(5, 5, mat, unforced_effects());
  const std::vector<int> left = wale_heads(m, 0), right = wale_heads(m, 4);
  std::vector<int> clamp = left;
  clamp.insert(clamp.end(), right.begin(), right.end());
  m.layout.prescribe_nodes(clamp);
  Simulator sim(m, options_for(m, 1e-3));
  sim.layout_changed();
  const double width = 4 * m.swatch.spec.loop_width_m;
  for (int node : right) sim.velocity[x_index(node)] = 0.5 * width / 30e-3;
  const CaseReport r = run_dynamics(sim, 30, false, name + " pull");
  EXPECT_EQ(r.steps, 30) << name;
  if (mu == 0) {
    EXPECT_GT(r.anchors_moved, 0) << name << ": with μ = 0 every slide moves anchors";
  }
}

TEST(Stability, FrictionCoefficientZero) { friction_case("mu=0", 0.0); }

TEST(Stability, FrictionCoefficientFive) { friction_case("mu=5", 5.0); }

// ---------------------------------------------------------------------------
// 100 % imposed stretch: cast-on and bind-off heads clamped, the top clamp
// moved up until the clamp-to-clamp height has doubled.

double clamp_height(const Model& m, const Eigen::VectorXd& config, const std::vector<int>& bottom,
                    const std::vector<int>& top) {
  double yb = 0, yt = 0;
  for (int k : bottom) yb += config[x_index(k) + 1];
  for (int k : top) yt += config[x_index(k) + 1];
  (void)m;
  return yt / top.size() - yb / bottom.size();
}

TEST(Stability, HundredPercentStretchQuasiStatic) {
  Model m = make_model(5, 5, sweater(), unforced_effects());
  const std::vector<int> bottom = course_heads(m, 0), top = course_heads(m, 4);
  std::vector<int> clamp = bottom;
  clamp.insert(clamp.end(), top.begin(), top.end());
  m.layout.prescribe_nodes(clamp);
  SimulatorOptions o = options_for(m, 1e-3);
  Simulator sim(m, o);
  sim.layout_changed();
  const double h0 = clamp_height(m, sim.config, bottom, top);
  const int load_steps = 10;
  int max_newton = 0, anchors = 0, failures = 0;
  double max_le = 0;
  for (int k = 1; k <= load_steps; ++k) {
    for (int node : top) sim.config[x_index(node) + 1] += h0 / load_steps;
    const StepStats st = sim.solve_static();
    max_newton = std::max(max_newton, st.newton_iterations);
    anchors += st.anchors_moved;
    const EnergyBreakdown e = sim.energy();
    max_le = std::max(max_le, term_energy(e, "loop_contact"));
    std::printf("[stretch static] load %d height %.3f x  converged %d newton %d residual %.2e "
                "anchors %d  elastic %.4e J  stretch %.4e J  max angle %.3f\n",
                k, clamp_height(m, sim.config, bottom, top) / h0, st.converged ? 1 : 0,
                st.newton_iterations, st.residual, st.anchors_moved, e.elastic,
                term_energy(e, "stretch"), max_turning_angle(m, sim.config));
    EXPECT_TRUE(st.converged) << "load step " << k << " residual " << st.residual;
    if (!st.converged) ++failures;
    EXPECT_TRUE(sim.config.allFinite()) << "load step " << k;
    EXPECT_TRUE(energy_finite(e)) << "load step " << k;
    if (!sim.config.allFinite()) break;
  }
  EXPECT_NEAR(clamp_height(m, sim.config, bottom, top), 2 * h0, 1e-12);
  EXPECT_GT(min_material_length(m, sim.config), 0);
  std::printf("[stretch static] load steps %d failures %d max_newton %d anchors %d max "
              "loop_contact %.3e\n",
              load_steps, failures, max_newton, anchors, max_le);
}

TEST(Stability, HundredPercentStretchDynamic) {
  Model m = make_model(5, 5, sweater(), unforced_effects());
  const std::vector<int> bottom = course_heads(m, 0), top = course_heads(m, 4);
  std::vector<int> clamp = bottom;
  clamp.insert(clamp.end(), top.begin(), top.end());
  m.layout.prescribe_nodes(clamp);
  Simulator sim(m, options_for(m, 1e-3));
  sim.layout_changed();
  const double h0 = clamp_height(m, sim.config, bottom, top);
  const int steps = 40;
  for (int node : top) sim.velocity[x_index(node) + 1] = h0 / (steps * 1e-3);
  const CaseReport r = run_dynamics(sim, steps, false, "stretch dynamic");
  EXPECT_EQ(r.steps, steps);
  if (r.steps == steps) {
    EXPECT_NEAR(clamp_height(m, sim.config, bottom, top), 2 * h0, 1e-9);
  }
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
// the course direction; the yarn slides and loop contact must engage.

TEST(Stability, SlidingIntoLoopContact) {
  Effects fx = unforced_effects();
  fx.set("friction", false);
  Model m = make_model(5, 5, sweater(), fx);
  const std::vector<int> left = wale_heads(m, 0), right = wale_heads(m, 4);
  std::vector<int> clamp = left;
  clamp.insert(clamp.end(), right.begin(), right.end());
  m.layout.prescribe_nodes(clamp);
  Simulator sim(m, options_for(m, 1e-3));
  sim.layout_changed();
  const Eigen::VectorXd arc0 = sim.config;
  const double width = 4 * m.swatch.spec.loop_width_m;
  for (int node : right) sim.velocity[x_index(node)] = 0.6 * width / 30e-3;
  const CaseReport r = run_dynamics(sim, 30, false, "loop contact pull");
  EXPECT_EQ(r.steps, 30);
  EXPECT_GT(r.max_loop_contact, 0) << "loop contact never engaged";
  double max_slide = 0;
  for (int node = 0; node < static_cast<int>(m.topology().nodes.size()); ++node)
    for (int slot = 0; slot < 2; ++slot)
      if (m.layout.kind(arc_index(node, slot)) == DofKind::Free)
        max_slide = std::max(max_slide, std::abs(sim.config[arc_index(node, slot)] -
                                                 arc0[arc_index(node, slot)]));
  std::printf("[loop contact pull] max arc-coordinate slide %.3e m\n", max_slide);
  EXPECT_GT(max_slide, 0);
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

// A straight yarn reached by stretching: the bottom and top clamps pulled
// apart in the course direction... (covered by the stretch cases above); here
// the whole yarn of one course is straightened statically by pulling the
// swatch's left and right columns apart to 1.6× the width.
TEST(Stability, StraightenedByCourseStretch) {
  Model m = make_model(4, 4, sweater(), unforced_effects());
  const std::vector<int> left = wale_heads(m, 0), right = wale_heads(m, 3);
  std::vector<int> clamp = left;
  clamp.insert(clamp.end(), right.begin(), right.end());
  m.layout.prescribe_nodes(clamp);
  Simulator sim(m, options_for(m, 1e-3));
  sim.layout_changed();
  const double width = 3 * m.swatch.spec.loop_width_m;
  const int load_steps = 6;
  double min_angle_sum = std::numeric_limits<double>::infinity();
  for (int k = 1; k <= load_steps; ++k) {
    for (int node : right) sim.config[x_index(node)] += 0.6 * width / load_steps;
    const StepStats st = sim.solve_static();
    const EnergyBreakdown e = sim.energy();
    double sum = 0;
    int count = 0;
    for (const YarnPass& pass : m.topology().passes)
      for (size_t i = 1; i + 1 < pass.visits.size(); ++i) {
        const Vec3 a = node_position(sim.config, pass.visits[i - 1].node);
        const Vec3 b = node_position(sim.config, pass.visits[i].node);
        const Vec3 cc = node_position(sim.config, pass.visits[i + 1].node);
        sum += energies::turning_angle(b - a, cc - b);
        ++count;
      }
    min_angle_sum = std::min(min_angle_sum, sum / count);
    std::printf("[course stretch] load %d converged %d newton %d residual %.2e anchors %d "
                "mean turning angle %.3f rad elastic %.4e J\n",
                k, st.converged ? 1 : 0, st.newton_iterations, st.residual, st.anchors_moved,
                sum / count, e.elastic);
    EXPECT_TRUE(st.converged) << "load step " << k;
    EXPECT_TRUE(sim.config.allFinite());
    EXPECT_TRUE(energy_finite(e));
  }
}

}  // namespace
}  // namespace knitcal
