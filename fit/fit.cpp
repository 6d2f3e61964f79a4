// The fitter: residuals from protocol runs, central-difference Jacobians
// evaluated in parallel, Ceres Levenberg–Marquardt, covariance, checkpoints.
#include "fit/fit.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <deque>
#include <filesystem>
#include <memory>
#include <stdexcept>

#include <Eigen/Dense>
#include <ceres/ceres.h>
#include <ceres/covariance.h>

#include "fit/job_queue.hpp"
#include "sim/errors.hpp"
#include "sim/hdf5_io.hpp"

namespace knitcal {

namespace {

using Clock = std::chrono::steady_clock;

double to_internal(const ParameterSpec& p, double v) { return p.log ? std::log(v) : v; }
double to_natural(const ParameterSpec& p, double t) { return p.log ? std::exp(t) : t; }

Material material_at(const FitProblem& pb, const std::vector<double>& theta) {
  Material m = pb.material;
  for (size_t j = 0; j < pb.parameters.size(); ++j)
    set_parameter(m, pb.parameters[j].id, to_natural(pb.parameters[j], theta[j]));
  return m;
}

// y of a simulated curve at `xs`: linear interpolation inside the sampled
// range, the end segments' slopes outside it. A run that stopped short (too
// stiff for the force headroom, or a failed solve) then gives a residual that
// grows smoothly with the distance to the target rather than NaN.
// With `columns` (per-sample values aligned with c, e.g. d y / d ln θ),
// each column is interpolated with the same weights into `columns_out`.
std::vector<double> sample(Curve c, const std::vector<double>& xs,
                           const std::vector<std::vector<double>>* columns = nullptr,
                           std::vector<std::vector<double>>* columns_out = nullptr) {
  struct Point {
    double x, y;
    size_t index;
  };
  std::vector<Point> pts;
  for (size_t i = 0; i < c.size(); ++i)
    if (std::isfinite(c.x[i]) && std::isfinite(c.y[i])) pts.push_back({c.x[i], c.y[i], i});
  std::stable_sort(pts.begin(), pts.end(), [](auto& a, auto& b) { return a.x < b.x; });
  std::vector<Point> u;
  for (auto& p : pts)
    if (u.empty() || p.x > u.back().x) u.push_back(p);
  std::vector<double> out(xs.size(), 0.0);
  const size_t nc = columns ? columns->size() : 0;
  if (columns_out) columns_out->assign(nc, std::vector<double>(xs.size(), 0.0));
  if (u.empty()) return out;  // nothing simulated: y = 0 (TargetRun::failed says so; never scored)
  for (size_t i = 0; i < xs.size(); ++i) {
    size_t ka = 0, kb = 0;
    double w = 0;  // y = (1 − w) y_a + w y_b
    if (u.size() > 1) {
      size_t k = std::upper_bound(u.begin(), u.end(), xs[i], [](double v, auto& p) { return v < p.x; }) - u.begin();
      k = std::clamp<size_t>(k, 1, u.size() - 1);
      ka = k - 1;
      kb = k;
      w = (xs[i] - u[ka].x) / (u[kb].x - u[ka].x);
    }
    out[i] = u[ka].y + (u[kb].y - u[ka].y) * w;
    for (size_t j = 0; j < nc; ++j) {
      const auto& col = (*columns)[j];
      (*columns_out)[j][i] = col[u[ka].index] + (col[u[kb].index] - col[u[ka].index]) * w;
    }
  }
  return out;
}

// The energy family whose energy is linear in a parameter (analytic
// sensitivities), or "" when there is none.
std::string linear_family(FitParameter p) {
  switch (p) {
    case FitParameter::BendingStiffness: return "bending";
    case FitParameter::WrappingStiffness: return "wrapping";
    case FitParameter::Youngs: return "stretch";
    default: return "";
  }
}

// Whether a parameter enters a target's simulation at all. When it does
// not (damping in a quasi-static run, friction with friction off) its
// Jacobian column for that target is exactly zero and its runs are skipped.
}  // namespace

bool parameter_affects(const TargetSpec& t, FitParameter p) {
  const Effects& e = t.effects;
  switch (p) {
    case FitParameter::BendingStiffness: return e.bending;
    case FitParameter::WrappingStiffness: return e.wrapping;
    case FitParameter::Friction:
    case FitParameter::FrictionStiffness: return e.friction && e.sliding;
    case FitParameter::Alpha:
    case FitParameter::Beta: return e.inertia && e.damping;
    case FitParameter::Youngs: return e.stretch;
  }
  return true;
}

std::string analytic_target_problem(const TargetSpec& t) {
  const ProtocolOptions& o = t.protocol;
  if (o.kind != ProtocolKind::Tensile || o.rate || t.data != CurveData::Force ||
      (t.effects.friction && t.effects.sliding))
    return "target " + t.name + " is not a quasi-static tensile force curve without friction (" +
           to_string(o.kind) + (o.rate ? ", dynamic" : "") +
           (t.effects.friction && t.effects.sliding ? ", friction on" : "") +
           "); analytic sensitivities exist only there; use \"central\"";
  if (o.compensate)
    return "target " + t.name +
           " uses compensate = true: its layout is rebuilt from a patch relaxed with the parameters being "
           "fitted, which the analytic sensitivities (a fixed layout) leave out; use \"central\"";
  return "";
}

std::string analytic_jacobian_problem(const FitProblem& pb) {
  for (const TargetSpec& t : pb.targets) {
    bool any = false;
    for (const ParameterSpec& p : pb.parameters) {
      if (!parameter_affects(t, p.id)) continue;
      any = true;
      if (linear_family(p.id).empty())
        return "parameter " + p.name + " enters target " + t.name +
               " but is not an energy-linear parameter (analytic: k_b, k_w, Y); use \"central\"";
    }
    if (!any) continue;
    if (std::string why = analytic_target_problem(t); !why.empty()) return why;
  }
  return "";
}

namespace {

struct TargetRun {
  std::vector<double> y;
  bool complete = true;
  // The run raised NumericalError (a failed mount or solve) or gave no
  // curve: `y` is then no simulation at all (zero), not a residual to score.
  bool failed = false;
  std::string failure;
  std::vector<std::vector<double>> dy;  // per requested family: d y / d ln θ at the target's x
  std::shared_ptr<const SolveGuide> guide;  // the run's static solves, when recorded
  int guided_solves = 0, guide_fallbacks = 0;
};

TargetRun run_target(const FitProblem& pb, const TargetSpec& t, const Material& m,
                     const std::vector<std::string>& families = {}, const SolveGuide* follow = nullptr,
                     bool record = false, StaticPrefixCache* prefixes = nullptr) {
  TargetRun out;
  Curve c;
  std::vector<std::vector<double>> columns;
  auto recorded = record ? std::make_shared<SolveGuide>() : nullptr;
  try {
    ProtocolOptions options = t.protocol;
    options.sensitivities = families;
    const ProtocolResult r = run_protocol(pb.swatch, m, t.effects, options, {}, ProtocolGuide{follow, recorded.get()}, prefixes);
    out.guided_solves = r.guided_solves;
    out.guide_fallbacks = r.guide_fallbacks;
    out.guide = recorded;
    if (t.data == CurveData::Recovery) {
      if (r.release) c = r.release->recovery;
    } else {
      c = r.curve.select(t.branch);
      // The selected branch's rows of each sensitivity column.
      for (const auto& [family, values] : r.sensitivity) {
        std::vector<double> col;
        for (size_t i = 0; i < r.curve.size(); ++i)
          if (r.curve.branch[i] == t.branch) col.push_back(values[i]);
        columns.push_back(std::move(col));
      }
    }
  } catch (const NumericalError& e) {
    // The mount (or an analytic sensitivity) failed: no curve. The caller
    // must not score this point (Evaluator: the evaluation fails).
    out.failed = true;
    out.failure = e.what();
    out.complete = false;
    columns.clear();
  }
  if (c.empty() && !out.failed) {
    out.failed = true;
    out.failure = "the run gave no curve";
  }
  // Complete: the simulated curve covers the target's range (a tensile run
  // driven to max_strain is "incomplete" to `knitcal run`, but that is the
  // point here).
  if (c.empty()) out.complete = false;
  if (!c.empty()) {
    const double cmax = *std::max_element(c.x.begin(), c.x.end());
    const double tmax = *std::max_element(t.x.begin(), t.x.end());
    if (cmax < tmax * (1 - 1e-6)) out.complete = false;
    // A shear or bend cycle that stopped before its negative leg.
    const double cmin = *std::min_element(c.x.begin(), c.x.end());
    const double tmin = *std::min_element(t.x.begin(), t.x.end());
    if (tmin < 0 && cmin > tmin * (1 - 1e-6)) out.complete = false;
  }
  if (out.failed) out.guide = nullptr;  // no curve: nothing to follow
  if (!families.empty() && columns.size() != families.size()) columns.assign(families.size(), std::vector<double>(c.size(), 0.0));
  out.y = sample(c, t.x, families.empty() ? nullptr : &columns, families.empty() ? nullptr : &out.dy);
  return out;
}

// Runs jobs (material, target) on `threads` threads (fit/job_queue.hpp). A
// job with `after` ≥ 0 waits for that job of the same batch and follows the
// guide it recorded (guided differences: a perturbed run starts once its own
// target's centre is done, while the other thread goes on with other
// targets). Once a centre has failed the point cannot be scored, and the
// perturbed runs not yet started are skipped (failed, "not run").
struct Job {
  Material material;
  int target = 0;
  std::vector<std::string> families;  // analytic sensitivities wanted
  std::shared_ptr<const SolveGuide> follow;  // start the static solves from this run's (may be null)
  bool record = false;                       // record this run's static solves (TargetRun::guide)
  int after = -1;                            // follow this job's recorded guide once it is done
  bool centre = false;                       // the point's own run of its target
};

std::vector<TargetRun> run_all(const FitProblem& pb, const std::vector<Job>& jobs, int threads,
                               std::atomic<int>& counter, StaticPrefixCache* prefixes) {
  std::vector<QueuedJob> queue;
  for (const Job& job : jobs) queue.push_back(QueuedJob{job.after, job.centre});
  std::vector<TargetRun> out(jobs.size());
  // out[after] is complete before `after` counts as done (run_queue's lock).
  const std::vector<JobOutcome> outcome = run_queue(queue, threads, [&](std::size_t i) {
    const Job& job = jobs[i];
    const SolveGuide* follow = job.after >= 0 ? out[job.after].guide.get() : job.follow.get();
    out[i] = run_target(pb, pb.targets[job.target], job.material, job.families, follow, job.record, prefixes);
    ++counter;
    return out[i].failed;
  });
  for (size_t i = 0; i < jobs.size(); ++i)
    if (outcome[i] == JobOutcome::Skipped) {
      out[i].failed = true;
      out[i].complete = false;
      out[i].failure = "not run: a centre run of this point failed";
    }
  return out;
}

// Residuals and Jacobians of the whole problem, cached by parameter vector:
// "k_b=1.5e-08, k_w=0.01": a point in natural units, `digits` significant
// digits, for messages and progress lines.
std::string describe_point(const FitProblem& pb, const std::vector<double>& theta, int digits) {
  std::string s;
  for (size_t j = 0; j < theta.size(); ++j) {
    char v[64];
    std::snprintf(v, sizeof v, "%s%s=%.*g", j ? ", " : "", pb.parameters[j].name.c_str(), digits,
                  to_natural(pb.parameters[j], theta[j]));
    s += v;
  }
  return s;
}

// Ceres asks every one-sample residual block in turn at the same point.
class Evaluator {
 public:
  explicit Evaluator(const FitProblem& pb, std::function<void(const std::string&)> log = {})
      : pb_(pb), log_(std::move(log)) {
    for (const auto& t : pb.targets) {
      offset_.push_back(m_);
      m_ += static_cast<int>(t.x.size());
    }
  }
  int num_residuals() const { return m_; }
  void set_log(std::function<void(const std::string&)> log) { log_ = std::move(log); }
  bool inside(const std::vector<double>& theta) const {
    for (size_t j = 0; j < theta.size(); ++j) {
      const ParameterSpec& ps = pb_.parameters[j];
      if (!(theta[j] >= to_internal(ps, ps.lower) && theta[j] <= to_internal(ps, ps.upper))) return false;
    }
    return true;
  }
  int simulations() const { return simulations_; }
  // Perturbed runs' static solves started from a centre run's states, and
  // those that fell back to their own warm start (guided_differences).
  int guided_solves() const { return guided_solves_; }
  int guide_fallbacks() const { return guide_fallbacks_; }
  int static_stages_restored() const { return prefixes_.hits(); }

