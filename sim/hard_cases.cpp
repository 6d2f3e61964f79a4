// The hard-case matrix (sim/hard_cases.hpp). The cases are the ones
// tests/sim/stability_test.cpp has asserted on since the solver's stability
// work; they live here so that `knitcal study stability` can run the same
// definitions at a larger size.
#include "sim/hard_cases.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "sim/configuration.hpp"
#include "sim/energies/bending.hpp"
#include "sim/errors.hpp"
#include "sim/model.hpp"
#include "sim/presets.hpp"
#include "sim/scenes.hpp"
#include "sim/simulator.hpp"
#include "sim/swatch.hpp"

namespace knitcal {

std::string to_string(HardCaseOutcome outcome) {
  switch (outcome) {
    case HardCaseOutcome::Converged: return "converged";
    case HardCaseOutcome::Recovered: return "recovered by halving";
    case HardCaseOutcome::Failed: return "failed";
  }
  return "?";
}

std::string HardCaseReport::summary() const {
  char buf[768];
  std::snprintf(buf, sizeof buf,
                "[%s] %s, steps %d/%d, retried %d (halvings %d), unconverged %d, Newton %d (max %d), "
                "anchors moved %d, E %.6e -> %.6e J, max dE/|E| %.3e, max loop_contact %.3e J, "
                "max turning angle %.3f rad, min material length %.3e m, max slide %.3e m, %.2f s%s%s",
                name.c_str(), to_string(outcome).c_str(), steps, expected_steps, steps_retried, retries,
                unconverged_steps, newton_iterations, max_newton, anchors_moved, e_start, e_end,
                max_energy_increase, max_loop_contact, max_angle, min_material, max_slide, wall_s,
                message.empty() ? "" : ": ", message.c_str());
  return buf;
}

namespace {

Material sweater() { return preset("sweater").material; }

Model make_model(int n, const Material& material, const Effects& effects) {
  return build_model(build_swatch(preset_swatch("sweater", "garter", n, n)), material, effects);
}

Effects unforced_effects() {
  Effects fx = Effects::all();
  fx.set("gravity", false);
  return fx;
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

int scaled_steps(int base, const HardCaseSize& size) {
  return std::max(1, static_cast<int>(std::lround(base * size.step_factor)));
}

// The outcome from the counters: a throw, NaN, an unconverged step, fewer
// steps than asked or a collapsed segment is a failure; retries that then
// converged are a recovery.
void classify(HardCaseReport& r) {
  if (!r.message.empty() || r.nan_seen || r.unconverged_steps > 0 || r.steps < r.expected_steps ||
      !(r.min_material > 0)) {
    r.outcome = HardCaseOutcome::Failed;
    if (r.message.empty()) {
      if (r.nan_seen) r.message = "non-finite state";
      else if (r.unconverged_steps > 0) r.message = std::to_string(r.unconverged_steps) + " steps did not converge";
      else if (r.steps < r.expected_steps) r.message = "stopped early";
      else r.message = "a segment's material length became <= 0";
    }
  } else {
    r.outcome = r.steps_retried > 0 ? HardCaseOutcome::Recovered : HardCaseOutcome::Converged;
  }
}

// Runs `steps` dynamic steps and records the figures. With `monotone` the
// energy increase is recorded (unforced cases). `before_step` may change the
// prescribed velocity before each step.
void run_dynamics(Simulator& sim, int steps, bool monotone, HardCaseReport& r, const HardCaseSize& size,
                  const std::function<void(Simulator&, int)>& before_step = {}) {
  r.expected_steps = steps;
  r.energy_checked = monotone;
  if (monotone) r.max_energy_increase = r.max_energy_increase_J = -std::numeric_limits<double>::infinity();
  EnergyBreakdown e = sim.energy();
  r.start_energy_finite = energy_finite(e);
  if (!r.start_energy_finite) r.nan_seen = true;
  r.e_start = e.total();
  double prev = e.total();
  r.max_angle = std::max(r.max_angle, max_turning_angle(sim.model(), sim.config));
  r.min_material = std::min(r.min_material, min_material_length(sim.model(), sim.config));
  const Eigen::VectorXd start = sim.config;
  const DofLayout& layout = sim.model().layout;
  for (int i = 0; i < steps; ++i) {
    if (before_step) before_step(sim, i);
    StepStats st;
    try {
      st = sim.step();
    } catch (const NumericalError& err) {
      r.message = "step " + std::to_string(i) + " threw NumericalError: " + err.what();
      break;
    }
    ++r.steps;
    r.retries += st.retries;
    if (st.retries > 0) ++r.steps_retried;
    r.newton_iterations += st.newton_iterations;
    r.max_newton = std::max(r.max_newton, st.newton_iterations);
    r.anchors_moved += st.anchors_moved;
    if (!st.converged) {
      ++r.unconverged_steps;
      r.log.push_back("step " + std::to_string(i) + " did not converge (residual " +
                      std::to_string(st.residual) + ")");
    }
    const bool finite = sim.config.allFinite() && sim.velocity.allFinite();
    e = sim.energy();
    if (!finite || !energy_finite(e)) {
      r.nan_seen = true;
      r.message = "non-finite state after step " + std::to_string(i);
      break;
    }
    const double now = e.total();
    if (monotone) {
      const double rel = (now - prev) / std::abs(prev);
      r.max_energy_increase_J = std::max(r.max_energy_increase_J, now - prev);
      if (rel > r.max_energy_increase) {
        r.max_energy_increase = rel;
        std::ostringstream note;
        note.precision(10);
        note << "step " << i << " (t = " << sim.time << " s): " << prev << " -> " << now << " J (elastic "
             << e.elastic << ", kinetic " << e.kinetic << ", friction " << e.friction << ")";
        r.energy_note = note.str();
      }
    }
    prev = now;
    r.max_loop_contact = std::max(r.max_loop_contact, term_energy(e, "loop_contact"));
    r.max_yarn_contact = std::max(r.max_yarn_contact, term_energy(e, "yarn_contact"));
    r.max_angle = std::max(r.max_angle, max_turning_angle(sim.model(), sim.config));
    r.min_material = std::min(r.min_material, min_material_length(sim.model(), sim.config));
    for (int k = 0; k < layout.full_size(); ++k)
      if (k % kNodeStride >= 3 && layout.kind(k) == DofKind::Free)
        r.max_slide = std::max(r.max_slide, std::abs(sim.config[k] - start[k]));
    if (size.on_step) size.on_step(r.steps, steps);
  }
  r.e_end = prev;
}

// Unforced damped dynamics from the (non-equilibrium) layout, no gravity, no
// prescribed DoFs; the layout's elastic energy drives the motion.
HardCaseReport unforced_case(const HardCaseSize& size, const Material& material, double h, int base_steps,
                             const Effects& fx = unforced_effects()) {
  HardCaseReport r;
  Model m = make_model(size.swatch, material, fx);
  Simulator sim(m, options_for(m, h));
  run_dynamics(sim, scaled_steps(base_steps, size), true, r, size);
  return r;
}

// Forced cases: clamps moved with a prescribed velocity.
//
// Note (finding, see the simulator test StiffnessDampingDoesNotResistRigid-
// ClampMotion): the stiffness-proportional Rayleigh damping βK is assembled
// over the free DoFs only, so next to a moving clamp it damps the free
// nodes' absolute velocity instead of the deformation rate. With the preset
// β = 0.01 s this drags the yarn next to the clamp and collapses a segment's
// material length within ~10–15 ms of a 0.2 m/s pull. Each forced dynamic
// case therefore exists twice: with the preset (the case as asked) and with
// β = 0 (α = 10 /s kept), which isolates the rest of the solver from that
// defect.
enum class Pull { Course, Wale };

// Clamps: Course — the heads of the first and last wale columns, the right
// one moved in +x; Wale — the cast-on and bind-off heads, the top moved in
// +y. `stretch` is the imposed change of the clamp distance over the case's
// steps × h (more steps: the same stretch, slower).
HardCaseReport pull_case(const HardCaseSize& size, const Material& material, const Effects& fx, Pull pull,
                         double stretch, int base_steps, double h) {
  HardCaseReport r;
  const int n = size.swatch;
  Model m = make_model(n, material, fx);
  std::vector<int> fixed, moving;
  if (pull == Pull::Course) {
    fixed = wale_heads(m, 0);
    moving = wale_heads(m, n - 1);
  } else {
    fixed = course_nodes(m.topology(), 0);
    moving = course_nodes(m.topology(), n - 1);
  }
  std::vector<int> clamp = fixed;
  clamp.insert(clamp.end(), moving.begin(), moving.end());
  m.layout.prescribe_nodes(clamp);
  Simulator sim(m, options_for(m, h));
  sim.layout_changed();
  const int axis = pull == Pull::Course ? 0 : 1;
  const double length = (n - 1) * (pull == Pull::Course ? m.swatch.spec.loop_width_m : m.swatch.spec.loop_height_m);
  const int steps = scaled_steps(base_steps, size);
  for (int node : moving) sim.velocity[x_index(node) + axis] = stretch * length / (steps * h);
  run_dynamics(sim, steps, false, r, size);
  return r;
}

Material without_stiffness_damping(Material m) {
  m.rayleigh_beta_s = 0;
  return m;
}

Material with_friction(double mu) {
  Material mat = sweater();
  mat.friction_coefficient = mu;
  return mat;
}

double clamp_height(const Eigen::VectorXd& config, const std::vector<int>& bottom, const std::vector<int>& top) {
  double yb = 0, yt = 0;
  for (int k : bottom) yb += config[x_index(k) + 1];
  for (int k : top) yt += config[x_index(k) + 1];
  return yt / top.size() - yb / bottom.size();
}

// 100 % imposed stretch, quasi-static: cast-on and bind-off heads clamped,
// relaxed first (static relaxation from the layout needs ~170 Newton
// iterations, more than the default 50, so the relaxation alone runs with a
// cap of 1000), then load steps of +10 % (at step_factor 1) with the default
// options. A load step whose solve fails is halved (solve_static rolls the
// state back), up to max_halvings times, like the protocols do.
// (Observed: from 1.7× on, the head segments H2→H3 squeezed between the legs
// of the loop above collapse — material length ~1e-7 m — since loop
// contact's ½k_c(d − L)²/d is bounded by ½k_c·d at L = 0 and cannot hold L
// away from 0 against the stretch; Newton then stalls at residuals of
// 60–330.)
HardCaseReport stretch_static_case(const HardCaseSize& size) {
  HardCaseReport r;
  const int n = size.swatch;
  Model m = make_model(n, sweater(), unforced_effects());
  const std::vector<int> bottom = course_nodes(m.topology(), 0), top = course_nodes(m.topology(), n - 1);
  std::vector<int> clamp = bottom;
  clamp.insert(clamp.end(), top.begin(), top.end());
  m.layout.prescribe_nodes(clamp);
  Simulator sim(m, options_for(m, 1e-3));
  sim.layout_changed();
  sim.options().newton.max_iterations = 1000;
  const StepStats r0 = sim.solve_static();
  sim.options().newton.max_iterations = SimulatorOptions().newton.max_iterations;
  char line[512];
  std::snprintf(line, sizeof line, "relaxation: converged %d newton %d residual %.2e", r0.converged ? 1 : 0,
                r0.newton_iterations, r0.residual);
  r.log.push_back(line);
  r.relaxation_converged = r0.converged;
  r.newton_iterations += r0.newton_iterations;
  const int load_steps = scaled_steps(10, size);
  r.expected_steps = load_steps;
  if (!r0.converged) {
    r.message = "the relaxation before loading did not converge";
    return r;
  }
  const double h0 = clamp_height(sim.config, bottom, top);
  r.clamp_height_target_m = 2 * h0;
  std::vector<double> y0;
  for (int node : top) y0.push_back(sim.config[x_index(node) + 1]);
  r.max_angle = max_turning_angle(m, sim.config);
  r.min_material = min_material_length(m, sim.config);
  double done = 0;  // fraction of the stretch applied
  for (int k = 1; k <= load_steps; ++k) {
    const double target = static_cast<double>(k) / load_steps;
    double step = target - done;
    StepStats st;
    int halvings = 0, newton = 0;
    bool failed = false;
    while (true) {
      const double to = halvings == 0 ? target : done + step;
      for (size_t i = 0; i < top.size(); ++i) sim.config[x_index(top[i]) + 1] = y0[i] + to * h0;
      st = sim.solve_static();
      newton += st.newton_iterations;
      r.anchors_moved += st.anchors_moved;
      if (st.converged) {
        done = to;
        if (done >= target) break;
        step = target - done;  // go on to the load step's target
        continue;
      }
      if (++halvings > sim.options().max_halvings) {
        failed = true;
        break;
      }
      ++r.retries;
      step /= 2;
    }
    ++r.steps;
    if (halvings > 0) ++r.steps_retried;
    r.newton_iterations += newton;
    r.max_newton = std::max(r.max_newton, newton);
    const EnergyBreakdown e = sim.energy();
    r.max_loop_contact = std::max(r.max_loop_contact, term_energy(e, "loop_contact"));
    r.max_yarn_contact = std::max(r.max_yarn_contact, term_energy(e, "yarn_contact"));
    r.max_angle = std::max(r.max_angle, max_turning_angle(m, sim.config));
    r.min_material = std::min(r.min_material, min_material_length(m, sim.config));
    std::snprintf(line, sizeof line,
                  "load %d height %.2f x  converged %d halvings %d newton %d residual %.2e anchors %d  "
                  "elastic %.4e J  stretch %.4e J  loop_contact %.3e J  min material length %.3e m",
                  k, clamp_height(sim.config, bottom, top) / h0, failed ? 0 : 1, halvings, newton, st.residual,
                  st.anchors_moved, e.elastic, term_energy(e, "stretch"), term_energy(e, "loop_contact"),
                  min_material_length(m, sim.config));
    r.log.push_back(line);
    if (!sim.config.allFinite() || !energy_finite(e)) {
      r.nan_seen = true;
      r.message = "non-finite state at load step " + std::to_string(k);
      break;
    }
    if (failed) {
      ++r.unconverged_steps;
      r.message = "load step " + std::to_string(k) + " failed after " + std::to_string(halvings - 1) +
                  " halvings (residual " + std::to_string(st.residual) + ")";
      break;
    }
    if (size.on_step) size.on_step(k, load_steps);
  }
  r.clamp_height_m = clamp_height(sim.config, bottom, top);
  const EnergyBreakdown e = sim.energy();
  r.e_end = e.total();
  return r;
}

// Bending past jamming: the swatch folded by 170° about a horizontal line
// across the legs of the middle course, so that turning angles at the crease
// far exceed θ_j = π/2; then released (unforced damped dynamics).
HardCaseReport folded_case(const HardCaseSize& size) {
  HardCaseReport r;
  Model m = make_model(size.swatch, sweater(), unforced_effects());
  const double H = m.swatch.spec.loop_height_m;
  const double y_c = ((size.swatch - 1) / 2 + 0.5) * H;  // between head rows, across the middle course's legs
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
  r.initial_max_angle = max_turning_angle(m, c);
  r.jamming_angle = m.material.jamming_angle_rad;
  char line[256];
  std::snprintf(line, sizeof line, "initial max turning angle %.3f rad (theta_j = %.3f)", r.initial_max_angle,
                r.jamming_angle);
  r.log.push_back(line);
  run_dynamics(sim, scaled_steps(30, size), true, r, size);
  return r;
}

// Nodes sliding into loop contact: friction off, the right column pulled in
// the course direction by +60 % of the width; the yarn slides and loop
// contact must engage.
HardCaseReport loop_contact_case(const HardCaseSize& size, const Material& mat) {
  Effects fx = unforced_effects();
  fx.set("friction", false);
  return pull_case(size, mat, fx, Pull::Course, 0.6, 30, 1e-3);
}

// A straight yarn: the bind-off heads of each loop placed exactly on the
// line between that loop's L_t and R_t (same y and z, so the cross products
// are exactly zero): turning angle exactly 0 at those nodes. Gradients and
// Hessians must be finite there, and dynamics from it stable.
HardCaseReport straight_case(const HardCaseSize& size) {
  HardCaseReport r;
  Model m = make_model(size.swatch, sweater(), unforced_effects());
  Simulator sim(m, options_for(m, 1e-3));
  Eigen::VectorXd& c = sim.config;
  const Topology& t = m.topology();
  for (const Loop& top : t.loops) {
    if (top.course != t.courses - 1) continue;
    const Loop& below = t.loops[t.loop_index(top.course - 1, top.wale)];
    const Vec3 a = node_position(c, below.head[1]);  // L_t
    const Vec3 b = node_position(c, below.head[2]);  // R_t
    if (a.y() != b.y() || a.z() != b.z()) {
      r.message = "the layout's L_t and R_t are not level; the straight-yarn setup does not apply";
      r.expected_steps = scaled_steps(30, size);
      return r;
    }
    for (int k = 0; k < 4; ++k) {
      c[x_index(top.head[k])] = a.x() + (k + 1) * (b.x() - a.x()) / 5;
      c[x_index(top.head[k]) + 1] = a.y();
      c[x_index(top.head[k]) + 2] = a.z();
      ++r.straight_nodes;
    }
  }
  r.zero_angles = 0;
  for (const YarnPass& pass : t.passes)
    for (size_t i = 1; i + 1 < pass.visits.size(); ++i) {
      const Vec3 pa = node_position(c, pass.visits[i - 1].node);
      const Vec3 pb = node_position(c, pass.visits[i].node);
      const Vec3 pc = node_position(c, pass.visits[i + 1].node);
      if (energies::turning_angle(pb - pa, pc - pb) == 0.0) ++r.zero_angles;
    }
  char line[256];
  std::snprintf(line, sizeof line, "%d nodes placed on lines, %d exactly zero turning angles", r.straight_nodes,
                r.zero_angles);
  r.log.push_back(line);
  Eigen::VectorXd g;
  sim.assembler().assemble(sim.config, Need::Hessian, &g, false);
  const auto& H = sim.assembler().hessian();
  bool hfinite = true;
  for (int k = 0; k < H.nonZeros(); ++k) hfinite = hfinite && std::isfinite(H.valuePtr()[k]);
  r.initial_derivatives_finite = g.allFinite() && hfinite;
  if (!r.initial_derivatives_finite) r.nan_seen = true;
  run_dynamics(sim, scaled_steps(30, size), true, r, size);
  return r;
}

Material with(double Material::*field, double factor, bool multiply) {
  Material mat = sweater();
  mat.*field = multiply ? mat.*field * factor : factor;
  return mat;
}

std::vector<HardCase> make_cases() {
  std::vector<HardCase> out;
  auto add = [&](std::string name, std::string description, int base_steps,
                 std::function<HardCaseReport(const HardCaseSize&)> run) {
    out.push_back({std::move(name), std::move(description), base_steps, std::move(run)});
  };
  // Time step extremes.
  add("h=0.1ms", "unforced, time step 0.1 ms", 30,
      [](const HardCaseSize& s) { return unforced_case(s, sweater(), 1e-4, 30); });
  add("h=20ms", "unforced, time step 20 ms", 20,
      [](const HardCaseSize& s) { return unforced_case(s, sweater(), 20e-3, 20); });
  // Yarn Young's modulus extremes (k_s = Y π R²).
  add("Y=1e5", "unforced, Young's modulus 1e5 Pa", 30,
      [](const HardCaseSize& s) { return unforced_case(s, with(&Material::youngs_modulus_Pa, 1e5, false), 1e-3, 30); });
  add("Y=1e10", "unforced, Young's modulus 1e10 Pa", 30,
      [](const HardCaseSize& s) { return unforced_case(s, with(&Material::youngs_modulus_Pa, 1e10, false), 1e-3, 30); });
  // Bending and wrapping stiffness at 1e-3× and 1e3× the preset.
  add("k_b*1e-3", "unforced, bending stiffness x1e-3", 30,
      [](const HardCaseSize& s) { return unforced_case(s, with(&Material::bending_stiffness_N_m2, 1e-3, true), 1e-3, 30); });
  add("k_b*1e3", "unforced, bending stiffness x1e3", 30,
      [](const HardCaseSize& s) { return unforced_case(s, with(&Material::bending_stiffness_N_m2, 1e3, true), 1e-3, 30); });
  add("k_w*1e-3", "unforced, wrapping stiffness x1e-3", 30,
      [](const HardCaseSize& s) { return unforced_case(s, with(&Material::wrapping_stiffness_N, 1e-3, true), 1e-3, 30); });
  add("k_w*1e3", "unforced, wrapping stiffness x1e3", 30,
      [](const HardCaseSize& s) { return unforced_case(s, with(&Material::wrapping_stiffness_N, 1e3, true), 1e-3, 30); });
  // Friction coefficient extremes: unforced (energy check) and a course pull
  // by +50 % of the width in 30 ms, which makes the yarn slide.
  for (const double mu : {0.0, 5.0}) {
    const std::string name = mu == 0 ? "mu=0" : "mu=5";
    const std::string what = mu == 0 ? "friction coefficient 0" : "friction coefficient 5";
    add(name + " unforced", "unforced, " + what, 30,
        [mu](const HardCaseSize& s) { return unforced_case(s, with_friction(mu), 1e-3, 30); });
    add(name + " pull", "course pull +50 % in 30 ms, " + what, 30, [mu](const HardCaseSize& s) {
      return pull_case(s, with_friction(mu), unforced_effects(), Pull::Course, 0.5, 30, 1e-3);
    });
    add(name + " pull beta=0", "course pull +50 % in 30 ms, " + what + ", beta = 0", 30,
        [mu](const HardCaseSize& s) {
          return pull_case(s, without_stiffness_damping(with_friction(mu)), unforced_effects(), Pull::Course, 0.5,
                           30, 1e-3);
        });
  }
  // 100 % imposed stretch.
  add("stretch static", "100 % wale stretch, quasi-static, 10 load steps", 10, stretch_static_case);
  // Dynamic: the top clamp moves at constant velocity, doubling the clamp
  // distance in 40 steps of 1 ms.
  add("stretch dynamic", "100 % wale stretch in 40 ms, dynamic", 40, [](const HardCaseSize& s) {
    return pull_case(s, sweater(), unforced_effects(), Pull::Wale, 1.0, 40, 1e-3);
  });
  add("stretch dynamic beta=0", "100 % wale stretch in 40 ms, dynamic, beta = 0", 40, [](const HardCaseSize& s) {
    return pull_case(s, without_stiffness_damping(sweater()), unforced_effects(), Pull::Wale, 1.0, 40, 1e-3);
  });
  add("folded 170deg", "folded 170 deg past jamming, released", 30, folded_case);
  add("loop contact pull", "frictionless course pull +60 % into loop contact", 30,
      [](const HardCaseSize& s) { return loop_contact_case(s, sweater()); });
  add("loop contact pull beta=0", "frictionless course pull +60 % into loop contact, beta = 0", 30,
      [](const HardCaseSize& s) { return loop_contact_case(s, without_stiffness_damping(sweater())); });
  add("straight yarn", "bind-off heads exactly straight, unforced", 30, straight_case);
  // The optional yarn contact (sim/yarn_contact.hpp, k_y = 10 N): its pairs
  // change between steps, which must neither add energy nor break a step.
  add("yarn contact unforced", "unforced, yarn contact k_y = 10 N", 30, [](const HardCaseSize& s) {
    Material m = sweater();
    m.yarn_contact_stiffness_N = 10;
    return unforced_case(s, m, 1e-3, 30);
  });
  add("yarn contact pull", "100 % wale stretch in 40 ms, dynamic, yarn contact k_y = 10 N", 40, [](const HardCaseSize& s) {
    Material m = sweater();
    m.yarn_contact_stiffness_N = 10;
    return pull_case(s, m, unforced_effects(), Pull::Wale, 1.0, 40, 1e-3);
  });
  return out;
}

}  // namespace

const std::vector<HardCase>& hard_cases() {
  static const std::vector<HardCase> cases = make_cases();
  return cases;
}

const HardCase& find_hard_case(const std::string& name) {
  std::string names;
  for (const HardCase& c : hard_cases()) {
    if (c.name == name) return c;
    names += (names.empty() ? "" : ", ") + c.name;
  }
  throw InputError("unknown hard case '" + name + "' (known: " + names + ")");
}

HardCaseReport run_hard_case(const HardCase& hard_case, const HardCaseSize& size) {
  if (size.swatch < 4) throw InputError("hard case swatch size must be >= 4 (got " + std::to_string(size.swatch) + ")");
  if (!(size.step_factor > 0) || !std::isfinite(size.step_factor))
    throw InputError("hard case step factor must be positive (got " + std::to_string(size.step_factor) + ")");
  const auto t0 = std::chrono::steady_clock::now();
  HardCaseReport r;
  try {
    r = hard_case.run(size);
  } catch (const NumericalError& e) {
    r.message = std::string("NumericalError: ") + e.what();
    r.expected_steps = std::max(r.expected_steps, 1);
  }
  r.name = hard_case.name;
  r.swatch = size.swatch;
  r.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  classify(r);
  return r;
}

}  // namespace knitcal
