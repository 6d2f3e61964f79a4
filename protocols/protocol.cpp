// The protocol runner: clamps, mounting at zero force, load paths with load
// step halving, reactions from the internal forces on clamped DoFs, and the
// release and relax procedures (PROTOCOLS.md).
#include "protocols/protocol.hpp"

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <memory>
#include <sstream>

#include "sim/configuration.hpp"
#include "sim/errors.hpp"
#include "sim/rest_shape.hpp"
#include "sim/scenes.hpp"
#include "sim/swatch.hpp"
#include "sim/wall_clock.hpp"

namespace knitcal {

// A run's state at the end of a static stage (StaticPrefixCache).
struct StaticPrefixCache::Entry {
  Simulator::Snapshot state;
  Eigen::VectorXd mount;  // the Rig's reference
  double gauge = 0;
  std::vector<double> weight;
  bool mount_searched = false;
  double mount_force = 0;
  Curve curve;  // the result so far
  std::vector<std::pair<std::string, std::vector<double>>> term_energy, extra_columns;
  std::vector<ProtocolFrame> frames;
  int load_steps = 0;
  std::vector<SolveRecord> solves;
};

StaticPrefixCache::StaticPrefixCache(std::size_t capacity) : capacity_(std::max<std::size_t>(capacity, 1)) {}
StaticPrefixCache::~StaticPrefixCache() = default;

std::shared_ptr<const StaticPrefixCache::Entry> StaticPrefixCache::find(const std::string& key) const {
  const std::lock_guard<std::mutex> lock(mutex_);
  const auto it = entries_.find(key);
  if (it == entries_.end()) return nullptr;
  ++hits_;
  return it->second;
}

void StaticPrefixCache::store(const std::string& key, std::shared_ptr<const Entry> entry) {
  const std::lock_guard<std::mutex> lock(mutex_);
  if (!entries_.emplace(key, std::move(entry)).second) return;  // a concurrent run stored it first
  ++stores_;
  order_.push_back(key);
  while (order_.size() > capacity_) {
    entries_.erase(order_.front());
    order_.pop_front();
  }
}

int StaticPrefixCache::hits() const {
  const std::lock_guard<std::mutex> lock(mutex_);
  return hits_;
}

int StaticPrefixCache::stores() const {
  const std::lock_guard<std::mutex> lock(mutex_);
  return stores_;
}

namespace {

// The loops' nodes of a set of courses or wales.
std::vector<int> loop_nodes(const Topology& t, const std::vector<int>& loops) {
  std::vector<int> out;
  for (int l : loops)
    for (int k : t.loops[l].head) out.push_back(k);
  return out;
}

// A swatch in the rig: the model, its simulator, the two clamps and the
// reference (mount) state.
struct Rig {
  Model model;
  std::unique_ptr<Simulator> sim;
  ProtocolOptions options;
  int axis = 1;       // pull axis: 0 = x (course direction), 1 = y (wale direction)
  int trans = 0;      // in-plane transverse axis
  std::vector<int> clamp_a, clamp_b;  // fixed and moving clamp nodes
  Eigen::VectorXd mount;              // configuration at the (zero-force) mount
  double gauge = 0;                   // distance between the clamps' centroids along axis, m
  double width = 0;                   // clamp width, m
  std::vector<double> weight;         // per node: position between the clamps (0 at A, 1 at B)
  int newton = 0, failed = 0;
  // Every solve so far (ProtocolResult::solves), each tied to the number of
  // samples `curve` held when it was taken.
  std::vector<SolveRecord> log;
  const Curve* curve = nullptr;
  void count(const StepStats& st, bool dynamic) {
    newton += st.newton_iterations;
    log.push_back(SolveRecord{curve ? static_cast<int>(curve->size()) : 0, dynamic, st.converged, false,
                              st.newton_iterations, st.line_search_steps, st.residual, st.wall_s});
  }
  // Analytic sensitivities (options.sensitivities): the exact Hessian's
  // Cholesky factor, whether the mount searched for zero force, and the
  // mount gauge's d X_B / d ln θ per family.
  LinearSolver sensitivity_solver{[] {
    LinearSolverOptions o;
    o.kind = LinearSolverKind::Cholesky;
    return o;
  }()};
  bool mount_searched = false;
  double mount_force = 0;  // N/m, the reaction where the zero-force search stopped
  std::vector<double> gauge_rate;

  double mean_axis(const std::vector<int>& nodes, const Eigen::VectorXd& c, int ax) const {
    double m = 0;
    for (int n : nodes) m += c[x_index(n) + ax];
    return m / static_cast<double>(nodes.size());
  }

  // Reaction per unit clamp width on clamp B along `ax` (N/m): the force
  // the clamp exerts to hold its DoFs, Σ ∂V/∂x over its nodes.
  double reaction(int ax) const { return reactions()[ax]; }
  // All three components from one assembly.
  std::array<double, 3> reactions() const {
    const Eigen::VectorXd g = sim->assembler().full_gradient(sim->config);
    std::array<double, 3> f{0, 0, 0};
    for (int n : clamp_b)
      for (int ax = 0; ax < 3; ++ax) f[ax] += g[x_index(n) + ax];
    for (double& v : f) v /= width;
    return f;
  }

  void set_reference() {
    mount = sim->config;
    gauge = mean_axis(clamp_b, mount, axis) - mean_axis(clamp_a, mount, axis);
    const double a0 = mean_axis(clamp_a, mount, axis);
    weight.assign(model.layout.num_nodes(), 0.0);
    for (int n = 0; n < model.layout.num_nodes(); ++n)
      weight[n] = std::clamp((mount[x_index(n) + axis] - a0) / gauge, 0.0, 1.0);
  }



  // Lets a clamp go (its prescribed DoFs become free, the swatch at rest),
  // settles the swatch statically and grips the clamp again where it came
  // to rest; the new state is the reference. `what` names the failure.
  // With `frictionless`, friction holds nothing during the settle (μ = 0 in
  // a consistent solve) and every anchor ends where its arc coordinate does:
  // the reference is the swatch's elastic rest, not a friction-held state.
  void settle_with_free(const std::vector<int>& clamp, const std::string& what, bool frictionless = false) {
    free(clamp);
    sim->options().static_max_iterations = 2000;
    bool converged = false;
    {
      // μ and the friction scheme come back on every exit.
      struct Restore {
        Material& material;
        SimulatorOptions& options;
        const double mu = material.friction_coefficient;
        const bool consistent = options.consistent_friction;
        ~Restore() {
          material.friction_coefficient = mu;
          options.consistent_friction = consistent;
        }
      } restore{model.material, sim->options()};
      if (frictionless && model.friction) {
        model.material.friction_coefficient = 0;
        sim->options().consistent_friction = true;
      }
      const StepStats st = sim->solve_static();
      count(st, false);
      converged = st.converged;
    }
    if (!converged) throw NumericalError(what);
    sim->options().static_max_iterations = options.max_newton;
    model.layout.prescribe_nodes(clamp);
    sim->layout_changed();
    set_reference();
  }
  // Makes a clamp's prescribed DoFs free, with the swatch at rest.
  void free(const std::vector<int>& clamp) {
    for (int node : clamp)
      for (int k = 0; k < kNodeStride; ++k)
        if (model.layout.kind(kNodeStride * node + k) == DofKind::Prescribed)
          model.layout.release(kNodeStride * node + k);
    sim->layout_changed();
    sim->velocity.setZero();
  }

  // Static stages kept for later runs (StaticPrefixCache): the cache and
  // this run's key; no reuse when either is unset.
  StaticPrefixCache* prefixes = nullptr;
  std::string prefix_key;
  // Puts back the state an earlier run with the same key had at the end of
  // `stage`, with the result so far; false when none is kept.
  bool recall(const std::string& stage, ProtocolResult& r) {
    if (!prefixes || prefix_key.empty()) return false;
    const auto e = prefixes->find(prefix_key + "\n[stage]\n" + stage);
    if (!e) return false;
    sim->restore(e->state);
    mount = e->mount;
    gauge = e->gauge;
    weight = e->weight;
    mount_searched = e->mount_searched;
    mount_force = e->mount_force;
    sim->options().static_max_iterations = options.max_newton;  // as the stage left it
    r.curve = e->curve;
    r.term_energy = e->term_energy;
    r.extra_columns = e->extra_columns;
    r.frames = e->frames;
    r.load_steps = e->load_steps;
    log = e->solves;
    for (SolveRecord& s : log) s.restored = true;
    return true;
  }
  // Keeps the state at the end of `stage` for later runs with the same key.
  void keep(const std::string& stage, const ProtocolResult& r) const {
    if (!prefixes || prefix_key.empty()) return;
    auto e = std::make_shared<StaticPrefixCache::Entry>();
    e->state = sim->snapshot();
    e->mount = mount;
    e->gauge = gauge;
    e->weight = weight;
    e->mount_searched = mount_searched;
    e->mount_force = mount_force;
    e->curve = r.curve;
    e->term_energy = r.term_energy;
    e->extra_columns = r.extra_columns;
    e->frames = r.frames;
    e->load_steps = r.load_steps;
    e->solves = log;
    prefixes->store(prefix_key + "\n[stage]\n" + stage, std::move(e));
  }