  struct Entry {
    std::vector<double> theta;
    Eigen::VectorXd r;
    Eigen::MatrixXd J;  // m × p, empty until asked
    std::vector<int> complete;
    // Per column of a central-difference J: max |forward − backward
    // difference| / max |central difference| (NaN: analytic, one-sided at
    // a bound, or a zero column). A smooth curve gives O(step); a curve
    // that jumps between equilibria within the step gives O(1).
    std::vector<double> roughness;
    // Per row and column: |forward − backward difference| where the
    // roughness was measured (zero elsewhere), so that it can be taken again
    // over the rows that keep their central differences (refine_with_analytic).
    Eigen::MatrixXd gap;
    // Per target: the centre run's static solves (guided_differences), null
    // where not recorded or the run failed.
    std::vector<std::shared_ptr<const SolveGuide>> guides;
    std::shared_ptr<const SolveGuide> guide(int t) const {
      return static_cast<size_t>(t) < guides.size() ? guides[static_cast<size_t>(t)] : nullptr;
    }
    // Rows whose block refine_with_analytic replaced.
    Eigen::Matrix<bool, Eigen::Dynamic, Eigen::Dynamic> analytic_rows;
    // A run at θ itself failed (TargetRun::failed): "target NAME: why" for
    // the first such target, empty when every run at θ succeeded. Such a
    // point has no residuals and is never scored (SampleCost fails).
    std::string failure;
    std::vector<int> failed;  // per target: its run at θ failed
    // Per parameter: 1 when its Jacobian column is unusable (a perturbed run
    // failed on both sides, or on one side with no centre to difference
    // against): the column is zero and the parameter undetermined there.
    std::vector<int> unusable;
    // Per parameter: what happened to its column when a perturbed run
    // failed (a one-sided difference, or unusable); empty otherwise.
    std::vector<std::string> note;
  };

