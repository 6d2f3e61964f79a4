#include "sim/simulator.hpp"
#include "sim/wall_clock.hpp"

#include <cmath>
#include <sstream>

#include "sim/configuration.hpp"
#include "sim/errors.hpp"
#include "sim/friction_model.hpp"
#include "sim/yarn_contact.hpp"

namespace knitcal {

namespace {

bool is_elastic_family(const std::string& name) { return name != "gravity" && name != "friction"; }

// Φ for statics: V over the free DoFs, prescribed entries fixed in `base`.
class StaticObjective final : public Objective {
 public:
  StaticObjective(Assembler& a, const DofLayout& layout, Eigen::VectorXd& base, bool project)
      : a_(a), layout_(layout), base_(base), project_(project) {}
  double eval(const Eigen::VectorXd& q, Need need, Eigen::VectorXd* g,
              const Eigen::SparseMatrix<double>** H) override {
    layout_.scatter(q, base_);
    const double e = a_.assemble(base_, need, g, project_).energy;
    if (H) *H = &a_.hessian();
    return e;
  }
  void set_projection(bool project) override { project_ = project; }

 private:
  Assembler& a_;
  const DofLayout& layout_;
  Eigen::VectorXd& base_;
  bool project_;
};

// Φ for a backward Euler step (simulator.hpp).
class IncrementalPotential final : public Objective {
 public:
  IncrementalPotential(Assembler& a, const DofLayout& layout, Eigen::VectorXd& base,
                       bool project, const Eigen::SparseMatrix<double>& inertia_lower,
                       const Eigen::SparseMatrix<double>& mass_lower,
                       const Eigen::SparseMatrix<double>& damping_lower, Eigen::VectorXd q_pred,
                       Eigen::VectorXd q_start, double h, Eigen::VectorXd clamp_damping)
      : a_(a), layout_(layout), base_(base), project_(project), A_(inertia_lower),
        M_(mass_lower), D_(damping_lower), q_pred_(std::move(q_pred)),
        q_start_(std::move(q_start)), h_(h), clamp_damping_(std::move(clamp_damping)) {}

  double eval(const Eigen::VectorXd& q, Need need, Eigen::VectorXd* g,
              const Eigen::SparseMatrix<double>** H) override {
    layout_.scatter(q, base_);
    double e = a_.assemble(base_, need, g, project_).energy;
    if (!std::isfinite(e)) return e;
    const Eigen::VectorXd dp = q - q_pred_, dn = q - q_start_;
    const Eigen::VectorXd Mdp = M_.selfadjointView<Eigen::Lower>() * dp;
    const Eigen::VectorXd Ddn = D_.selfadjointView<Eigen::Lower>() * dn;
    // The damping energy over the full increment: the free-by-prescribed
    // block couples the free DoFs to the clamps' motion (clamp_damping_ =
    // D_fp Δp / h), so damping acts on the deformation rate, not on the
    // absolute velocity next to a moving clamp.
    e += dp.dot(Mdp) / (2 * h_ * h_) + dn.dot(Ddn) / (2 * h_) + clamp_damping_.dot(dn);
    if (need >= Need::Gradient && g) *g += Mdp / (h_ * h_) + Ddn / h_ + clamp_damping_;
    if (need >= Need::Hessian && H) {
      total_ = a_.hessian();
      const int nnz = static_cast<int>(total_.nonZeros());
      double* v = total_.valuePtr();
      const double* w = A_.valuePtr();
      for (int k = 0; k < nnz; ++k) v[k] += w[k];
      *H = &total_;
    }
    return e;
  }
  void set_projection(bool project) override { project_ = project; }

 private:
  Assembler& a_;
  const DofLayout& layout_;
  Eigen::VectorXd& base_;
  bool project_;
  const Eigen::SparseMatrix<double>& A_;
  const Eigen::SparseMatrix<double>& M_;
  const Eigen::SparseMatrix<double>& D_;
  Eigen::VectorXd q_pred_, q_start_;
  double h_;
  Eigen::VectorXd clamp_damping_;
  Eigen::SparseMatrix<double> total_;
};

// Gives the anchors their slip radii for a consistent solve (when the
// options ask for one and the anchors are projected after it) and holds them
// again on every exit.
class SlipRadiiScope {
 public:
  SlipRadiiScope(Model& m, const SimulatorOptions& o, const std::vector<double>& normal)
      : model_(m), active_(m.friction && o.consistent_friction && o.project_static_anchors) {
    if (active_) set_slip_radii(model_, normal);
  }
  ~SlipRadiiScope() {
    if (active_) hold_anchors(model_);
  }
  SlipRadiiScope(const SlipRadiiScope&) = delete;
  SlipRadiiScope& operator=(const SlipRadiiScope&) = delete;
  bool active() const { return active_; }