  // Strain of clamp B relative to the mount.
  double strain_b() const {
    return (mean_axis(clamp_b, sim->config, axis) - mean_axis(clamp_b, mount, axis)) / gauge;
  }
};

// A one-parameter load path: `place(p, config)` puts the prescribed DoFs
// where parameter p wants them; `predict(p0, p1, config)` moves the free
// nodes by the path's affine guess (quasi-static warm start).
struct Path {
  std::function<void(double, Eigen::VectorXd&)> place;
  std::function<void(double, double, Eigen::VectorXd&)> predict;
};

// Tangent (first-order continuation) prediction: the prescribed DoFs of
// `c` move to those of `placed`, d = placed − c on them, and the free DoFs
// by dq_f = −H_ff⁻¹ (H d)_f, the equilibrium's own first-order motion (H the
// exact Hessian at c, an equilibrium). False, and `c` unchanged, where H is
// not positive definite (a snap: no unique tangent) or the solve fails.
bool tangent_predict(Rig& rig, const Eigen::VectorXd& placed, Eigen::VectorXd& c) {
  Assembler& a = rig.sim->assembler();
  const DofLayout& layout = rig.model.layout;
  a.assemble(c, Need::Hessian, nullptr, false);
  if (!rig.sensitivity_solver.factorize(a.hessian())) return false;
  Eigen::VectorXd d = Eigen::VectorXd::Zero(c.size());
  for (int i = 0; i < layout.full_size(); ++i)
    if (layout.kind(i) == DofKind::Prescribed) d[i] = placed[i] - c[i];
  Eigen::VectorXd dq;
  if (!rig.sensitivity_solver.solve(layout.gather(a.full_hessian_product(c, d)), dq) || !dq.allFinite())
    return false;
  Eigen::VectorXd q = layout.gather(c) - dq;
  c = placed;
  layout.scatter(q, c);
  return true;
}

std::atomic<bool> g_stop_requested{false};
static_assert(std::atomic<bool>::is_always_lock_free, "request_protocol_stop must be async-signal-safe");

class Driver {
 public:
  // static_only: quasi-static even in a dynamic protocol (the mount).
  Driver(Rig& rig, Path path, double p0, bool static_only = false)
      : rig_(rig), path_(std::move(path)), p_(p0), static_only_(static_only) {}
  double p() const { return p_; }
  void reset(double p) { p_ = p; }
  std::string failure;

  // Moves the path parameter to `target`, halving the increment when a
  // solve fails. Returns false (config at the last converged state) when
  // even the smallest increment fails.
  bool advance_to(double target) {
    double step = target - p_;
    int halvings = 0;
    while (p_ != target) {
      if (protocol_stop_requested()) {
        failure = "interrupted";
        return false;
      }
      const double next = std::abs(target - p_) <= std::abs(step) * (1 + 1e-12) ? target : p_ + step;
      const Simulator::Snapshot saved = rig_.sim->snapshot();
      bool ok = false;
      if (rig_.options.rate && !static_only_) {
        ok = dynamic_move(next);
      } else {
        // The tangent guess first (predictor = "tangent"); where it is not
        // available, or its solve fails (a nearly singular Hessian before a
        // snap predicts too far), the affine one, before the step is halved.
        bool tangent = false;
        if (rig_.options.predictor == "tangent") {
          Eigen::VectorXd placed = rig_.sim->config;
          path_.place(next, placed);
          tangent = tangent_predict(rig_, placed, rig_.sim->config);
        }
        for (int attempt = 0; attempt < 2 && !ok; ++attempt) {
          if (attempt == 1) {
            if (!tangent) break;
            rig_.sim->restore(saved);
            tangent = false;
          }
          if (!tangent) {
            if (path_.predict) path_.predict(p_, next, rig_.sim->config);
            path_.place(next, rig_.sim->config);
          }
          const StepStats st = rig_.sim->solve_static();
          rig_.count(st, false);
          ok = st.converged && rig_.sim->config.allFinite();
          if (!ok) failure = "static solve did not converge (residual " + std::to_string(st.residual) + ")";
        }
      }
      if (ok) {
        p_ = next;
        continue;
      }
      // From the same state, positions, velocities and anchors (a failed
      // static solve has rolled back itself; a dynamic move has not).
      rig_.sim->restore(saved);
      ++rig_.failed;
      if (++halvings > rig_.options.max_halvings) return false;
      step /= 2;
    }
    return true;
  }

 private:
  // Dynamic: the prescribed DoFs move at constant velocity to their place
  // at `next`, at the protocol's rate (path units per second).
  bool dynamic_move(double next) {
    Simulator& sim = *rig_.sim;
    const double duration = std::abs(next - p_) / *rig_.options.rate;
    Eigen::VectorXd target = sim.config;
    path_.place(next, target);
    const DofLayout& layout = rig_.model.layout;
    for (int i = 0; i < layout.full_size(); ++i)
      if (layout.kind(i) == DofKind::Prescribed) sim.velocity[i] = (target[i] - sim.config[i]) / duration;
    try {
      double left = duration;
      while (left > 1e-12 * duration) {
        const double saved = sim.options().time_step;
        sim.options().time_step = std::min(saved, left);
        const double t0 = sim.time;
        const StepStats st = sim.step();
        sim.options().time_step = saved;
        rig_.count(st, true);
        left -= sim.time - t0;
      }
    } catch (const NumericalError& e) {
      failure = e.what();
      return false;
    }
    // Land exactly on the path and stop the clamps.
    for (int i = 0; i < layout.full_size(); ++i)
      if (layout.kind(i) == DofKind::Prescribed) {
        sim.config[i] = target[i];
        sim.velocity[i] = 0;
      }
    return sim.config.allFinite();
  }