  // Replaces, in the cached entry at θ (which must hold a Jacobian), every
  // block (target, parameter) that analytic sensitivities can give: the
  // target admits them (analytic_target_problem) and the parameter is
  // energy-linear. One run per such target, with the sensitivities. A block
  // keeps its central differences when its run fails, does not retrace the
  // cached residuals (another equilibrium branch: its sensitivities would
  // describe another curve) or gives a non-finite value. Returns, per
  // parameter, where its column now comes from: "analytic", "central",
  // "analytic+central" or "none" (it enters no target). `log` (may be
  // empty) gets one line per target kept central, and a summary.
  std::vector<std::string> refine_with_analytic(const std::vector<double>& theta,
                                                const std::function<void(const std::string&)>& log) {
    const int p = static_cast<int>(pb_.parameters.size());
    const int T = static_cast<int>(pb_.targets.size());
    std::vector<int> analytic(p, 0), central(p, 0);
    std::vector<Job> jobs;
    std::vector<std::vector<int>> columns;  // per job: parameter j → sensitivity column (−1: none)
    const Material m = material_at(pb_, theta);
    for (int t = 0; t < T; ++t) {
      const bool admits = analytic_target_problem(pb_.targets[t]).empty();
      Job job{m, t, {}};
      std::vector<int> col(p, -1);
      for (int j = 0; j < p; ++j) {
        if (!parameter_affects(pb_.targets[t], pb_.parameters[j].id)) continue;
        const std::string family = linear_family(pb_.parameters[j].id);
        if (admits && !family.empty()) {
          col[j] = static_cast<int>(job.families.size());
          job.families.push_back(family);
        } else {
          central[j] = 1;
        }
      }
      if (job.families.empty()) continue;
      jobs.push_back(job);
      columns.push_back(col);
    }
    auto say = [&](const std::string& line) {
      if (log) log(line);
    };
    std::shared_ptr<Entry> e = find(theta);
    std::vector<TargetRun> runs;
    if (!jobs.empty() && e && e->J.rows() == m_ && e->r.size() == m_) {
      // From the centre's own equilibria, so that the run retraces them.
      for (Job& job : jobs) job.follow = e->guide(job.target);
      try {
        runs = run_all(pb_, jobs, pb_.options.threads, simulations_, &prefixes_);
        count_guided(runs);
      } catch (const std::exception& ex) {
        say(std::string("fit: covariance: the sensitivity runs failed (") + ex.what() +
            "); the central differences are kept");
        runs.clear();
      }
    }
    for (size_t k = 0; k < jobs.size(); ++k) {
      const int t = jobs[k].target;
      const TargetSpec& ts = pb_.targets[t];
      const int n = static_cast<int>(ts.x.size());
      std::string why;
      std::vector<std::pair<int, Eigen::VectorXd>> blocks;
      if (runs.size() != jobs.size()) {
        why = "no sensitivity run";
      } else if (!runs[k].complete || runs[k].dy.size() != jobs[k].families.size()) {
        why = "its sensitivity run failed or stopped short";
      } else {
        const Eigen::VectorXd r = residuals_of(t, runs[k]);
        const Eigen::VectorXd cached = e->r.segment(offset_[t], n);
        const double gap = (r - cached).cwiseAbs().maxCoeff();
        if (!(gap <= 1e-6 * std::max(1.0, cached.cwiseAbs().maxCoeff()))) {
          char g[32];
          std::snprintf(g, sizeof g, "%.3g", gap);
          why = std::string("its sensitivity run does not retrace the best point's curve (residuals differ by ") + g +
                ")";
        }
        for (int j = 0; j < p && why.empty(); ++j)
          if (columns[k][j] >= 0) {
            blocks.emplace_back(j, analytic_block(t, j, runs[k].dy[columns[k][j]], theta));
            if (!blocks.back().second.allFinite()) why = "its sensitivities are not finite";
          }
      }
      if (!why.empty()) {
        say("fit: covariance: target " + ts.name + " keeps its central differences: " + why);
        for (int j = 0; j < p; ++j)
          if (columns[k][j] >= 0) central[j] = 1;
        continue;
      }
      if (e->analytic_rows.rows() != m_) e->analytic_rows.setConstant(m_, p, false);
      for (const auto& [j, b] : blocks) {
        e->J.block(offset_[t], j, n, 1) = b;
        e->analytic_rows.block(offset_[t], j, n, 1).setConstant(true);
        analytic[j] = 1;
      }
    }
    std::vector<std::string> source(p);
    for (int j = 0; j < p; ++j)
      source[j] = analytic[j] && central[j] ? "analytic+central"
                  : analytic[j]             ? "analytic"
                  : central[j]              ? "central"
                                            : "none";
    return source;
  }

  // The cached evaluation at θ, or null (runs nothing).
  std::shared_ptr<const Entry> cached(const std::vector<double>& theta) const {
    for (const auto& e : cache_)
      if (e->theta == theta) return e;
    return nullptr;
  }

  std::shared_ptr<const Entry> evaluate(const std::vector<double>& theta, bool jacobian) {
    std::shared_ptr<Entry> e = find(theta);
    const bool need_r = !e;
    const bool need_J = jacobian && (!e || e->J.size() == 0);
    if (!need_r && !need_J) return e;
    if (!e) {
      e = std::make_shared<Entry>();
      e->theta = theta;
    }
    const int p = static_cast<int>(pb_.parameters.size());
    const int T = static_cast<int>(pb_.targets.size());
    if (need_J && pb_.options.jacobian == "analytic") {
      evaluate_analytic(*e, need_r);
      if (need_r) cache_.push_front(e);
      if (cache_.size() > 8) cache_.pop_back();
      return e;
    }
    // One batch: the centre (when not cached) and the two-sided runs.
    std::vector<std::vector<double>> points;
    if (need_r) points.push_back(theta);
    std::vector<double> lo(p), hi(p);
    if (need_J) {
      for (int j = 0; j < p; ++j) {
        const ParameterSpec& ps = pb_.parameters[j];
        const double h = pb_.options.fd_step * (ps.log ? 1.0 : std::max(1.0, std::abs(theta[j])) * 0.1);
        const double tl = to_internal(ps, ps.lower), tu = to_internal(ps, ps.upper);
        // One-sided at a bound: central differences would leave the box.
        hi[j] = std::min(theta[j] + h, tu);
        lo[j] = std::max(theta[j] - h, tl);
        std::vector<double> a = theta, b = theta;
        a[j] = hi[j];
        b[j] = lo[j];
        points.push_back(a);
        points.push_back(b);
      }
    }
    // Jobs: every target at the centre; at the perturbed points only the
    // targets the parameter enters (-1: skipped, an exactly zero column).
    // With guided_differences the centre runs record their static solves
    // and each perturbed run follows its target's centre: the one in this
    // batch (after) or the cached entry's.
    const bool guided = pb_.options.guided_differences;
    std::vector<Job> jobs;
    std::vector<int> job_of(points.size() * T, -1);
    for (size_t k = 0; k < points.size(); ++k) {
      const Material m = material_at(pb_, points[k]);
      const bool centre = need_r && k == 0;
      const int j = centre ? -1 : static_cast<int>((k - (need_r ? 1 : 0)) / 2);
      for (int t = 0; t < T; ++t) {
        if (!centre && !parameter_affects(pb_.targets[t], pb_.parameters[j].id)) continue;
        job_of[k * T + t] = static_cast<int>(jobs.size());
        Job job{m, t, {}, nullptr, centre && guided};
        job.centre = centre;
        if (guided && !centre) {
          if (need_r) job.after = job_of[t];
          else job.follow = e->guide(t);
        }
        jobs.push_back(std::move(job));
      }
    }
    const std::vector<TargetRun> runs = run_all(pb_, jobs, pb_.options.threads, simulations_, &prefixes_);
    if (need_r && guided) {
      e->guides.clear();
      for (int t = 0; t < T; ++t) e->guides.push_back(runs[job_of[t]].guide);
    }
    count_guided(runs);
    // Residuals of target t at point k into r (zero change when skipped).
    auto fill = [&](size_t k, int t, Eigen::VectorXd& r) {
      const TargetSpec& ts = pb_.targets[t];
      const TargetRun& run = runs[job_of[k * T + t]];
      for (size_t i = 0; i < ts.x.size(); ++i) r[offset_[t] + i] = (run.y[i] - ts.y[i]) * ts.weight / ts.scale_at(i);
    };
    auto failed = [&](size_t k, int t) { return runs[job_of[k * T + t]].failed; };
    size_t first = 0;
    if (need_r) {
      e->r.resize(m_);
      e->complete.clear();
      e->failure.clear();
      e->failed.clear();
      for (int t = 0; t < T; ++t) {
        fill(0, t, e->r);
        e->complete.push_back(runs[job_of[t]].complete ? 1 : 0);
        e->failed.push_back(failed(0, t) ? 1 : 0);
        if (failed(0, t) && e->failure.empty())
          e->failure = "target " + pb_.targets[t].name + ": " + runs[job_of[t]].failure;
      }
      first = 1;
      if (!e->failure.empty() && log_) log_("fit: the simulation failed at " + describe(theta) + " (" + e->failure + ")");
    }
    if (need_J) {
      e->J.setZero(m_, p);
      // One pass per column fills both sides and gives J and the roughness.
      // Both sides start from the centre's residuals (a Jacobian-only call
      // has them from the cache), so the rows of targets the parameter does
      // not enter cancel exactly; roughness needs both sides equal (not
      // one-sided at a bound) and every perturbed run of the column to have
      // succeeded. A failed perturbed run leaves its target's rows a
      // one-sided difference from the centre when the other side and the
      // centre succeeded; else the whole column is unusable (zero).
      e->roughness.assign(p, std::numeric_limits<double>::quiet_NaN());
      e->gap.setZero(m_, p);
      e->unusable.assign(p, 0);
      e->note.assign(p, "");
      const bool have_r = e->r.size() == m_;
      for (int j = 0; j < p; ++j) {
        const ParameterSpec& ps = pb_.parameters[j];
        const double hp = hi[j] - theta[j], hm = theta[j] - lo[j];
        const size_t kh = first + 2 * j, kl = kh + 1;
        Eigen::VectorXd a = have_r ? e->r : Eigen::VectorXd::Zero(m_), b = a;
        Eigen::VectorXd col = Eigen::VectorXd::Zero(m_);
        bool two_sided = true;
        std::string note;
        for (int t = 0; t < T && !e->unusable[j]; ++t) {
          if (job_of[kh * T + t] < 0) continue;
          const bool fh = failed(kh, t), fl = failed(kl, t);
          const int o = offset_[t], n = static_cast<int>(pb_.targets[t].x.size());
          const bool centre_ok = have_r && !(t < static_cast<int>(e->failed.size()) && e->failed[t]);
          if (!fh) fill(kh, t, a);
          if (!fl) fill(kl, t, b);
          if (!fh && !fl) {
            col.segment(o, n) = (a.segment(o, n) - b.segment(o, n)) / (hi[j] - lo[j]);
            continue;
          }
          two_sided = false;
          const TargetRun& bad = runs[job_of[(fh ? kh : kl) * T + t]];
          const std::string side = ps.name + (fh ? " + " : " - ") + "step";
          if (fh != fl && centre_ok && (fh ? hm > 0 : hp > 0)) {
            col.segment(o, n) = fh ? Eigen::VectorXd((e->r.segment(o, n) - b.segment(o, n)) / hm)
                                   : Eigen::VectorXd((a.segment(o, n) - e->r.segment(o, n)) / hp);
            note += (note.empty() ? "" : "; ") + std::string("target ") + pb_.targets[t].name + ": the run at " +
                    side + " failed (" + bad.failure + "), one-sided difference from the centre";
          } else {
            e->unusable[j] = 1;
            note = "target " + pb_.targets[t].name + ": the run" + (fh && fl ? "s on both sides" : " at " + side) +
                   " failed (" + bad.failure + ")" + (fh && fl ? "" : " and there is no other side to difference") +
                   ": the column is unusable (zero), " + ps.name + " undetermined here";
          }
        }
        e->note[j] = note;
        if (e->unusable[j]) continue;  // J.col(j) stays zero
        e->J.col(j) = col;
        if (!two_sided || !have_r || !(hp > 0 && hm > 0) || std::abs(hp - hm) > 1e-12 * std::max(hp, hm)) continue;
        const double central = e->J.col(j).cwiseAbs().maxCoeff();
        e->gap.col(j) = ((a - e->r) / hp - (e->r - b) / hm).cwiseAbs();
        if (central > 0) e->roughness[j] = e->gap.col(j).maxCoeff() / central;
      }
      // (A failed centre was reported above; its perturbed runs were not run.)
      if (log_ && e->failure.empty())
        for (int j = 0; j < p; ++j)
          if (!e->note[j].empty()) log_("fit: Jacobian at " + describe(theta) + ", column " + pb_.parameters[j].name + ": " + e->note[j]);
    }
    if (need_r) cache_.push_front(e);  // (a cached entry is at the front already)
    if (cache_.size() > 8) cache_.pop_back();
    return e;
  }