 private:
  Model& model_;
  bool active_;
};

}  // namespace

std::string SimulatorOptions::validate() const {
  std::ostringstream o;
  if (!(time_step > 0) || !std::isfinite(time_step)) o << "time_step: must be positive (got " << time_step << ")";
  else if (max_halvings < 0) o << "max_halvings: must be ≥ 0 (got " << max_halvings << ")";
  else if (anchor_iterations < 1) o << "anchor_iterations: must be ≥ 1 (got " << anchor_iterations << ")";
  else if (static_max_iterations < 1)
    o << "static_max_iterations: must be ≥ 1 (got " << static_max_iterations << ")";
  else if (static_expansions < 0)
    o << "static_expansions: must be ≥ 0 (got " << static_expansions << ")";
  else return newton.validate();
  return o.str();
}

double characteristic_force(const Model& m) {
  const double W = m.swatch.spec.loop_width_m;
  double f = m.material.bending_stiffness_N_m2 / W;
  if (m.effects.wrapping) f = std::max(f, m.material.wrapping_stiffness_N);
  if (m.effects.gravity)
    f = std::max(f, m.material.linear_density_kg_per_m * 10 * W * m.material.gravity_m_per_s2.norm());
  return f;
}

Simulator::Simulator(Model& model, SimulatorOptions options)
    : config(model.swatch.config),
      velocity(Eigen::VectorXd::Zero(model.swatch.config.size())),
      model_(model),
      options_(options),
      assembler_(model),
      solver_(options.newton.linear),
      h_current_(options.time_step) {
  if (const std::string why = options_.validate(); !why.empty())
    throw ConfigError("simulator", why.substr(0, why.find(':')), "", why);
}

void Simulator::layout_changed() {
  assembler_.rebuild();
  solver_.reset();
}

void Simulator::refresh_yarn_contacts() {
  if (update_yarn_contacts(model_, config)) layout_changed();
}

EnergyBreakdown Simulator::energy() {
  EnergyBreakdown b;
  const AssemblyResult r = assembler_.assemble(config, Need::Value, nullptr);
  b.terms = r.term_energy;
  for (const auto& [name, e] : r.term_energy) {
    if (name == "gravity") b.gravity += e;
    else if (name == "friction") b.friction += e;
    else b.elastic += e;
  }
  if (model_.effects.inertia) {
    const Eigen::VectorXd v = model_.layout.gather(velocity);
    const auto& M = assembler_.assemble_mass(config);
    b.kinetic = 0.5 * v.dot(M.selfadjointView<Eigen::Lower>() * v);
  }
  return b;
}

bool Simulator::try_step(double h, StepStats& stats) {
  refresh_yarn_contacts();
  const DofLayout& layout = model_.layout;
  const Eigen::VectorXd q_n = layout.gather(config);
  const Eigen::VectorXd v_n = layout.gather(velocity);
  const Eigen::VectorXd config_start = config;

  // Matrices at the start of the step.
  const Eigen::SparseMatrix<double> M = assembler_.assemble_mass(config);
  Eigen::SparseMatrix<double> D = M;
  const double alpha = model_.effects.damping ? model_.material.rayleigh_alpha_per_s : 0.0;
  const double beta = model_.effects.damping ? model_.material.rayleigh_beta_s : 0.0;
  {
    double* d = D.valuePtr();
    const double* m = M.valuePtr();
    for (Eigen::Index k = 0; k < D.nonZeros(); ++k) d[k] = alpha * m[k];
    if (beta > 0) {
      assembler_.assemble(config, Need::Hessian, nullptr, true, is_elastic_family);
      const double* kk = assembler_.hessian().valuePtr();
      for (Eigen::Index k = 0; k < D.nonZeros(); ++k) d[k] += beta * kk[k];
    }
  }
  Eigen::SparseMatrix<double> A = M;
  {
    double* a = A.valuePtr();
    const double* m = M.valuePtr();
    const double* d = D.valuePtr();
    for (Eigen::Index k = 0; k < A.nonZeros(); ++k) a[k] = m[k] / (h * h) + d[k] / h;
  }
  const std::vector<double> normal =
      model_.friction ? normal_compression(model_, config) : std::vector<double>();

  // Prescribed entries move with their velocity; their increment couples to
  // the free DoFs through D (MODEL.md §4: D = αM + βK at the step start).
  Eigen::VectorXd clamp_increment = Eigen::VectorXd::Zero(config.size());
  bool clamps_move = false;
  for (int i = 0; i < layout.full_size(); ++i)
    if (layout.kind(i) == DofKind::Prescribed && velocity[i] != 0) {
      clamp_increment[i] = h * velocity[i];
      clamps_move = true;
    }
  Eigen::VectorXd clamp_damping = Eigen::VectorXd::Zero(layout.num_free());
  if (clamps_move && (alpha > 0 || beta > 0)) {
    if (alpha > 0) clamp_damping += alpha * assembler_.mass_product(config, clamp_increment);
    if (beta > 0)
      clamp_damping += beta * assembler_.hessian_product(config, clamp_increment, true, is_elastic_family);
    clamp_damping /= h;
  }
  config += clamp_increment;

  const std::vector<double> anchors_before = anchors();

  Eigen::VectorXd q = q_n + h * v_n;  // predictor start
  const Eigen::VectorXd q_pred = q_n + h * v_n;
  NewtonOptions nopt = options_.newton;
  const SlipRadiiScope consistent(model_, options_, normal);
  for (int pass = 0; pass < options_.anchor_iterations; ++pass) {
    IncrementalPotential phi(assembler_, layout, config, true, A, M, D, q_pred, q_n, h, clamp_damping);
    const NewtonResult r = newton_minimize(phi, q, nopt, solver_);
    stats.newton_iterations += r.iterations;
    stats.line_search_steps += r.line_search_steps;
    stats.residual = r.residual;
    stats.assembly_s += r.assembly_s;
    stats.solve_s += r.solve_s;
    if (!r.converged) {
      config = config_start;
      set_anchors(anchors_before);
      return false;
    }
    layout.scatter(q, config);
    if (!model_.friction || !options_.project_static_anchors) break;
    const AnchorUpdate u = project_anchors(model_, config, normal);
    stats.anchors_moved += u.moved;
    // A consistent solve's projection only records the slip it solved for.
    if (consistent.active() || u.max_change <= options_.anchor_tolerance) break;
  }
  const Eigen::VectorXd v_new = (q - q_n) / h;
  layout.scatter(v_new, velocity);
  time += h;
  stats.h = h;
  stats.time = time;
  stats.converged = true;
  return true;
}

StepStats Simulator::step() {
  const auto t0 = Clock::now();
  StepStats stats;
  double h = std::min(h_current_, options_.time_step);
  for (int halving = 0;; ++halving) {
    if (try_step(h, stats)) break;
    if (halving >= options_.max_halvings) {
      std::ostringstream o;
      o << "time step failed at t = " << time << " s even at h = " << h
        << " s after " << halving << " halvings (residual " << stats.residual << ")";
      throw NumericalError(o.str());
    }
    h *= 0.5;
    ++stats.retries;
    successes_at_current_ = 0;
  }
  // Grow back towards the nominal step after a few successes.
  h_current_ = h;
  if (++successes_at_current_ >= 2 && h_current_ < options_.time_step) {
    h_current_ = std::min(options_.time_step, 2 * h_current_);
    successes_at_current_ = 0;
  }
  stats.wall_s = seconds_since(t0);
  return stats;
}

std::vector<StepStats> Simulator::advance(double duration) {
  std::vector<StepStats> out;
  const double end = time + duration;
  while (time < end - 1e-12 * std::max(1.0, std::abs(end))) {
    const double saved = options_.time_step;
    options_.time_step = std::min(saved, end - time);
    out.push_back(step());
    options_.time_step = saved;
  }
  return out;
}

StepStats Simulator::relax_flow(int steps, double h0, double growth) {
  if (!(h0 > 0) || !std::isfinite(h0) || !(growth >= 1) || !std::isfinite(growth) || steps < 0)
    throw InputError("relax_flow: needs steps ≥ 0, a positive finite h0 and a finite growth ≥ 1 (got " +
                     std::to_string(steps) + ", " + std::to_string(h0) + ", " + std::to_string(growth) + ")");
  const auto t0 = Clock::now();
  StepStats total;
  // Everything the flow changes comes back on every exit, exceptions
  // included; the flow's pseudo-time is not part of the run's clock.
  struct Restore {
    Simulator& s;
    const double time_step = s.options_.time_step, h_current = s.h_current_, time = s.time;
    const bool damping = s.model_.effects.damping, projection = s.options_.project_static_anchors;
    const int max_iterations = s.options_.newton.max_iterations;
    ~Restore() {
      s.options_.time_step = time_step;
      s.h_current_ = h_current;
      s.time = time;
      s.model_.effects.damping = damping;
      s.options_.project_static_anchors = projection;
      s.options_.newton.max_iterations = max_iterations;
      s.velocity.setZero();
    }
  } restore{*this};
  // Late steps are nearly static solves: they get the static iteration limit.
  options_.newton.max_iterations = std::max(restore.max_iterations, options_.static_max_iterations);
  // A pure gradient flow: no Rayleigh term (a dynamic and a quasi-static run
  // of the same swatch relax alike), and the friction anchors held where
  // they are (the flow ends at the same held-anchor equilibrium as a static
  // solve would, and the caller projects them once).
  model_.effects.damping = false;
  options_.project_static_anchors = false;
  double h = h0;
  for (int k = 0; k < steps; ++k, h *= growth) {
    velocity.setZero();
    options_.time_step = h;
    h_current_ = h;
    const StepStats s = step();
    total.newton_iterations += s.newton_iterations;
    total.line_search_steps += s.line_search_steps;
    total.retries += s.retries;
    total.residual = s.residual;
    total.assembly_s += s.assembly_s;
    total.solve_s += s.solve_s;
    total.anchors_moved += s.anchors_moved;
  }
  total.h = h / growth;
  total.time = restore.time;
  total.converged = true;
  total.wall_s = seconds_since(t0);
  return total;
}

std::vector<double> Simulator::anchors() const {
  std::vector<double> a;
  if (model_.friction)
    for (const auto& p : model_.friction->params()) a.push_back(p.anchor);
  return a;
}

void Simulator::set_anchors(const std::vector<double>& anchors) {
  if (!model_.friction) return;
  auto& ps = model_.friction->params();
  for (size_t i = 0; i < ps.size() && i < anchors.size(); ++i) ps[i].anchor = anchors[i];
}

Simulator::Snapshot Simulator::snapshot() const {
  return Snapshot{config, velocity, time, anchors(), h_current_, successes_at_current_};
}

void Simulator::restore(const Snapshot& s) {
  config = s.config;
  velocity = s.velocity;
  time = s.time;
  h_current_ = s.h_current;
  successes_at_current_ = s.successes_at_current;
  set_anchors(s.anchors);
}

StepStats Simulator::solve_static() {
  const auto t0 = Clock::now();
  refresh_yarn_contacts();
  StepStats stats;
  const DofLayout& layout = model_.layout;
  const Eigen::VectorXd config_start = config;
  const std::vector<double> anchors_before = anchors();
  Eigen::VectorXd q = layout.gather(config);
  const std::vector<double> normal =
      model_.friction ? normal_compression(model_, config) : std::vector<double>();
  NewtonOptions nopt = options_.newton;
  nopt.max_iterations = options_.static_max_iterations;
  nopt.max_expansions = options_.static_expansions;
  nopt.single_step = false;
  const SlipRadiiScope consistent(model_, options_, normal);
  auto newton = [&](Eigen::VectorXd& q_io, const NewtonOptions& o) {
    StaticObjective phi(assembler_, layout, config, true);
    const NewtonResult r = newton_minimize(phi, q_io, o, solver_);
    stats.newton_iterations += r.iterations;
    stats.line_search_steps += r.line_search_steps;
    stats.residual = r.residual;
    stats.assembly_s += r.assembly_s;
    stats.solve_s += r.solve_s;
    stats.converged = r.converged;
    return r.converged;
  };
  // The guide's state (the normal compression above is still the warm
  // start's); where it does not converge, the warm start as usual.
  bool guided = false;
  // A state that has just failed is not tried again (a halved step, or the
  // affine retry after the tangent guess, finds the same one).
  if (const int g = follow_ ? follow_->find(layout, config, guide_cursor_) : -1; g >= 0 && g != guide_failed_) {
    Eigen::VectorXd qg = layout.gather(follow_->config(g));  // its free DoFs; config's prescribed ones
    NewtonOptions og = nopt;
    og.max_iterations = std::min(nopt.max_iterations, SolveGuide::kGuidedIterations);
    ++guided_solves_;
    if (newton(qg, og)) {
      q = std::move(qg);
      guide_cursor_ = g;
      guided = true;
    } else {
      ++guide_fallbacks_;
      guide_failed_ = g;
      config = config_start;
    }
  }
  for (int pass = 0; pass < options_.anchor_iterations; ++pass) {
    const bool converged = (pass == 0 && guided) || newton(q, nopt);
    if (!converged) {
      config = config_start;
      set_anchors(anchors_before);
      stats.wall_s = seconds_since(t0);
      return stats;
    }
    layout.scatter(q, config);
    if (!model_.friction || !options_.project_static_anchors) break;
    const AnchorUpdate u = project_anchors(model_, config, normal);
    stats.anchors_moved += u.moved;
    // A consistent solve's projection only records the slip it solved for.
    if (consistent.active() || u.max_change <= options_.anchor_tolerance) break;
  }
  if (record_) record_->record(layout, config);
  stats.wall_s = seconds_since(t0);
  return stats;
}

void Simulator::set_guide(const SolveGuide* follow, SolveGuide* record) {
  follow_ = follow;
  record_ = record;
  guide_cursor_ = 0;
  guide_failed_ = -1;
}

}  // namespace knitcal