  Rig& rig_;
  Path path_;
  double p_;
  bool static_only_ = false;
};

// Clamp B moved along the pull axis by p·gauge (p = strain).
Path stretch_path(Rig& rig) {
  Path path;
  path.place = [&rig](double p, Eigen::VectorXd& c) {
    for (int n : rig.clamp_b)
      for (int d = 0; d < 3; ++d) c[x_index(n) + d] = rig.mount[x_index(n) + d];
    for (int n : rig.clamp_b) c[x_index(n) + rig.axis] += p * rig.gauge;
    for (int n : rig.clamp_a)
      for (int d = 0; d < 3; ++d) c[x_index(n) + d] = rig.mount[x_index(n) + d];
  };
  path.predict = [&rig](double p0, double p1, Eigen::VectorXd& c) {
    const double dx = (p1 - p0) * rig.gauge;
    for (int n = 0; n < rig.model.layout.num_nodes(); ++n) c[x_index(n) + rig.axis] += rig.weight[n] * dx;
  };
  return path;
}

// Implicit-function sensitivities of clamp B's reaction R at the current
// equilibrium (free DoFs f, clamp-B pull entries b, e = 1 on them):
//   dR/dX     = (eᵀ(H e)_b − (H e)_f · λ) / w,  H_ff λ = (H e)_f,
//   dR/d ln θ = (Σ_b G_b − G_f · λ) / w,       G = ∂∇V/∂ ln θ = ∇V_family,
// exact because the family's energy is linear in θ (k_b, k_w, Y). H is the
// exact Hessian over the free DoFs; it must be positive definite (a strict
// minimum), else NumericalError.
struct LocalSensitivity {
  double stiffness = 0;             // dR/dX, N/m per m
  std::vector<double> force_rate;   // dR/d ln θ per family, N/m
};

LocalSensitivity local_sensitivity(Rig& rig) {
  Simulator& sim = *rig.sim;
  Assembler& a = sim.assembler();
  const DofLayout& layout = rig.model.layout;
  const Eigen::VectorXd& x = sim.config;
  a.assemble(x, Need::Hessian, nullptr, false);  // the exact Hessian only
  if (!rig.sensitivity_solver.factorize(a.hessian()))
    throw NumericalError("analytic sensitivities: the exact Hessian is not positive definite at strain " +
                         std::to_string(rig.strain_b()) + " (the equilibrium is not a strict minimum)");
  Eigen::VectorXd e = Eigen::VectorXd::Zero(x.size());
  for (int n : rig.clamp_b) e[x_index(n) + rig.axis] = 1.0;
  const Eigen::VectorXd He = a.full_hessian_product(x, e);
  const Eigen::VectorXd He_f = layout.gather(He);
  Eigen::VectorXd lambda;
  if (!rig.sensitivity_solver.solve(He_f, lambda) || !lambda.allFinite())
    throw NumericalError("analytic sensitivities: the adjoint solve failed at strain " +
                         std::to_string(rig.strain_b()));
  auto on_b = [&](const Eigen::VectorXd& full) {
    double sum = 0;
    for (int n : rig.clamp_b) sum += full[x_index(n) + rig.axis];
    return sum;
  };
  LocalSensitivity out;
  out.stiffness = (on_b(He) - He_f.dot(lambda)) / rig.width;
  for (const std::string& family : rig.options.sensitivities) {
    const Eigen::VectorXd G = a.full_gradient(x, [&family](const std::string& name) { return name == family; });
    out.force_rate.push_back((on_b(G) - layout.gather(G).dot(lambda)) / rig.width);
  }
  return out;
}

// d y / d ln θ of a tensile sample at strain ε: the equilibrium's own rate
// plus the motion of clamp B that keeps ε fixed while the zero-force gauge
// moves, X_B = X_A + gauge (1 + ε).
void add_sensitivity(ProtocolResult& r, Rig& rig, double strain) {
  if (rig.options.sensitivities.empty()) return;
  const LocalSensitivity s = local_sensitivity(rig);
  if (r.sensitivity.empty())
    for (const std::string& family : rig.options.sensitivities) r.sensitivity.emplace_back(family, std::vector<double>());
  for (size_t k = 0; k < s.force_rate.size(); ++k) {
    const double gauge = rig.gauge_rate.empty() ? 0.0 : rig.gauge_rate[k];
    r.sensitivity[k].second.push_back(s.force_rate[k] + s.stiffness * (1 + strain) * gauge);
  }
}

// Loops along the pull between and including the clamps, and their pitch.
int loops_along(const SwatchSpec& spec, const ProtocolOptions& o) {
  return o.direction == Direction::Wale ? spec.courses : spec.wales;
}
double pitch_along(const SwatchSpec& spec, const ProtocolOptions& o) {
  return o.direction == Direction::Wale ? spec.loop_height_m : spec.loop_width_m;
}

// Rows (or columns) of loops each clamp grips: one, except for bending,
// where the clamps grip everything outside a central gauge of gauge_m (KES-FB2
// bends 1 cm), so that any swatch can be bent to the KES curvatures.
// The depth is whole loops, so the free length is rounded to whole loops;
// run_protocol refuses a gauge the swatch cannot give (bend_gauge_range).
int max_clamp_depth(int along) { return std::max(1, (along - 1) / 2); }
int clamp_depth(const SwatchSpec& spec, const ProtocolOptions& o) {
  if (o.kind != ProtocolKind::Bend) return 1;
  // The clamps' inner rows are (along − 2·depth + 1) pitches apart.
  const int along = loops_along(spec, o);
  const double rows = o.bend_gauge_m / pitch_along(spec, o);
  const int depth = static_cast<int>(std::lround((along + 1 - rows) / 2));
  return std::clamp(depth, 1, max_clamp_depth(along));
}

// The free lengths between the bending clamps' inner rows that this swatch
// allows: the deepest clamps leave (along − 2·max_depth + 1) pitches free,
// clamps one row deep (along − 1).
std::pair<double, double> bend_gauge_range(const SwatchSpec& spec, const ProtocolOptions& o) {
  const int along = loops_along(spec, o);
  const double pitch = pitch_along(spec, o);
  return {(along - 2 * max_clamp_depth(along) + 1) * pitch, (along - 1) * pitch};
}

std::unique_ptr<Rig> make_rig(const SwatchSpec& spec, const Material& material, const Effects& effects,
                              const ProtocolOptions& options) {
  auto rig = std::make_unique<Rig>();
  rig->options = options;
  rig->model = build_model(build_swatch(spec), protocol_material(material, options), effects);
  const Topology& t = rig->model.topology();
  rig->axis = options.direction == Direction::Wale ? 1 : 0;
  rig->trans = 1 - rig->axis;
  std::vector<int> la, lb;
  const int depth = clamp_depth(spec, options);
  if (options.direction == Direction::Wale) {
    for (int k = 0; k < depth; ++k)
      for (int w = 0; w < t.wales; ++w) {
        la.push_back(t.loop_index(k, w));
        lb.push_back(t.loop_index(t.courses - 1 - k, w));
      }
    rig->width = t.wales * spec.loop_width_m;
  } else {
    for (int k = 0; k < depth; ++k)
      for (int c = 0; c < t.courses; ++c) {
        la.push_back(t.loop_index(c, k));
        lb.push_back(t.loop_index(c, t.wales - 1 - k));
      }
    rig->width = t.courses * spec.loop_height_m;
  }
  rig->clamp_a = loop_nodes(t, la);
  rig->clamp_b = loop_nodes(t, lb);
  rig->model.layout.prescribe_nodes(rig->clamp_a);
  rig->model.layout.prescribe_nodes(rig->clamp_b);
  SimulatorOptions so;
  so.time_step = options.time_step_s;
  so.anchor_iterations = options.anchor_iterations;
  so.consistent_friction = options.consistent_friction;
  so.newton.tolerance = options.tolerance;
  so.newton.max_iterations = options.max_newton;
  so.newton.force_scale = characteristic_force(rig->model);
  so.newton.projection = parse_projection(options.projection, "protocol", "projection");
  so.newton.exact_below = options.exact_below;
  so.static_expansions = options.max_expansions;
  so.static_max_iterations = 2000;  // the mount solve travels far from the layout
  rig->sim = std::make_unique<Simulator>(rig->model, so);
  rig->sim->layout_changed();
  return rig;
}

constexpr double kMountFlowGrowth = 1.3;  // per step of the mount's relaxation flow

// Mounts the swatch: equilibrium with the clamps at their layout places
// (after the relaxation flow when mount_flow_steps > 0), then clamp B moved
// along the pull axis until its reaction is zero (the gauge length of a
// slack-free, unloaded specimen). Sets the reference.
void mount(Rig& rig, double force_tolerance, const ProtocolProgress& progress) {
  StepStats st;
  {
    // The first solve travels far from the layout: report its iterations
    // (and the flow's) until this block ends, on every exit.
    struct Report {
      Rig& rig;
      ~Report() { rig.sim->options().newton.on_iteration = nullptr; }
    } report{rig};
    if (progress)
      rig.sim->options().newton.on_iteration = [&progress](int it, double residual) {
        progress(0.0, "mounting: Newton iteration " + std::to_string(it) + ", residual " + std::to_string(residual));
      };
    if (rig.options.mount_flow_steps > 0) {
      StepStats flow;
      try {
        flow = rig.sim->relax_flow(rig.options.mount_flow_steps, rig.options.mount_flow_h0_s, kMountFlowGrowth);
      } catch (const NumericalError& e) {
        throw NumericalError(std::string("mounting the swatch: the relaxation flow from the layout failed: ") +
                             e.what());
      }
      rig.count(flow, true);
    }
    st = rig.sim->solve_static();
  }
  rig.count(st, false);
  if (!st.converged)
    throw NumericalError("mounting the swatch: the static solve from the layout did not converge (residual " +
                         std::to_string(st.residual) + " after " + std::to_string(st.newton_iterations) +
                         " Newton iterations)");
  // The zero-force search starts from a state just relaxed from the layout,
  // on a flat energy: its solves keep the mount's iteration limit; the load
  // steps after it get max_newton.
  struct LoadStepLimit {
    Rig& rig;
    ~LoadStepLimit() { rig.sim->options().static_max_iterations = rig.options.max_newton; }
  } load_step_limit{rig};
  rig.set_reference();
  double f0 = rig.reaction(rig.axis);
  if (std::abs(f0) <= force_tolerance) return;
  // Bracket the zero: step towards it by 2 % of the gauge at a time.
  rig.mount_searched = true;
  // A lab mount is static, whatever rate the test then runs at.
  Driver d(rig, stretch_path(rig), 0.0, /*static_only=*/true);
  const double dir = f0 > 0 ? -1.0 : 1.0;
  double p0 = 0, p1 = 0, f1 = f0;
  for (int i = 0; i < 15 && f1 * f0 > 0; ++i) {
    p0 = p1;
    f0 = f1;
    p1 += dir * 0.02;
    if (!d.advance_to(p1)) throw NumericalError("mounting the swatch at zero force: " + d.failure);
    f1 = rig.reaction(rig.axis);
    if (std::abs(f1) <= force_tolerance) {
      rig.set_reference();
      return;
    }
  }
  if (f1 * f0 > 0)
    throw NumericalError("mounting the swatch: no clamp position within 30 % of the layout gauge gives zero force");
  // Secant with bisection safeguard (Illinois).
  for (int i = 0; i < 12; ++i) {
    double p = p1 - f1 * (p1 - p0) / (f1 - f0);
    if (!(p > std::min(p0, p1) && p < std::max(p0, p1))) p = 0.5 * (p0 + p1);
    if (!d.advance_to(p)) throw NumericalError("mounting the swatch at zero force: " + d.failure);
    const double f = rig.reaction(rig.axis);
    if (std::abs(f) <= force_tolerance) break;
    if (f * f1 < 0) {
      p0 = p1;
      f0 = f1;
    } else {
      f0 *= 0.5;
    }
    p1 = p;
    f1 = f;
  }
  rig.set_reference();
  rig.mount_force = rig.reaction(rig.axis);
}

void add_frame(ProtocolResult& r, const Rig& rig, const std::string& label, double x) {
  if (r.options.frames <= 0) return;
  r.frames.push_back(ProtocolFrame{label, x, rig.sim->config});
}

// Appends a curve sample and the energy of every term family at it.
void sample(ProtocolResult& r, Rig& rig, double x, double y, Branch b) {
  r.curve.add(x, y, b);
  add_sensitivity(r, rig, x);
  const EnergyBreakdown e = rig.sim->energy();
  for (const auto& [name, value] : e.terms) {
    auto it = std::find_if(r.term_energy.begin(), r.term_energy.end(),
                           [&](const auto& p) { return p.first == name; });
    if (it == r.term_energy.end()) {
      r.term_energy.emplace_back(name, std::vector<double>(r.curve.size() - 1, 0.0));
      it = r.term_energy.end() - 1;
    }
    it->second.push_back(value);
  }
}

struct Progress {
  ProtocolProgress fn;
  void operator()(double f, const std::string& m) const {
    if (fn) fn(std::clamp(f, 0.0, 1.0), m);
  }
};

// Loads along the stretch path until the reaction reaches `target_force`
// (steps aimed by the tangent so that about load_steps steps span the
// force range, capped at max_strain / load_steps) or the strain reaches
// `max_strain`. Records loading samples in r.curve when `record`. Returns true when the force was
// reached.
bool load_to_force(Rig& rig, Driver& d, double target_force, double max_strain,
                   ProtocolResult& r, const Progress& progress, bool record, bool turn_at_max_strain = false) {
  const int n = rig.options.load_steps;
  // Steps of at most ε_ref / n with ε_ref = max(ε, max_strain / 10) (fine
  // near zero, growing geometrically), and of at most F_target / n in force
  // by the tangent: about n steps on the flat start, at least n/2 on the
  // stiffening part of a J-shaped curve.
  const double dp_floor = max_strain / (10.0 * n * 16);
  double f = rig.reaction(rig.axis), p_prev = d.p(), f_prev = f;
  if (record) sample(r, rig, d.p(), f, Branch::Load);
  while (true) {
    const double slope = d.p() > p_prev ? (f - f_prev) / (d.p() - p_prev) : 0.0;
    const double dp_max = std::max(d.p(), max_strain / 10) / n;
    double dp = dp_max;
    if (slope > 0) {
      dp = std::clamp(target_force / n / slope, dp_floor, dp_max);
      const double remaining = 1.005 * target_force - f;  // aim just past the target
      if (slope * dp > remaining) dp = std::max(remaining / slope, dp_floor);
    }
    double next = std::min(d.p() + dp, max_strain);
    const double p_before = d.p(), f_before = f;
    const Simulator::Snapshot before = rig.sim->snapshot();
    // A step that overshoots the target force by more than 2 % is taken
    // again, shortened by the secant through the overshoot.
    for (int tries = 0;; ++tries) {
      if (!d.advance_to(next)) {
        r.complete = false;
        r.stop_reason = "loading stopped at strain " + std::to_string(d.p()) + " (force " + std::to_string(f) +
                        " N/m): " + d.failure;
        return false;
      }
      f = rig.reaction(rig.axis);
      if (!(f > target_force * 1.02) || tries >= 6 || !(f > f_before)) break;
      const double shorter = p_before + (next - p_before) * std::max(0.1, (target_force - f_before) / (f - f_before));
      rig.sim->restore(before);
      d.reset(p_before);
      next = shorter;
    }
    p_prev = p_before;
    f_prev = f_before;
    ++r.load_steps;
    if (!std::isfinite(f)) {
      r.complete = false;
      r.stop_reason = "the reaction force is not finite at strain " + std::to_string(d.p());
      return false;
    }
    if (record) sample(r, rig, d.p(), f, Branch::Load);
    progress(0.5 * std::max(f / target_force, d.p() / max_strain), "loading");
    if (f >= target_force) return true;
    if (d.p() >= max_strain * (1 - 1e-12)) {
      // A strain-controlled cycle turns here: its turning point, not an
      // incomplete run.
      if (turn_at_max_strain) return true;
      r.complete = false;
      r.stop_reason = "the swatch did not reach the target force " + std::to_string(target_force) +
                      " N/m: the force is " + std::to_string(f) + " N/m at max_strain " +
                      std::to_string(max_strain) + " (raise max_strain or lower max_force_N_per_m)";
      return false;
    }
  }
}

double mean_sliding(const Rig& rig, const Eigen::VectorXd& from) {
  const DofLayout& layout = rig.model.layout;
  double sum = 0;
  int count = 0;
  for (int n = 0; n < layout.num_nodes(); ++n)
    for (int slot = 0; slot < 2; ++slot) {
      const int i = arc_index(n, slot);
      if (!layout.is_dof(i)) continue;
      sum += std::abs(rig.sim->config[i] - from[i]);
      ++count;
    }
  return count ? sum / count : 0.0;
}

// ---- protocols ------------------------------------------------------------

// Unloads from the top of `loading` (a loading branch that reached its
// target) back through its strains in reverse to zero extension, counting
// the steps in r and sampling each on the unload branch when `record`.
// Returns why it stopped, or "" when it got back.
std::string unload_through_loading(Rig& rig, Driver& d, const Curve& loading, ProtocolResult& r,
                                   const Progress& progress, bool record) {
  const double top = d.p();
  for (size_t i = loading.size() - 1; i-- > 0;) {
    if (!d.advance_to(loading.x[i])) return "unloading stopped at strain " + std::to_string(d.p()) + ": " + d.failure;
    ++r.load_steps;
    if (record) sample(r, rig, d.p(), rig.reaction(rig.axis), Branch::Unload);
    progress(0.5 + 0.5 * (top > 0 ? 1 - d.p() / top : 1.0), "unloading");
  }
  return "";
}

void run_tensile(Rig& rig, ProtocolResult& r, const Progress& progress) {
  Driver d(rig, stretch_path(rig), 0.0);
  r.curve.x_name = "strain";
  r.curve.y_name = "force_N_per_m";
  // Preconditioning: the same cycle, loading to F_m and unloading through the
  // loading strains, kept out of the curve.
  const int cycles = rig.options.preconditioning_cycles;
  for (int k = 0; k < cycles; ++k) {
    // No sensitivities for unrecorded cycles; restored on every way out.
    struct Hold {
      std::vector<std::string>& live;
      std::vector<std::string> kept;
      ~Hold() { live.swap(kept); }
    } hold{rig.options.sensitivities, {}};
    hold.live.swap(hold.kept);
    ProtocolResult scratch;
    scratch.options = r.options;
    scratch.options.frames = 0;
    const Progress quiet{[&](double f, const std::string& m) {
      progress((k + f) / (cycles + 1), "preconditioning cycle " + std::to_string(k + 1) + ", " + m);
    }};
    const bool reached = load_to_force(rig, d, rig.options.max_force_N_per_m, rig.options.max_strain, scratch,
                                       quiet, true, rig.options.turn_at_max_strain);
    r.load_steps += scratch.load_steps;
    const std::string failure =
        reached ? unload_through_loading(rig, d, scratch.curve, r, quiet, false) : scratch.stop_reason;
    if (!failure.empty()) {
      r.complete = false;
      r.stop_reason = "preconditioning cycle " + std::to_string(k + 1) + " of " + std::to_string(cycles) + ": " +
                      failure;
      return;
    }
  }
  const Progress recorded{[&](double f, const std::string& m) { progress((cycles + f) / (cycles + 1), m); }};
  add_frame(r, rig, "start", 0.0);
  const bool reached = load_to_force(rig, d, rig.options.max_force_N_per_m, rig.options.max_strain, r,
                                     recorded, true, rig.options.turn_at_max_strain);
  add_frame(r, rig, "extreme", d.p());
  if (!reached || !rig.options.unload) return;
  const Curve loading = r.curve;
  if (const std::string failure = unload_through_loading(rig, d, loading, r, recorded, true); !failure.empty()) {
    r.complete = false;
    r.stop_reason = failure;
  }
  add_frame(r, rig, "end", d.p());
}

// Shear (KES-FB1): pre-tension W normal to the shear, then clamp B moves
// sideways through 0 → +φ → 0 → −φ → 0. With constant_pretension (the lab's
// dead weight) clamp B's normal position is a further unknown: after each
// load step it is corrected by the secant on the normal reaction T until
// |T − W| ≤ max(pretension_tolerance·W, 1e-3 N/m) (at most
// kMaxTensionCorrections corrections; a step still outside is counted in
// `pretension_misses` and the largest |T − W| recorded), and the next step
// starts from the normal position extrapolated along the path (linearly in
// the squared angle, by at most kMaxNormalStep of the separation). Within a
// load step the normal offset moves in proportion to the path parameter, so
// a halved step takes its share of it. Quasi-statically each correction
// re-solves from the step's solution with the anchors as they were before
// the step, so friction still projects once per load step (a correction
// that fails is undone and halved); in a dynamic run (rate) the load step
// is retaken from its start (Simulator::Snapshot) with the corrected place. Without
// constant_pretension the separation reached at pre-tension is held and T
// drifts (the specimen lengthens by 1/cos φ − 1).
constexpr int kMaxTensionCorrections = 8;
constexpr double kMaxNormalStep = 0.02;  // of the separation, per correction or extrapolation

void run_shear(Rig& rig, ProtocolResult& r, const Progress& progress) {
  const double W = rig.options.pretension_N_per_m;
  if (W > 0) {
    // Hung on statically, as the lab's weight is, whatever rate the shear
    // then runs at (at a rate in deg/s the stretch would run at that many
    // strain/s, and its viscous forces would make the tension).
    Driver pre(rig, stretch_path(rig), 0.0, /*static_only=*/true);
    if (!load_to_force(rig, pre, W, rig.options.max_strain, r, {}, false)) {
      r.stop_reason = "pre-tension: " + r.stop_reason;
      return;
    }
  }
  const Eigen::VectorXd base = rig.sim->config;
  const double sep = rig.mean_axis(rig.clamp_b, base, rig.axis) - rig.mean_axis(rig.clamp_a, base, rig.axis);
  const double a0 = rig.mean_axis(rig.clamp_a, base, rig.axis);
  const double b0 = rig.mean_axis(rig.clamp_b, base, rig.axis);
  std::vector<double> w(rig.model.layout.num_nodes());
  for (int n = 0; n < rig.model.layout.num_nodes(); ++n)
    w[n] = std::clamp((base[x_index(n) + rig.axis] - a0) / sep, 0.0, 1.0);
  const double deg = M_PI / 180;
  // Clamp B's normal offset from its pre-tensioned place (m): `normal` at
  // the end of the current load step, `from_normal` at its start (path
  // parameter from_p; to_p its end). In between it moves with p.
  double normal = 0, from_normal = 0, from_p = 0, to_p = 0;
  auto offset = [&normal, &from_normal, &from_p, &to_p](double p) {
    if (to_p == from_p) return normal;
    return from_normal + (normal - from_normal) * std::clamp((p - from_p) / (to_p - from_p), 0.0, 1.0);
  };
  Path path;
  path.place = [&rig, &offset, base, sep, deg](double p, Eigen::VectorXd& c) {
    // Clamp A stays where it grips (the prediction below moves every node).
    for (int n : rig.clamp_a)
      for (int k = 0; k < 3; ++k) c[x_index(n) + k] = base[x_index(n) + k];
    const double along = offset(p);
    for (int n : rig.clamp_b) {
      for (int k = 0; k < 3; ++k) c[x_index(n) + k] = base[x_index(n) + k];
      c[x_index(n) + rig.trans] += sep * std::tan(p * deg);
      c[x_index(n) + rig.axis] += along;
    }
  };
  // Every node moves by its position between the clamps: sideways with the
  // shear, and along the axis with clamp B's normal offset (from where
  // clamp B is in `c`).
  path.predict = [&rig, &offset, w, sep, deg, b0](double p0, double p1, Eigen::VectorXd& c) {
    const double dx = sep * (std::tan(p1 * deg) - std::tan(p0 * deg));
    const double dn = b0 + offset(p1) - rig.mean_axis(rig.clamp_b, c, rig.axis);
    for (int n = 0; n < rig.model.layout.num_nodes(); ++n) {
      c[x_index(n) + rig.trans] += w[n] * dx;
      c[x_index(n) + rig.axis] += w[n] * dn;
    }
  };
  Driver d(rig, path, 0.0);
  const bool hold = rig.options.constant_pretension;
  const bool dynamic = rig.options.rate.has_value();
  const double tol = std::max(rig.options.pretension_tolerance * W, 1e-3);
  const double max_dn = kMaxNormalStep * std::abs(sep);
  // dT/d(normal), N/m per m: the exact tangent at the pre-tensioned state,
  // then the secant of each correction.
  double k = 0;
  if (hold) {
    try {
      k = local_sensitivity(rig).stiffness;
    } catch (const NumericalError&) {
      k = 0;  // not a strict minimum: the first correction probes
    }
    if (!(k > 0) || !std::isfinite(k)) k = 0;
  }
  std::array<double, 3> reaction = rig.reactions();  // at the current state
  double worst = 0;                                   // largest |T − W| recorded
  // Corrects clamp B's normal place at path parameter p until T ≈ W; the
  // load step started from `start` at `start_p`. False (with d.failure)
  // when a dynamic retake fails.
  auto hold_tension = [&](const Simulator::Snapshot& start, double start_p, double p) -> bool {
    const bool retake = dynamic && start_p != p;
    double dn_limit = max_dn;
    for (int c = 0;; ++c) {
      const double t = reaction[rig.axis];
      if (std::abs(t - W) <= tol) return true;
      if (c == kMaxTensionCorrections) {
        ++r.pretension_misses;
        return true;
      }
      double dn = k > 0 ? (W - t) / k : std::copysign(1e-3 * std::abs(sep), W - t);
      dn = std::clamp(dn, -dn_limit, dn_limit);
      normal += dn;
      ++r.pretension_corrections;
      if (retake) {
        rig.sim->restore(start);
        d.reset(start_p);
        if (!d.advance_to(p)) {
          d.failure = "holding the pre-tension: " + d.failure;
          return false;
        }
      } else {
        const Simulator::Snapshot solved = rig.sim->snapshot();
        rig.sim->set_anchors(start.anchors);
        path.predict(p, p, rig.sim->config);
        path.place(p, rig.sim->config);
        const StepStats st = rig.sim->solve_static();
        rig.count(st, false);
        if (!st.converged || !rig.sim->config.allFinite()) {
          // Undone, and the next correction at most half as far.
          ++rig.failed;
          rig.sim->restore(solved);
          normal -= dn;
          dn_limit = 0.5 * std::abs(dn);
          continue;
        }
      }
      reaction = rig.reactions();
      const double ks = (reaction[rig.axis] - t) / dn;
      if (ks > 0 && std::isfinite(ks)) k = ks;
    }
  };
  r.curve.x_name = "shear_angle_deg";
  r.curve.y_name = "force_N_per_m";
  std::vector<double> normal_force, normal_strain;
  auto record = [&](double p, Branch b) {
    sample(r, rig, p, reaction[rig.trans], b);
    normal_force.push_back(reaction[rig.axis]);
    normal_strain.push_back(normal / sep);
    worst = std::max(worst, std::abs(reaction[rig.axis] - W));
  };
  auto finish = [&] {
    r.extra_columns.emplace_back("normal_force_N_per_m", normal_force);
    r.extra_columns.emplace_back("normal_strain", normal_strain);
    if (hold) r.pretension_max_deviation_N_per_m = worst;
  };
  // The pre-tension stops within 2 % past W: correct it to W first.
  if (hold && !hold_tension(rig.sim->snapshot(), 0.0, 0.0)) {
    r.complete = false;
    r.stop_reason = "pre-tension: " + d.failure;
    return;
  }
  add_frame(r, rig, "start", 0.0);
  record(0.0, Branch::Load);
  const double phi = rig.options.shear_angle_deg;
  const int n = rig.options.load_steps;
  const double legs[4][2] = {{0, phi}, {phi, 0}, {0, -phi}, {-phi, 0}};
  // unload = false: the first loading leg only (what a fit of it needs).
  const int n_legs = rig.options.unload ? 4 : 1;
  double p_last = 0, normal_last = 0;  // the step before, for the extrapolation
  for (int leg = 0; leg < n_legs; ++leg) {
    const Branch b = (leg % 2 == 0) ? Branch::Load : Branch::Unload;
    for (int i = 1; i <= n; ++i) {
      const double p = legs[leg][0] + (legs[leg][1] - legs[leg][0]) * i / n;
      const double p0 = d.p();
      from_p = p0;
      to_p = p;
      from_normal = normal;
      std::optional<Simulator::Snapshot> start;
      if (hold) {
        // Start from the normal place extrapolated along the path, linearly
        // in p²: the specimen comes in as 1 − cos p, even in the angle, so a
        // slope in p itself would send it out on the step across 0°.
        if (p0 * p0 != p_last * p_last)
          normal += std::clamp((normal - normal_last) / (p0 * p0 - p_last * p_last) * (p * p - p0 * p0), -max_dn,
                               max_dn);
        p_last = p0;
        normal_last = from_normal;
        start = rig.sim->snapshot();
      }
      bool ok = d.advance_to(p);
      if (ok) reaction = rig.reactions();
      if (ok && hold) {
        const int misses = r.pretension_misses;
        ok = hold_tension(*start, p0, p);
        // A miss: no trend to extrapolate from this step.
        if (r.pretension_misses > misses) normal_last = normal;
      }
      to_p = from_p;  // the step is done: `normal` holds at p
      if (!ok) {
        r.complete = false;
        r.stop_reason = "shear stopped at " + std::to_string(d.p()) + " deg: " + d.failure;
        finish();
        return;
      }
      ++r.load_steps;
      record(p, b);
      progress((leg + double(i) / n) / n_legs, "shear");
    }
    if (leg == 0) add_frame(r, rig, "extreme", phi);
  }
  if (n_legs == 4) add_frame(r, rig, "end", 0.0);
  finish();
}

// Bending: the free part between the clamps on an arc of constant
// curvature κ in the (axis, z) plane through the mid-surface; each clamp a
// rigid body attached tangentially at its inner edge (KES-FB2 clamps). The
// moment per width is the generalised force conjugate to κ,
// Σ_clamps ∂V/∂x · ∂x/∂κ, divided by the free length between the clamps'
// inner edges and the width (for a uniformly bent strip V = ½ B κ² L w, so
// dV/dκ = M L w).
void run_bend(Rig& rig, ProtocolResult& r, const Progress& progress) {
  const Eigen::VectorXd x0 = rig.sim->config;
  const int ax = rig.axis;
  const int nn = rig.model.layout.num_nodes();
  double s_mid = 0, z_mid = 0;
  for (int n = 0; n < nn; ++n) {
    s_mid += x0[x_index(n) + ax];
    z_mid += x0[x_index(n) + 2];
  }
  s_mid /= nn;
  z_mid /= nn;
  // Inner edge of a clamp: the mean s of its nodes nearest the free part
  // (its innermost row of loops: the last / first `per_row` nodes).
  auto inner_edge = [&](const std::vector<int>& clamp, bool upper) {
    std::vector<double> ss;
    for (int n : clamp) ss.push_back(x0[x_index(n) + ax] - s_mid);
    std::sort(ss.begin(), ss.end());
    const size_t row = 4 * static_cast<size_t>(ax == 1 ? rig.model.topology().wales : rig.model.topology().courses);
    const size_t k = std::min(row, ss.size());
    double m = 0;
    for (size_t i = 0; i < k; ++i) m += upper ? ss[i] : ss[ss.size() - 1 - i];
    return m / static_cast<double>(k);
  };
  const double e_a = inner_edge(rig.clamp_a, false), e_b = inner_edge(rig.clamp_b, true);
  const double gauge = e_b - e_a;
  r.bend_gauge_effective_m = gauge;
  // Point of the arc at arc length s from the mid-point, and d/dκ.
  auto arc = [](double s, double k, double& p, double& q, double& dp, double& dq) {
    const double a = k * s;
    if (std::abs(a) < 1e-4) {  // series in κ
      p = s - k * k * s * s * s / 6;
      q = k * s * s / 2;
      dp = -k * s * s * s / 3;
      dq = s * s / 2 - k * k * s * s * s * s / 8;
      return;
    }
    p = std::sin(a) / k;
    q = (1 - std::cos(a)) / k;
    dp = s * std::cos(a) / k - std::sin(a) / (k * k);
    dq = s * std::sin(a) / k - (1 - std::cos(a)) / (k * k);
  };
  // Map of a point (s, z) attached at arc length e (the point's own s for
  // the free part, the clamp's inner edge for a clamp): arc point at e plus
  // the offset (s − e, z) in the frame (t, n) turned by κe; and d/dκ.
  auto map = [&](double s, double z, double e, double k, double& so, double& zo, double& ds, double& dz) {
    double p, q, dp, dq;
    arc(e, k, p, q, dp, dq);
    const double th = k * e, c = std::cos(th), sn = std::sin(th), off = s - e;
    so = p + off * c - z * sn;
    zo = q + off * sn + z * c;
    // d/dκ of off·t + z·n = e (off·n − z·t), n = (−sin, cos), t = (cos, sin).
    ds = dp + e * (-off * sn - z * c);
    dz = dq + e * (off * c - z * sn);
  };
  std::vector<double> attach(nn);
  for (int n = 0; n < nn; ++n) attach[n] = x0[x_index(n) + ax] - s_mid;
  for (int n : rig.clamp_a) attach[n] = e_a;
  for (int n : rig.clamp_b) attach[n] = e_b;
  auto place_node = [&](int n, double k, Eigen::VectorXd& c) {
    double so, zo, ds, dz;
    map(x0[x_index(n) + ax] - s_mid, x0[x_index(n) + 2] - z_mid, attach[n], k, so, zo, ds, dz);
    c[x_index(n) + ax] = s_mid + so;
    c[x_index(n) + 2] = z_mid + zo;
    c[x_index(n) + 1 - ax] = x0[x_index(n) + 1 - ax];
  };
  Path path;
  path.place = [&](double k, Eigen::VectorXd& c) {
    for (int n : rig.clamp_a) place_node(n, k, c);
    for (int n : rig.clamp_b) place_node(n, k, c);
  };
  path.predict = [&](double k0, double k1, Eigen::VectorXd& c) {
    Eigen::VectorXd a = x0, b = x0;
    for (int n = 0; n < nn; ++n) {
      place_node(n, k0, a);
      place_node(n, k1, b);
    }
    for (int n = 0; n < nn; ++n)
      for (int d = 0; d < 3; ++d) c[x_index(n) + d] += b[x_index(n) + d] - a[x_index(n) + d];
  };
  auto moment = [&](double k) {
    const Eigen::VectorXd g = rig.sim->assembler().full_gradient(rig.sim->config);
    double q = 0;
    for (const auto* clamp : {&rig.clamp_a, &rig.clamp_b})
      for (int n : *clamp) {
        double so, zo, ds, dz;
        map(x0[x_index(n) + ax] - s_mid, x0[x_index(n) + 2] - z_mid, attach[n], k, so, zo, ds, dz);
        q += g[x_index(n) + ax] * ds + g[x_index(n) + 2] * dz;
      }
    return q / (gauge * rig.width);
  };
  Driver d(rig, path, 0.0);
  r.curve.x_name = "curvature_per_m";
  r.curve.y_name = "moment_N_m_per_m";
  add_frame(r, rig, "start", 0.0);
  sample(r, rig, 0.0, moment(0.0), Branch::Load);
  const double kmax = rig.options.max_curvature_per_m;
  const int n = rig.options.load_steps;
  const double legs[4][2] = {{0, kmax}, {kmax, 0}, {0, -kmax}, {-kmax, 0}};
  const int n_legs = rig.options.unload ? 4 : 1;  // as in shear
  for (int leg = 0; leg < n_legs; ++leg) {
    const Branch b = (leg % 2 == 0) ? Branch::Load : Branch::Unload;
    for (int i = 1; i <= n; ++i) {
      const double k = legs[leg][0] + (legs[leg][1] - legs[leg][0]) * i / n;
      if (!d.advance_to(k)) {
        r.complete = false;
        r.stop_reason = "bending stopped at curvature " + std::to_string(d.p()) + " 1/m: " + d.failure;
        return;
      }
      ++r.load_steps;
      sample(r, rig, k, moment(k), b);
      progress((leg + double(i) / n) / n_legs, "bending");
    }
    if (leg == 0) add_frame(r, rig, "extreme", kmax);
  }
  if (n_legs == 4) add_frame(r, rig, "end", 0.0);
}

void run_release(Rig& rig, ProtocolResult& r, const Progress& progress) {
  if (!rig.model.effects.inertia)
    throw ConfigError("--effects", "effects", rig.model.effects.to_string(),
                      "the release protocol recovers dynamically and needs inertia");
  Simulator& sim = *rig.sim;
  // The free reference and the quasi-static stretch: a static stage that an
  // earlier run with the same key may have left (StaticPrefixCache).
  const double target = rig.options.release_strain;
  const int n = rig.options.load_steps;
  if (!rig.recall("release: stretched", r)) {
    // The reference is the free specimen: clamp B released and the swatch
    // relaxed (a knit is slack over a range of lengths, so "zero force" alone
    // does not fix a length), then clamp B gripped again where it came to rest.
    rig.settle_with_free(rig.clamp_b, "release: relaxing the specimen with one clamp free did not converge",
                         /*frictionless=*/true);
    Driver d(rig, stretch_path(rig), 0.0);
    r.curve.x_name = "strain";
    r.curve.y_name = "force_N_per_m";
    add_frame(r, rig, "start", 0.0);
    sample(r, rig, 0.0, rig.reaction(rig.axis), Branch::Load);
    for (int i = 1; i <= n; ++i) {
      if (!d.advance_to(target * i / n)) {
        r.complete = false;
        r.stop_reason = "stretch stopped at strain " + std::to_string(d.p()) + ": " + d.failure;
        return;
      }
      ++r.load_steps;
      sample(r, rig, d.p(), rig.reaction(rig.axis), Branch::Load);
      progress(0.4 * i / n, "stretch");
    }
    rig.keep("release: stretched", r);
  }
  // Hold: dynamic, clamps at rest (friction anchors settle).
  sim.velocity.setZero();
  for (double t = 0; t < rig.options.hold_s - 1e-12;) {
    const double t0 = sim.time;
    rig.count(sim.step(), true);
    t += sim.time - t0;
  }
  add_frame(r, rig, "extreme", target * n / n);  // the stretch's last step (or it returned above)
  // Release clamp B: its DoFs become free; the state right after release is
  // the static equilibrium with the friction anchors where they were.
  rig.free(rig.clamp_b);
  sim.options().project_static_anchors = false;
  sim.options().static_max_iterations = 2000;
  const StepStats st = sim.solve_static();
  rig.count(st, false);
  sim.options().project_static_anchors = true;
  if (!st.converged) {
    r.complete = false;
    r.stop_reason = "the static solve right after release did not converge";
    return;
  }
  ReleaseFigures rel;
  rel.residual_strain_at_release = rig.strain_b();
  rel.recovery.x_name = "time_s";
  rel.recovery.y_name = "strain";
  rel.recovery.add(0.0, rel.residual_strain_at_release);
  add_frame(r, rig, "released", rel.residual_strain_at_release);
  const double t_start = sim.time;
  try {
    while (sim.time - t_start < rig.options.recovery_s - 1e-12) {
      if (protocol_stop_requested()) throw NumericalError("interrupted");
      const double saved = sim.options().time_step;
      sim.options().time_step = std::min(saved, rig.options.recovery_s - (sim.time - t_start));
      const StepStats s = sim.step();
      sim.options().time_step = saved;
      rig.count(s, true);
      rel.recovery.add(sim.time - t_start, rig.strain_b());
      progress(0.4 + 0.6 * (sim.time - t_start) / rig.options.recovery_s, "recovery");
    }
  } catch (const NumericalError& e) {
    r.complete = false;
    r.stop_reason = std::string("recovery stopped: ") + e.what();
  }
  rel.residual_strain_after_recovery = rel.recovery.y.back();
  rel.mean_sliding_m = mean_sliding(rig, rig.mount);
  add_frame(r, rig, "recovered", rel.residual_strain_after_recovery);
  r.release = std::move(rel);
}

// Swing: free decay of a hanging swatch. Clamp B (the +axis end) holds it
// with gravity along −axis (protocol_material); clamp A (the near, lower
// end) is let go, the swatch hangs, clamp A is gripped where it came to
// rest and deflected across the swatch (z) by swing_amplitude_m in
// load_steps static steps, then let go again with the swatch at rest. The
// curve is clamp A's mean deflection from the hanging state against time.
// The motion is mostly a rigid swing about clamp B's grip, so Rayleigh's α·M
// damps it as well as β·K (the bending it takes and the tension's
// geometric stiffness): the tensile rates see α at ~1e-4 of the curve, the
// swing at several per cent, though along one direction with β, which
// another target (a rate) must pin.
void run_swing(Rig& rig, ProtocolResult& r, const Progress& progress) {
  const Effects& fx = rig.model.effects;
  if (!fx.inertia)
    throw ConfigError("--effects", "effects", fx.to_string(), "the swing protocol swings dynamically and needs inertia");
  if (!fx.gravity || !(rig.model.material.gravity_m_per_s2.norm() > 0))
    throw ConfigError("--effects", "effects", fx.to_string(),
                      "the swing protocol hangs the swatch under its weight and needs gravity (and a material "
                      "gravity_m_per_s2 that is not zero)");
  Simulator& sim = *rig.sim;
  // Hang: clamp A let go, static equilibrium under gravity, gripped there
  // (the reference, rig.mount), then deflected: a static stage that an
  // earlier run with the same key may have left (StaticPrefixCache).
  const bool recalled = rig.recall("swing: hung and deflected", r);
  if (!recalled) {
    rig.settle_with_free(rig.clamp_a, "swing: the swatch hanging from clamp B did not reach a static equilibrium");
    add_frame(r, rig, "start", 0.0);
  }
  const Eigen::VectorXd hang = rig.mount;
  const double z0 = rig.mean_axis(rig.clamp_a, hang, 2);
  if (!recalled) {
    // Deflect clamp A across the swatch; the free nodes follow by their
    // position between the clamps (1 at A, 0 at B).
    Path path;
    path.place = [&rig, hang](double p, Eigen::VectorXd& c) {
      // Clamp B stays where it holds the hanging swatch (the prediction below
      // moves every node, the prescribed ones of B included).
      for (int n : rig.clamp_b)
        for (int k = 0; k < 3; ++k) c[x_index(n) + k] = hang[x_index(n) + k];
      for (int n : rig.clamp_a) {
        for (int k = 0; k < 3; ++k) c[x_index(n) + k] = hang[x_index(n) + k];
        c[x_index(n) + 2] += p;
      }
    };
    path.predict = [&rig](double p0, double p1, Eigen::VectorXd& c) {
      for (int n = 0; n < rig.model.layout.num_nodes(); ++n) c[x_index(n) + 2] += (1 - rig.weight[n]) * (p1 - p0);
    };
    Driver d(rig, path, 0.0);
    const int n = rig.options.load_steps;
    const double amplitude = rig.options.swing_amplitude_m;
    for (int i = 1; i <= n; ++i) {
      if (!d.advance_to(amplitude * i / n)) {
        r.complete = false;
        r.stop_reason = "deflection stopped at " + std::to_string(d.p()) + " m: " + d.failure;
        return;
      }
      ++r.load_steps;
      progress(0.2 * i / n, "deflecting");
    }
    add_frame(r, rig, "extreme", 0.0);  // (frames are labelled by the curve's x: time)
    rig.keep("swing: hung and deflected", r);
  }
  // Let go, from rest.
  rig.free(rig.clamp_a);
  r.curve.x_name = "time_s";
  r.curve.y_name = "deflection_m";
  sample(r, rig, 0.0, rig.mean_axis(rig.clamp_a, sim.config, 2) - z0, Branch::Load);
  const double t_start = sim.time;
  try {
    while (sim.time - t_start < rig.options.swing_s - 1e-12) {
      if (protocol_stop_requested()) throw NumericalError("interrupted");
      const double saved = sim.options().time_step;
      sim.options().time_step = std::min(saved, rig.options.swing_s - (sim.time - t_start));
      const StepStats s = sim.step();
      sim.options().time_step = saved;
      rig.count(s, true);
      sample(r, rig, sim.time - t_start, rig.mean_axis(rig.clamp_a, sim.config, 2) - z0, Branch::Load);
      progress(0.2 + 0.8 * (sim.time - t_start) / rig.options.swing_s, "swinging");
    }
  } catch (const NumericalError& e) {
    r.complete = false;
    r.stop_reason = std::string("swing stopped: ") + e.what();
  }
  add_frame(r, rig, "end", sim.time - t_start);
}

}  // namespace

void request_protocol_stop() { g_stop_requested.store(true); }
void clear_protocol_stop() { g_stop_requested.store(false); }
bool protocol_stop_requested() { return g_stop_requested.load(); }

Material protocol_material(const Material& material, const ProtocolOptions& options) {
  Material m = material;
  if (options.kind == ProtocolKind::Relax) return m;  // no rig: the free patch, gravity off
  if (options.kind == ProtocolKind::Swing) {
    // Hanging from clamp B, at the +axis end: gravity along −axis.
    const double g = material.gravity_m_per_s2.norm();
    m.gravity_m_per_s2 = options.direction == Direction::Wale ? Vec3(0, -g, 0) : Vec3(-g, 0, 0);
  } else if (options.horizontal_rig) {
    m.gravity_m_per_s2 = Vec3(0, 0, -material.gravity_m_per_s2.norm());
  }
  return m;
}

std::optional<SizeProblem> relax_size_problem(const SwatchSpec& spec) {
  const int border = RestShapeOptions{}.border, need = 2 * border + 2;
  for (const auto& [key, n] : {std::pair<const char*, int>{"courses", spec.courses}, {"wales", spec.wales}})
    if (n < need)
      return SizeProblem{key, std::to_string(n),
                         "the relax protocol measures the loops inside a border of " + std::to_string(border) +
                             " on every side (a 2 × 2 interior with full 5 × 5 neighbourhoods): the swatch needs "
                             "at least " + std::to_string(need) + " " + key};
  return std::nullopt;
}

void check_protocol_fits_swatch(const SwatchSpec& spec, const ProtocolOptions& options) {
  if (options.kind == ProtocolKind::Relax) {
    if (const auto p = relax_size_problem(spec)) throw ConfigError("swatch", p->key, p->value, p->problem);
    return;
  }
  const int along = loops_along(spec, options);
  if (along < 3)
    throw ConfigError("protocol", "direction", to_string(options.direction),
                      "the swatch needs at least 3 loops along the pull (clamp, free, clamp); it has " +
                          std::to_string(along));
  if (options.kind == ProtocolKind::Bend) {
    // The clamps grip whole rows of loops, so the free length is the
    // requested gauge rounded to the swatch's loops (within one pitch; the
    // one used is recorded, ProtocolResult::bend_gauge_effective_m). A gauge
    // more than a pitch outside what the swatch allows is not rounded but
    // refused: the curve would belong to another specimen.
    const auto [lo, hi] = bend_gauge_range(spec, options);
    const double pitch = pitch_along(spec, options);
    if (options.bend_gauge_m < lo - pitch || options.bend_gauge_m > hi + pitch) {
      char range[400];
      std::snprintf(range, sizeof range,
                    "must be within one loop of the free lengths this %d × %d swatch allows between the "
                    "bending clamps, %.3g to %.3g mm (%d loops of %.3g mm along the %s; the clamps grip whole "
                    "loops)",
                    spec.courses, spec.wales, lo * 1e3, hi * 1e3, along, pitch * 1e3,
                    to_string(options.direction).c_str());
      char value[32];
      std::snprintf(value, sizeof value, "%.6g", options.bend_gauge_m);
      throw ConfigError("protocol", "bend_gauge_m", value, range);
    }
    // The arc between the clamps' centroids must turn by less than π.
    const int depth = clamp_depth(spec, options);
    const double l = (along - 2 * depth + 1) * pitch_along(spec, options);
    if (options.max_curvature_per_m * l > M_PI)
      throw ConfigError("protocol", "max_curvature_per_m", std::to_string(options.max_curvature_per_m),
                        "turns the " + std::to_string(l * 1e3) + " mm between the clamps by more than π; use a "
                        "smaller curvature or a smaller bend_gauge_m");
  }
}

SwatchSpec protocol_swatch_spec(const SwatchSpec& spec, const Material& material, const ProtocolOptions& options) {
  if (!options.compensate || options.kind == ProtocolKind::Relax) return spec;
  const RestShapeResult rs = compensate_rest_shape(spec, material);
  return compensated_spec(spec, rs);
}

ProtocolResult run_protocol(const SwatchSpec& spec_in, const Material& material, const Effects& effects,
                            const ProtocolOptions& options, const ProtocolProgress& progress_fn,
                            ProtocolGuide guide, StaticPrefixCache* prefixes) {
  const auto t0 = Clock::now();
  if (const std::string problem = options.validate(); !problem.empty()) {
    const OptionProblem p = split_option_problem(problem);
    throw ConfigError("protocol", p.key, "", p.problem);
  }
  if (const std::string problem = material.validate(); !problem.empty()) throw InputError("material: " + problem);
  ProtocolResult r;
  r.options = options;
  r.material = material;
  r.effects = effects;
  const Progress progress{progress_fn};
  check_protocol_fits_swatch(spec_in, options);

  if (options.kind == ProtocolKind::Relax) {
    RestShapeOptions ro;
    ro.patch_courses = spec_in.courses;
    ro.patch_wales = spec_in.wales;
    // The patch is the swatch itself (its size checked above).
    ro.tolerance = options.tolerance;
    progress(0.0, "relaxing");
    const RestShapeResult rs = compensate_rest_shape(spec_in, material, ro);
    r.spec = rs.patch_spec;
    RelaxFigures f;
    f.loop_width_m = rs.loop_width_m;
    f.loop_height_m = rs.loop_height_m;
    f.width_shrinkage = rs.width_shrinkage;
    f.height_shrinkage = rs.height_shrinkage;
    f.shape = rs.shape;
    r.relax = f;
    r.effects = scene_effects(Scene::Relax);
    r.newton_iterations = rs.relax_iterations;
    r.load_steps = 1;
    if (options.frames > 0) {
      r.frames.push_back(ProtocolFrame{"start", 0.0, build_swatch(rs.patch_spec).config});
      r.frames.push_back(ProtocolFrame{"end", 1.0, rs.relaxed_config});
    }
    r.wall_s = seconds_since(t0);
    return r;
  }

  if (!options.sensitivities.empty()) {
    // A compensated layout is relaxed with the material: its rest shape
    // depends on k_b, k_w and Y, which the fixed-layout sensitivities omit.
    if (options.compensate)
      throw InputError("analytic sensitivities need a fixed layout (got compensate = true: the layout is rebuilt "
                       "from a patch relaxed with the material)");
    if (options.kind != ProtocolKind::Tensile || options.rate || (effects.friction && effects.sliding))
      throw InputError("analytic sensitivities need a quasi-static tensile run without friction (got " +
                       to_string(options.kind) + (options.rate ? ", dynamic" : "") +
                       (effects.friction && effects.sliding ? ", friction on" : "") + ")");
    for (const std::string& family : options.sensitivities)
      if (family != "bending" && family != "wrapping" && family != "stretch")
        throw InputError("analytic sensitivities: unknown energy family \"" + family +
                         "\" (known: bending, wrapping, stretch)");
  }
  progress(0.0, options.compensate ? "rest-shape compensation" : "mounting");
  r.spec = protocol_swatch_spec(spec_in, material, options);
  auto rig = make_rig(r.spec, material, effects, options);
  rig->curve = &r.curve;
  rig->sim->set_guide(guide.follow, guide.record);
  // Static stages are kept only where a run goes on dynamically (α, β and
  // the rate then matter) and no guide indexes its solves.
  const bool dynamic = options.rate || options.kind == ProtocolKind::Release || options.kind == ProtocolKind::Swing;
  if (prefixes && dynamic && !guide.follow && !guide.record && options.sensitivities.empty()) {
    Material undamped = material;
    undamped.rayleigh_alpha_per_s = 0;
    undamped.rayleigh_beta_s = 0;
    ProtocolOptions any_rate = options;
    any_rate.rate.reset();
    rig->prefixes = prefixes;
    rig->prefix_key = r.spec.to_toml() + undamped.to_toml() + "[effects]\n" + effects.to_string() + "\n" +
                      protocol_options_toml(any_rate);
  }
  // The swing's reference is the hanging state, and clamp B carries the
  // swatch's weight: no zero-force search.
  const double mount_tolerance = options.kind == ProtocolKind::Swing ? std::numeric_limits<double>::infinity()
                                 : options.mount_tolerance_N_per_m > 0
                                     ? options.mount_tolerance_N_per_m
                                     : std::max(1e-3, 2e-3 * options.max_force_N_per_m);
  if (!rig->recall("mount", r)) {
    mount(*rig, mount_tolerance, progress_fn);
    rig->keep("mount", r);
  }
  if (!options.sensitivities.empty() && rig->mount_searched) {
    if (!(std::abs(rig->mount_force) <= mount_tolerance))
      throw NumericalError("analytic sensitivities: the zero-force mount stopped at " +
                           std::to_string(rig->mount_force) + " N/m, above its tolerance " +
                           std::to_string(mount_tolerance) +
                           " N/m (a force that jumps across zero, a snap, or a tolerance out of reach): the gauge has no derivative");
    // The zero-force gauge X_B(θ) solves R(X_B, θ) = 0: dX_B/d ln θ = −R_θ / R_X.
    const LocalSensitivity s = local_sensitivity(*rig);
    for (double f : s.force_rate) rig->gauge_rate.push_back(-f / s.stiffness);
  }
  progress(0.02, "mounted");
  switch (options.kind) {
    case ProtocolKind::Tensile: run_tensile(*rig, r, progress); break;
    case ProtocolKind::Shear: run_shear(*rig, r, progress); break;
    case ProtocolKind::Bend: run_bend(*rig, r, progress); break;
    case ProtocolKind::Release: run_release(*rig, r, progress); break;
    case ProtocolKind::Swing: run_swing(*rig, r, progress); break;
    case ProtocolKind::Relax: break;
  }
  r.newton_iterations = rig->newton;
  r.failed_solves = rig->failed;
  r.solves = std::move(rig->log);
  r.guided_solves = rig->sim->guided_solves();
  r.guide_fallbacks = rig->sim->guide_fallbacks();
  if (r.curve.size() >= 3) {
    try {
      if (options.kind == ProtocolKind::Tensile) r.kes = tensile_figures(r.curve, options.kes);
      if (options.kind == ProtocolKind::Shear) r.kes = shear_figures(r.curve, options.kes);
      if (options.kind == ProtocolKind::Bend) r.kes = bending_figures(r.curve, options.kes);
    } catch (const InputError&) {
      // An incomplete curve may not support its figures; they stay empty.
    }
  }
  if (options.regimes && options.kind == ProtocolKind::Tensile && r.curve.select(Branch::Load).size() >= 9)
    r.regimes = fit_three_regimes(r.curve);
  r.wall_s = seconds_since(t0);
  progress(1.0, "done");
  return r;
}

}  // namespace knitcal