 private:
  // Adds the runs' guided solves and fallbacks to the totals (a run with
  // no guide to follow has none).
  void count_guided(const std::vector<TargetRun>& runs) {
    for (const TargetRun& run : runs) {
      guided_solves_ += run.guided_solves;
      guide_fallbacks_ += run.guide_fallbacks;
    }
  }

  // Residuals and Jacobian from one run per target at θ, each with the
  // analytic sensitivities of the parameters that enter it (the problem
  // was checked by analytic_jacobian_problem when the file was read).
  // Target t's scaled residuals from one run.
  Eigen::VectorXd residuals_of(int t, const TargetRun& run) const {
    const TargetSpec& ts = pb_.targets[t];
    Eigen::VectorXd r(ts.x.size());
    for (size_t i = 0; i < ts.x.size(); ++i) r[i] = (run.y[i] - ts.y[i]) * ts.weight / ts.scale_at(i);
    return r;
  }

  // Target t's rows of Jacobian column j from a sensitivity column dy
  // (d y / d ln θ_j at the target's x).
  Eigen::VectorXd analytic_block(int t, int j, const std::vector<double>& dy, const std::vector<double>& theta) const {
    const TargetSpec& ts = pb_.targets[t];
    const ParameterSpec& ps = pb_.parameters[j];
    // d/dθ of the internal parameter: ln θ, or θ itself for a linear one.
    const double chain = ps.log ? 1.0 : 1.0 / to_natural(ps, theta[j]);
    Eigen::VectorXd b(ts.x.size());
    for (size_t i = 0; i < ts.x.size(); ++i) b[i] = dy[i] * chain * ts.weight / ts.scale_at(i);
    return b;
  }

  void evaluate_analytic(Entry& e, bool need_r) {
    const int p = static_cast<int>(pb_.parameters.size());
    const int T = static_cast<int>(pb_.targets.size());
    const Material m = material_at(pb_, e.theta);
    std::vector<Job> jobs;
    std::vector<std::vector<int>> column_of(T);  // per target: parameter j → sensitivity column (−1: none)
    for (int t = 0; t < T; ++t) {
      Job job{m, t, {}};
      column_of[t].assign(p, -1);
      for (int j = 0; j < p; ++j)
        if (parameter_affects(pb_.targets[t], pb_.parameters[j].id)) {
          column_of[t][j] = static_cast<int>(job.families.size());
          job.families.push_back(linear_family(pb_.parameters[j].id));
        }
      jobs.push_back(job);
    }
    const std::vector<TargetRun> runs = run_all(pb_, jobs, pb_.options.threads, simulations_, &prefixes_);
    if (need_r) {
      e.r.resize(m_);
      e.complete.clear();
      e.failure.clear();
      e.failed.clear();
    }
    e.J.setZero(m_, p);
    e.unusable.assign(p, 0);
    e.note.assign(p, "");
    for (int t = 0; t < T; ++t) {
      const TargetRun& run = runs[t];
      const int n = static_cast<int>(pb_.targets[t].x.size());
      if (need_r) e.r.segment(offset_[t], n) = residuals_of(t, run);
      for (int j = 0; j < p; ++j) {
        const int c = column_of[t][j];
        if (c >= 0 && !run.dy.empty()) e.J.block(offset_[t], j, n, 1) = analytic_block(t, j, run.dy[c], e.theta);
      }
      if (need_r) {
        e.complete.push_back(run.complete ? 1 : 0);
        e.failed.push_back(run.failed ? 1 : 0);
        if (run.failed && e.failure.empty()) e.failure = "target " + pb_.targets[t].name + ": " + run.failure;
      } else if (run.failed) {
        // The centre succeeded before (cached) but its sensitivity run
        // failed (e.g. a Hessian not positive definite): no derivatives.
        for (int j = 0; j < p; ++j)
          if (column_of[t][j] >= 0) {
            e.unusable[j] = 1;
            e.J.col(j).setZero();
            e.note[j] = "target " + pb_.targets[t].name + ": the sensitivity run failed (" + run.failure +
                        "): the column is unusable (zero), " + pb_.parameters[j].name + " undetermined here";
          }
      }
    }
    if (need_r && !e.failure.empty() && log_)
      log_("fit: the simulation failed at " + describe(e.theta) + " (" + e.failure + ")");
  }

  std::shared_ptr<Entry> find(const std::vector<double>& theta) {
    // Most recently used first; a hit moves to the front.
    for (auto it = cache_.begin(); it != cache_.end(); ++it)
      if ((*it)->theta == theta) {
        auto e = *it;
        cache_.erase(it);
        cache_.push_front(e);
        return e;
      }
    return nullptr;
  }

  std::string describe(const std::vector<double>& theta) const { return describe_point(pb_, theta, 6); }

  const FitProblem& pb_;
  std::function<void(const std::string&)> log_;
  int m_ = 0;
  std::vector<int> offset_;
  std::deque<std::shared_ptr<Entry>> cache_;
  std::atomic<int> simulations_{0};
  int guided_solves_ = 0, guide_fallbacks_ = 0;
  // The static stages of dynamic targets (the mount; release's stretch,
  // swing's hang), reused by runs that differ only in α, β or the rate.
  StaticPrefixCache prefixes_;
};

// One residual (one target sample) as a Ceres block over every parameter
// (one block of size 1 each): per-sample blocks let a robust loss act on
// single outliers rather than on a target's whole sum.
class SampleCost : public ceres::CostFunction {
 public:
  SampleCost(Evaluator& ev, int index, int p) : ev_(ev), index_(index), p_(p) {
    set_num_residuals(1);
    for (int j = 0; j < p; ++j) mutable_parameter_block_sizes()->push_back(1);
  }
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    std::vector<double> theta(p_);
    for (int j = 0; j < p_; ++j) theta[j] = parameters[j][0];
    if (!ev_.inside(theta)) return false;
    const auto e = ev_.evaluate(theta, jacobians != nullptr);
    // A failed simulation at θ has no residuals: the evaluation fails, so
    // Ceres rejects the step (and stops at the start point).
    if (!e->failure.empty()) return false;
    residuals[0] = e->r[index_];
    if (!std::isfinite(residuals[0])) return false;
    if (jacobians)
      for (int j = 0; j < p_; ++j)
        if (jacobians[j]) jacobians[j][0] = e->J(index_, j);
    return true;
  }

 private:
  Evaluator& ev_;
  int index_, p_;
};

std::string join_names(const FitProblem& pb) {
  std::string s;
  for (const auto& p : pb.parameters) s += (s.empty() ? "" : ",") + p.name;
  return s;
}

void write_history(h5::File& f, const FitProblem& pb, const std::vector<FitIteration>& h) {
  f.create_group("/history");
  const std::uint64_t n = h.size();
  std::vector<std::int32_t> it, accepted;
  std::vector<double> cost, candidate, wall;
  for (const auto& x : h) {
    it.push_back(x.iteration);
    cost.push_back(x.cost);
    candidate.push_back(x.candidate_cost);
    accepted.push_back(x.accepted ? 1 : 0);
    wall.push_back(x.wall_s);
  }
  f.write("/history/iteration", it, {n});
  f.write("/history/cost", cost, {n});
  f.write("/history/candidate_cost", candidate, {n});
  f.write("/history/accepted", accepted, {n});
  f.write("/history/wall_s", wall, {n}, "s");
  for (size_t j = 0; j < pb.parameters.size(); ++j) {
    std::vector<double> v;
    for (const auto& x : h) v.push_back(x.values[j]);
    f.write("/history/" + pb.parameters[j].name, v, {n});
  }
}

// The parsed problem a checkpoint belongs to, one "key = value" line each:
// the swatch, the start material, every parameter (log flag, bounds,
// start) and every target (protocol options, effects, curve samples as a
// hash, weight, scale). --resume refuses a checkpoint whose lines differ.
std::string toml_number(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}

std::vector<std::pair<std::string, std::string>> problem_signature(const FitProblem& pb) {
  std::vector<std::pair<std::string, std::string>> out;
  const auto num = toml_number;
  auto lines = [&](const std::string& prefix, const std::string& text) {
    std::string section;
    size_t i = 0;
    while (i < text.size()) {
      size_t e = text.find('\n', i);
      if (e == std::string::npos) e = text.size();
      std::string l = text.substr(i, e - i);
      i = e + 1;
      if (l.empty() || l[0] == '#') continue;
      if (l[0] == '[') {
        section = l;
        continue;
      }
      const size_t eq = l.find(" = ");
      if (eq == std::string::npos) out.emplace_back(prefix + section, l);
      else out.emplace_back(prefix + section + " " + l.substr(0, eq), l.substr(eq + 3));
    }
  };
  lines("swatch", pb.swatch.to_toml());
  lines("material", pb.material.to_toml());
  for (size_t j = 0; j < pb.parameters.size(); ++j) {
    const ParameterSpec& p = pb.parameters[j];
    const std::string k = "parameters[" + std::to_string(j) + "].";
    out.emplace_back(k + "name", p.name);
    out.emplace_back(k + "log", p.log ? "true" : "false");
    out.emplace_back(k + "lower", num(p.lower));
    out.emplace_back(k + "upper", num(p.upper));
    out.emplace_back(k + "start", num(p.start));
  }
  for (size_t t = 0; t < pb.targets.size(); ++t) {
    const TargetSpec& ts = pb.targets[t];
    const std::string k = "targets[" + std::to_string(t) + "].";
    out.emplace_back(k + "name", ts.name);
    lines(k + "protocol ", protocol_options_toml(ts.protocol));
    out.emplace_back(k + "effects", ts.effects.to_string());
    out.emplace_back(k + "data", ts.data == CurveData::Recovery ? "recovery" : "force");
    out.emplace_back(k + "branch", ts.branch == Branch::Unload ? "unload" : "load");
    // FNV-1a over the samples' bytes: the same curve, cropped the same way.
    std::uint64_t h = 1469598103934665603ull;
    for (const auto* v : {&ts.x, &ts.y})
      for (double d : *v) {
        unsigned char bytes[sizeof d];
        std::memcpy(bytes, &d, sizeof d);
        for (unsigned char c : bytes) h = (h ^ c) * 1099511628211ull;
      }
    char hash[64];
    std::snprintf(hash, sizeof hash, "%zu samples, hash %016llx", ts.x.size(), static_cast<unsigned long long>(h));
    out.emplace_back(k + "samples", hash);
    out.emplace_back(k + "weight", num(ts.weight));
    out.emplace_back(k + "scale", ts.scale_kind + " " + num(ts.scale));
  }
  return out;
}

std::string signature_text(const std::vector<std::pair<std::string, std::string>>& sig) {
  std::string s;
  for (const auto& [k, v] : sig) s += k + " = " + v + "\n";
  return s;
}

struct Checkpoint {
  std::vector<double> theta;
  std::vector<FitIteration> history;
  double radius = 1e4;
  double wall_s = 0;
  int simulations = 0;
};

void write_checkpoint(const std::string& path, const FitProblem& pb, const Checkpoint& c) {
  h5::File f = h5::File::create(path);
  f.attr("/", "format", "knitcal");
  f.attr("/", "kind", "fit_checkpoint");
  f.attr("/", "fit_file", pb.source);
  f.attr("/", "names", join_names(pb));
  f.attr("/", "trust_region_radius", c.radius);
  f.attr("/", "wall_s", c.wall_s, "s");
  f.attr("/", "simulations", static_cast<std::int64_t>(c.simulations));
  f.attr("/", "signature", signature_text(problem_signature(pb)));
  // Natural units: what the point is, whatever coordinates a fit uses.
  std::vector<double> values;
  for (size_t j = 0; j < c.theta.size(); ++j) values.push_back(to_natural(pb.parameters[j], c.theta[j]));
  f.write("/values", values, {values.size()});
  write_history(f, pb, c.history);
  f.commit();
}

Checkpoint read_checkpoint(const std::string& path, const FitProblem& pb) {
  if (!std::filesystem::exists(path)) throw InputError(path + ": no checkpoint to resume from");
  const h5::File f = h5::File::open(path);
  if (!f.has_attr("/", "kind") || f.read_attr_string("/", "kind") != "fit_checkpoint")
    throw InputError(path + ": not a knitcal fit checkpoint");
  if (f.read_attr_string("/", "names") != join_names(pb))
    throw ConfigError(path, "names", f.read_attr_string("/", "names"),
                      "the checkpoint fits other parameters than " + pb.source + " (" + join_names(pb) + ")");
  // The same problem: a checkpoint of another fit (other bounds, log flags,
  // targets, ...) would continue that fit's path as if it were this one's.
  if (!f.has_attr("/", "signature") || !f.exists("/values"))
    throw ConfigError(path, "signature", "",
                      "the checkpoint does not record which problem it belongs to (written by an older knitcal); "
                      "start " + pb.source + " afresh without --resume");
  {
    std::vector<std::pair<std::string, std::string>> stored;
    const std::string text = f.read_attr_string("/", "signature");
    for (size_t i = 0; i < text.size();) {
      size_t e = text.find('\n', i);
      if (e == std::string::npos) e = text.size();
      const std::string l = text.substr(i, e - i);
      i = e + 1;
      const size_t eq = l.find(" = ");
      if (eq != std::string::npos) stored.emplace_back(l.substr(0, eq), l.substr(eq + 3));
    }
    const auto now = problem_signature(pb);
    for (size_t k = 0; k < std::max(stored.size(), now.size()); ++k) {
      if (k < stored.size() && k < now.size() && stored[k] == now[k]) continue;
      if (k < stored.size() && k < now.size() && stored[k].first == now[k].first)
        throw ConfigError(path, stored[k].first, stored[k].second,
                          "the checkpoint belongs to another fit: " + pb.source + " has " + now[k].first + " = " +
                              now[k].second + "; start afresh without --resume");
      const std::string what = k < stored.size() ? stored[k].first + " = " + stored[k].second : "nothing";
      throw ConfigError(path, k < stored.size() ? stored[k].first : "signature", what,
                        "the checkpoint belongs to another fit: " + pb.source + " has " +
                            (k < now.size() ? now[k].first + " = " + now[k].second : "nothing") +
                            " in its place; start afresh without --resume");
    }
  }
  Checkpoint c;
  const std::vector<double> values = f.read_doubles("/values");
  for (size_t j = 0; j < values.size() && j < pb.parameters.size(); ++j) {
    const ParameterSpec& p = pb.parameters[j];
    // (A point on a bound comes back through exp(ln v) within round-off.)
    const double slack = 1e-12 * std::max(std::abs(p.lower), std::abs(p.upper));
    if (!(values[j] >= p.lower - slack && values[j] <= p.upper + slack))
      throw ConfigError(path, "values", toml_number(values[j]),
                        "the checkpoint's " + p.name + " lies outside " + pb.source + "'s bounds");
    c.theta.push_back(std::clamp(to_internal(p, std::clamp(values[j], p.lower, p.upper)), to_internal(p, p.lower),
                                 to_internal(p, p.upper)));
  }
  c.radius = f.read_attr_double("/", "trust_region_radius");
  c.wall_s = f.read_attr_double("/", "wall_s");
  c.simulations = static_cast<int>(f.read_attr_int("/", "simulations"));
  const auto it = f.read_ints("/history/iteration");
  const auto cost = f.read_doubles("/history/cost");
  const auto wall = f.read_doubles("/history/wall_s");
  const auto candidate = f.read_doubles("/history/candidate_cost");
  const auto accepted = f.read_ints("/history/accepted");
  std::vector<std::vector<double>> vals;
  for (const auto& p : pb.parameters) vals.push_back(f.read_doubles("/history/" + p.name));
  for (size_t i = 0; i < it.size(); ++i) {
    FitIteration h{it[i], cost[i], wall[i], {}, candidate.at(i), accepted.at(i) != 0};
    for (const auto& v : vals) h.values.push_back(v[i]);
    c.history.push_back(h);
  }
  if (c.theta.size() != pb.parameters.size())
    throw ConfigError(path, "values", std::to_string(values.size()) + " values",
                      "expected one per parameter of " + pb.source + " (" + std::to_string(pb.parameters.size()) + ")");
  return c;
}

struct ProgressState {
  Checkpoint cp;
  bool edm_converged = false;  // stopped by FitOptions::edm_tolerance
  double wall_s0 = 0;
  int simulations0 = 0;
};

class Progress : public ceres::IterationCallback {
 public:
  Progress(const FitProblem& pb, const FitRunOptions& run, const std::vector<double>& theta, ProgressState& state,
           Evaluator& ev, int offset, int max_iterations, Clock::time_point t0)
      : pb_(pb), run_(run), theta_(theta), state_(state), ev_(ev), offset_(offset), max_(max_iterations), t0_(t0) {}

  ceres::CallbackReturnType operator()(const ceres::IterationSummary& s) override {
    const double wall = state_.wall_s0 + std::chrono::duration<double>(Clock::now() - t0_).count();
    // Ceres reports a rejected step with the candidate's cost (the largest
    // double when it could not be evaluated) while the parameters stay at
    // the accepted point: the row pairs the accepted point with its own
    // cost and keeps the candidate's apart.
    const bool accepted = s.iteration == 0 || s.step_is_successful;
    if (accepted) accepted_cost_ = s.cost;
    // Iteration 0 of a resumed solve repeats the checkpoint's last point
    // (also when that was iteration 0 itself: offset 0).
    if (!(run_.resume && s.iteration == 0)) {
      FitIteration h;
      h.iteration = offset_ + s.iteration;
      h.cost = accepted_cost_;
      h.accepted = accepted;
      h.candidate_cost = accepted || (s.step_is_valid && s.cost < std::numeric_limits<double>::max())
                             ? s.cost
                             : std::numeric_limits<double>::quiet_NaN();
      h.wall_s = wall;
      for (size_t j = 0; j < theta_.size(); ++j) h.values.push_back(to_natural(pb_.parameters[j], theta_[j]));
      state_.cp.history.push_back(h);
    }
    // The EDM test at an accepted point (its Jacobian is cached by then);
    // not under a robust loss, whose cost is not ½‖r‖².
    bool stop = false;
    if (pb_.options.edm_tolerance > 0 && pb_.options.loss == "none" && (s.iteration == 0 || s.step_is_successful))
      if (const auto e = ev_.cached(theta_); e && e->J.size() > 0)
        stop = expected_distance_to_minimum(e->r, e->J) <= pb_.options.edm_tolerance;
    state_.edm_converged = stop;
    state_.cp.theta = theta_;
    state_.cp.radius = s.trust_region_radius;
    state_.cp.wall_s = wall;
    state_.cp.simulations = state_.simulations0 + ev_.simulations();
    if (!run_.checkpoint.empty()) write_checkpoint(run_.checkpoint, pb_, state_.cp);
    if (run_.log) {
      const int done = offset_ + s.iteration;
      char line[512];
      const std::string values = describe_point(pb_, theta_, 4);
      const double per = done > 0 ? (wall - state_.cp.history.front().wall_s) / std::max(1, done) : 0;
      std::string rejected;
      if (!accepted) {
        char c[96];
        if (s.step_is_valid && s.cost < std::numeric_limits<double>::max())
          std::snprintf(c, sizeof c, " (step rejected: candidate cost %.6g)", s.cost);
        else
          std::snprintf(c, sizeof c, " (step rejected: no candidate could be evaluated)");
        rejected = c;
      }
      std::snprintf(line, sizeof line,
                    "fit: iteration %d/%d, cost %.6g%s, %s; %.0f s elapsed, %d simulations, at most %.0f s left",
                    done, max_, accepted_cost_, rejected.c_str(), values.c_str(), wall, state_.cp.simulations,
                    per * std::max(0, max_ - done));
      run_.log(line);
    }
    return stop ? ceres::SOLVER_TERMINATE_SUCCESSFULLY : ceres::SOLVER_CONTINUE;
  }

 private:
  const FitProblem& pb_;
  const FitRunOptions& run_;
  const std::vector<double>& theta_;
  ProgressState& state_;
  Evaluator& ev_;
  int offset_, max_;
  Clock::time_point t0_;
  double accepted_cost_ = std::numeric_limits<double>::quiet_NaN();  // of the point the parameters hold
};

}  // namespace

std::vector<std::vector<double>> simulate_targets(const FitProblem& pb, const Material& material,
                                                  std::vector<int>* complete) {
  std::vector<Job> jobs;
  for (size_t t = 0; t < pb.targets.size(); ++t) jobs.push_back(Job{material, static_cast<int>(t), {}});
  std::atomic<int> counter{0};
  StaticPrefixCache prefixes;  // the rates of one target set share their mount
  const auto runs = run_all(pb, jobs, pb.options.threads, counter, &prefixes);
  std::vector<std::vector<double>> out;
  if (complete) complete->clear();
  for (const auto& r : runs) {
    out.push_back(r.y);
    if (complete) complete->push_back(r.complete ? 1 : 0);
  }
  return out;
}

double expected_distance_to_minimum(const Eigen::VectorXd& r, const Eigen::MatrixXd& J) {
  const long m = r.size(), p = J.cols();
  if (J.size() == 0 || m <= p) return std::numeric_limits<double>::quiet_NaN();
  const double sigma2 = r.squaredNorm() / (m - p);
  if (!(sigma2 > 0)) return 0.0;
  const Eigen::VectorXd step = Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd>(J).solve(r);
  return (J * step).squaredNorm() / sigma2;
}

FitResult run_fit(const FitProblem& pb, const FitRunOptions& run) {
  const auto t0 = Clock::now();
  const int p = static_cast<int>(pb.parameters.size());
  std::vector<double> theta(p);
  for (int j = 0; j < p; ++j) theta[j] = to_internal(pb.parameters[j], pb.parameters[j].start);
  const int max_iterations = run.max_iterations.value_or(pb.options.max_iterations);

  ProgressState state;
  int offset = 0;
  double radius = 1e4;  // Ceres' default initial trust region
  FitResult res;
  if (run.resume) {
    Checkpoint c = read_checkpoint(run.checkpoint, pb);
    theta = c.theta;
    radius = c.radius;
    offset = c.history.empty() ? 0 : c.history.back().iteration;
    state.wall_s0 = c.wall_s;
    state.simulations0 = c.simulations;
    state.cp = std::move(c);
    res.resumed = true;
    if (run.log)
      run.log("fit: resuming from " + run.checkpoint + " at iteration " + std::to_string(offset));
  }

  Evaluator ev(pb, run.log);
  ceres::Problem::Options po;
  po.cost_function_ownership = ceres::TAKE_OWNERSHIP;
  po.loss_function_ownership = ceres::TAKE_OWNERSHIP;
  ceres::Problem problem(po);
  std::vector<double*> blocks;
  for (int j = 0; j < p; ++j) blocks.push_back(&theta[j]);
  // Bounds are not given to Ceres: for a bounds-constrained problem its
  // trust-region minimizer line-searches rejected steps with gradient
  // evaluations (2p protocol runs each). A step outside the box is instead
  // an invalid evaluation (SampleCost returns false), which Ceres rejects
  // and answers with a smaller trust region.
  for (int j = 0; j < p; ++j) problem.AddParameterBlock(blocks[j], 1);
  for (int i = 0; i < ev.num_residuals(); ++i) {
    ceres::LossFunction* loss = nullptr;
    if (pb.options.loss == "huber") loss = new ceres::HuberLoss(pb.options.loss_scale);
    if (pb.options.loss == "cauchy") loss = new ceres::CauchyLoss(pb.options.loss_scale);
    problem.AddResidualBlock(new SampleCost(ev, i, p), loss, blocks);
  }

  ceres::Solver::Options so;
  so.minimizer_type = ceres::TRUST_REGION;
  so.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  so.linear_solver_type = ceres::DENSE_QR;
  so.max_num_iterations = std::max(0, max_iterations - offset);
  so.function_tolerance = pb.options.tolerance;
  // The step-size test applies to rejected steps too: kept far tighter than
  // the cost test, so that a run of rejected steps early on (radius
  // shrinking) does not end the fit before it has moved.
  so.parameter_tolerance = 1e-3 * pb.options.tolerance;
  so.gradient_tolerance = 1e-12;
  so.initial_trust_region_radius = radius;
  so.num_threads = 1;  // residual blocks share one cached evaluation; runs are parallel inside it
  so.logging_type = ceres::SILENT;
  so.update_state_every_iteration = true;
  Progress progress(pb, run, theta, state, ev, offset, max_iterations, t0);
  so.callbacks.push_back(&progress);
  // Levenberg–Marquardt regularises the step with D = diag(JᵀJ) (Marquardt:
  // invariant to each parameter's scale, so a parameter the targets hardly
  // see takes steps as large as a well-determined one, out of the box when
  // it is nearly collinear with another) or with D = I in the internal
  // coordinates (Levenberg: for ln-parameters a factor e counts the same
  // for every parameter, so weakly determined ones move only as far as the
  // cost's decrease pays for).
  if (pb.options.lm_damping == "levenberg") {
    so.jacobi_scaling = false;
    so.min_lm_diagonal = so.max_lm_diagonal = 1.0;
  }
  // The start first (residuals and Jacobian, as Ceres' first evaluation
  // would ask, so it finds them cached). When its simulation fails there is
  // nothing to fit: Ceres is not started (it would only log its own
  // "Terminating" line), the evaluator's lines about that point are
  // dropped, and the caller reports res.message once.
  std::vector<std::string> held;
  ev.set_log([&held](const std::string& line) { held.push_back(line); });
  const bool start_failed = !ev.evaluate(theta, true)->failure.empty();
  ev.set_log(run.log);
  if (!start_failed && run.log)
    for (const std::string& line : held) run.log(line);
  ceres::Solver::Summary summary;
  if (!start_failed) ceres::Solve(so, &problem, &summary);

  // Best point, its residuals and Jacobian (cached by the last iteration).
  // Ceres never accepts a point whose simulation failed, so only the start
  // (or the checkpoint's point) can be one: then nothing was fitted, and
  // what can be written is the start with the targets that did run.
  const auto e = ev.evaluate(theta, true);
  const int m = ev.num_residuals();
  const bool failed_point = !e->failure.empty();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  res.cost = failed_point ? nan : 0.5 * e->r.squaredNorm();
  res.edm = failed_point ? nan : expected_distance_to_minimum(e->r, e->J);
  res.converged = summary.termination_type == ceres::CONVERGENCE ||
                  (summary.termination_type == ceres::USER_SUCCESS && state.edm_converged);
  res.message = summary.message;
  if (summary.termination_type == ceres::USER_SUCCESS && state.edm_converged) {
    char line[256];
    std::snprintf(line, sizeof line,
                  "EDM %.3g <= %.3g: the Gauss-Newton step would gain less than %.3g of chi^2 in units of the "
                  "residual variance",
                  res.edm, pb.options.edm_tolerance, pb.options.edm_tolerance);
    res.message = line;
  }
  if (so.max_num_iterations == 0)
    res.message = run.resume ? "no iterations left (max_iterations reached before resuming)"
                             : "no iterations (max_iterations = 0): the start point evaluated only";
  res.start_failed = start_failed;
  if (failed_point) {
    res.converged = false;
    res.message = std::string("the simulation failed at ") +
                  (run.resume ? "the checkpoint's point " : "the start point ") + describe_point(pb, theta, 6) +
                  " (" + e->failure + "); nothing was fitted: change the start or the bounds";
  }

  // The covariance's Jacobian: central differences of curves that jump
  // between equilibria within the step measure the jumps, not the slope
  // (the roughness below), and give stds far too small. Where the targets
  // admit them, analytic sensitivities at the best point replace those
  // blocks (covariance_jacobian = "auto"); the fit's own path is unchanged.
  if (pb.options.jacobian == "analytic" || pb.options.covariance_jacobian == "fit" || failed_point) {
    for (int j = 0; j < p; ++j) {
      bool enters = false;
      for (const TargetSpec& t : pb.targets) enters = enters || parameter_affects(t, pb.parameters[j].id);
      res.std_jacobian.push_back(enters ? pb.options.jacobian : "none");
    }
  } else {
    res.std_jacobian = ev.refine_with_analytic(theta, run.log);
    if (run.log) {
      std::string line = "fit: covariance Jacobian:";
      for (int j = 0; j < p; ++j) line += " " + pb.parameters[j].name + " " + res.std_jacobian[j];
      char tail[96];
      std::snprintf(tail, sizeof tail, " (EDM with it %.3g)", expected_distance_to_minimum(e->r, e->J));
      run.log(line + tail);
    }
  }

  // Covariance of θ: (JᵀJ)⁺ by Ceres' DENSE_SVD (rank-deficient problems
  // survive: near-null directions are dropped), scaled by the residual
  // variance σ² = 2·cost/(m − p) since the residuals are not whitened.
  Eigen::MatrixXd cov = Eigen::MatrixXd::Constant(p, p, std::numeric_limits<double>::quiet_NaN());
  res.residual_sigma = m > p ? std::sqrt(2 * res.cost / (m - p)) : 0.0;
  {
    ceres::Covariance::Options co;
    co.algorithm_type = ceres::DENSE_SVD;
    co.null_space_rank = -1;
    co.min_reciprocal_condition_number = 1e-14;
    co.apply_loss_function = true;
    ceres::Covariance covariance(co);
    std::vector<std::pair<const double*, const double*>> pairs;
    for (int a = 0; a < p; ++a)
      for (int b = a; b < p; ++b) pairs.emplace_back(blocks[a], blocks[b]);
    if (!failed_point && covariance.Compute(pairs, &problem)) {
      for (int a = 0; a < p; ++a)
        for (int b = a; b < p; ++b) {
          double c = 0;
          covariance.GetCovarianceBlock(blocks[a], blocks[b], &c);
          cov(a, b) = cov(b, a) = c * res.residual_sigma * res.residual_sigma;
        }
    }
  }

  // Determined: a Jacobian column that is (numerically) zero, or a
  // parameter with weight in a near-null direction of the column-scaled J,
  // is not determined by these targets (damping from quasi-static runs:
  // its columns are exactly zero since those runs have no damping).
  const Eigen::MatrixXd& J = e->J;
  Eigen::VectorXd norms(p);
  for (int j = 0; j < p; ++j) norms[j] = J.col(j).norm();
  const double top = norms.size() ? norms.maxCoeff() : 0;
  std::vector<int> determined(p, 1);
  std::vector<int> live;
  for (int j = 0; j < p; ++j) {
    // A column a failed run left unusable is zero too, but say why.
    const bool unusable = j < static_cast<int>(e->unusable.size()) && e->unusable[j];
    if (unusable || failed_point || !(norms[j] > 1e-9 * top) || !(norms[j] > 0)) determined[j] = 0;
    else live.push_back(j);
    if (j < static_cast<int>(e->note.size()) && !e->note[j].empty())
      res.notes.push_back(pb.parameters[j].name + "'s Jacobian column at the best point: " + e->note[j]);
  }
  if (!live.empty()) {
    Eigen::MatrixXd Js(m, live.size());
    for (size_t k = 0; k < live.size(); ++k) Js.col(k) = J.col(live[k]) / norms[live[k]];
    Eigen::JacobiSVD<Eigen::MatrixXd> svd(Js, Eigen::ComputeThinV);
    const Eigen::VectorXd s = svd.singularValues();
    for (int k = 0; k < s.size(); ++k)
      if (s[k] < 1e-6 * s[0])
        for (size_t q = 0; q < live.size(); ++q)
          if (std::abs(svd.matrixV()(q, k)) > 0.3) determined[live[q]] = 0;
  }

  res.simulations = state.simulations0 + ev.simulations();
  res.guided_solves = ev.guided_solves();
  res.guide_fallbacks = ev.guide_fallbacks();
  res.static_stages_restored = ev.static_stages_restored();
  for (int j = 0; j < p; ++j) {
    const ParameterSpec& ps = pb.parameters[j];
    res.names.push_back(ps.name);
    const double v = to_natural(ps, theta[j]);
    res.value.push_back(v);
    res.start.push_back(ps.start);
    res.lower.push_back(ps.lower);
    res.upper.push_back(ps.upper);
    if (!(std::isfinite(cov(j, j)) && cov(j, j) > 0)) determined[j] = 0;
    // σ_k ≈ k · σ_ln k for log parameters (first order).
    const double sd = determined[j] ? std::sqrt(cov(j, j)) * (ps.log ? v : 1.0)
                                    : std::numeric_limits<double>::quiet_NaN();
    res.std.push_back(sd);
  }
  res.determined = determined;
  res.roughness = e->roughness.size() == static_cast<size_t>(p)
                      ? e->roughness
                      : std::vector<double>(p, std::numeric_limits<double>::quiet_NaN());
  // The std rests on the rows of the covariance's Jacobian that kept their
  // central differences: their roughness (the whole column's when the
  // covariance took no analytic block) decides whether it is reliable.
  res.std_reliable.assign(p, 1);
  for (int j = 0; j < p; ++j) {
    double rough = res.roughness[j];
    if (std::isfinite(rough) && e->analytic_rows.rows() == m && e->gap.rows() == m) {
      double g = 0, c = 0;
      for (int i = 0; i < m; ++i)
        if (!e->analytic_rows(i, j)) {
          g = std::max(g, e->gap(i, j));
          c = std::max(c, std::abs(e->J(i, j)));
        }
      rough = c > 0 ? g / c : 0.0;
    }
    if (!(std::isfinite(rough) && rough > kRoughJacobian)) continue;
    res.std_reliable[j] = 0;
    if (run.log)
      run.log("fit: warning: " + res.names[j] + "'s one-sided differences at the best point differ by " +
              std::to_string(static_cast<int>(std::lround(100 * rough))) +
              " % of its derivative on the rows its std rests on: the simulated curves jump within the step, "
              "so its std is not reliable");
  }
  res.correlation.assign(p, std::vector<double>(p, std::numeric_limits<double>::quiet_NaN()));
  for (int a = 0; a < p; ++a)
    for (int b = 0; b < p; ++b)
      if (determined[a] && determined[b]) res.correlation[a][b] = cov(a, b) / std::sqrt(cov(a, a) * cov(b, b));

  int off = 0;
  for (size_t t = 0; t < pb.targets.size(); ++t) {
    const TargetSpec& ts = pb.targets[t];
    TargetFit tf;
    tf.name = ts.name;
    tf.x_name = ts.x_name;
    tf.y_name = ts.y_name;
    tf.x = ts.x;
    tf.y_target = ts.y;
    double ss = 0;
    const bool target_failed = t < e->failed.size() && e->failed[t];
    for (size_t i = 0; i < ts.x.size(); ++i) {
      const double y = target_failed ? nan : ts.y[i] + e->r[off + i] * ts.scale_at(i) / ts.weight;
      tf.y_fit.push_back(y);
      ss += (y - ts.y[i]) * (y - ts.y[i]);
    }
    tf.rms = std::sqrt(ss / ts.x.size());
    tf.relative_rms = tf.rms / ts.scale;
    tf.complete = (e->complete.empty() || e->complete[t]) && !target_failed;
    off += static_cast<int>(ts.x.size());
    res.targets.push_back(tf);
  }
  res.history = state.cp.history;
  res.wall_s = state.wall_s0 + std::chrono::duration<double>(Clock::now() - t0).count();
  // A start that could not be simulated leaves no checkpoint to resume from.
  if (!run.checkpoint.empty() && !start_failed) {
    state.cp.theta = theta;
    state.cp.wall_s = res.wall_s;
    state.cp.simulations = res.simulations;
    write_checkpoint(run.checkpoint, pb, state.cp);
  }
  return res;
}

}  // namespace knitcal
