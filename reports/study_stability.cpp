// knitcal study stability: the hard-case matrix (sim/hard_cases.hpp) at a
// larger size than the test runs it, as a table. Also the helpers every
// study shares (output folder, progress, curve difference, formatting).
#include "protocols/json.hpp"
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "reports/study.hpp"
#include "sim/errors.hpp"
#include "sim/hard_cases.hpp"

namespace knitcal {

namespace fs = std::filesystem;

std::string json_number(double v) { return json::number(v, 6); }
std::string json_string(const std::string& s) { return json::string(s); }

// ---------------------------------------------------------------------------
// Shared helpers.

std::string study_number(double v, const char* format) {
  if (!std::isfinite(v)) return "n/a";
  char buf[64];
  std::snprintf(buf, sizeof buf, format, v);
  return buf;
}

std::string csv_cell(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

namespace {

// Maximal runs of one branch's samples in which x moves one way.
std::vector<std::pair<std::vector<double>, std::vector<double>>> monotone_runs(const Curve& c, Branch b) {
  std::vector<std::pair<std::vector<double>, std::vector<double>>> runs;
  std::vector<double> x, y;
  int dir = 0;
  for (size_t i = 0; i < c.size(); ++i) {
    if (c.branch[i] != b) continue;
    if (!x.empty()) {
      const double dx = c.x[i] - x.back();
      const int d = dx > 0 ? 1 : dx < 0 ? -1 : 0;
      if (d == 0) continue;  // a repeated abscissa adds nothing to the interpolant
      if (dir != 0 && d != dir) {
        // The turning point starts the next run too.
        runs.emplace_back(x, y);
        x = {x.back()};
        y = {y.back()};
      }
      dir = d;
    }
    x.push_back(c.x[i]);
    y.push_back(c.y[i]);
  }
  if (x.size() >= 2) runs.emplace_back(x, y);
  return runs;
}

double interpolate_run(const std::vector<double>& x, const std::vector<double>& y, double at) {
  const bool up = x.back() > x.front();
  const double lo = std::min(x.front(), x.back()), hi = std::max(x.front(), x.back());
  const double eps = 1e-12 * std::max(1.0, std::abs(hi - lo));
  if (at < lo - eps || at > hi + eps) return NAN;
  for (size_t i = 1; i < x.size(); ++i) {
    const double a = x[i - 1], b = x[i];
    const bool inside = up ? (at <= b + eps) : (at >= b - eps);
    if (inside) {
      const double t = b == a ? 0.0 : std::clamp((at - a) / (b - a), 0.0, 1.0);
      return y[i - 1] + t * (y[i] - y[i - 1]);
    }
  }
  return y.back();
}

}  // namespace

CurveDifference curve_difference(const Curve& test, const Curve& reference) {
  CurveDifference d;
  double peak = 0;
  for (double v : reference.y) peak = std::max(peak, std::abs(v));
  double sum2 = 0, worst = 0;
  for (Branch b : {Branch::Load, Branch::Unload}) {
    const auto ref_runs = monotone_runs(reference, b), test_runs = monotone_runs(test, b);
    for (size_t r = 0; r < std::min(ref_runs.size(), test_runs.size()); ++r) {
      const auto& [rx, ry] = ref_runs[r];
      const auto& [tx, ty] = test_runs[r];
      for (size_t i = 0; i < rx.size(); ++i) {
        const double v = interpolate_run(tx, ty, rx[i]);
        if (!std::isfinite(v)) continue;
        const double e = v - ry[i];
        sum2 += e * e;
        worst = std::max(worst, std::abs(e));
        ++d.paired;
      }
    }
  }
  if (d.paired > 0 && peak > 0) {
    d.rms = std::sqrt(sum2 / d.paired) / peak;
    d.max = worst / peak;
  }
  return d;
}

StudyOutput::StudyOutput(const std::string& dir) : dir_(dir) {
  if (dir.empty()) throw InputError("study: no output folder (-o DIR)");
  std::error_code ec;
  if (fs::exists(dir, ec) && !fs::is_directory(dir, ec))
    throw InputError(dir + ": cannot write the study: it exists and is not a folder");
  fs::create_directories(dir, ec);
  if (ec) throw InputError(dir + ": cannot create the output folder: " + ec.message());
  // Probe: a file we can create and remove.
  const std::string probe = (fs::path(dir) / (".study-probe-" + std::to_string(::getpid()))).string();
  {
    std::ofstream f(probe);
    if (!f || !(f << "probe") || !(f.flush()))
      throw InputError(dir + ": cannot write into the output folder (permission denied or read-only)");
  }
  fs::remove(probe, ec);
}

StudyOutput::~StudyOutput() {
  if (committed_) return;
  std::error_code ec;
  for (const auto& [tmp, final_path] : files_) fs::remove(tmp, ec);
}

std::string StudyOutput::temp_path(const std::string& name) {
  const fs::path final_path = fs::path(dir_) / name;
  // Keeps the extension: gnuplot writers look at it.
  const fs::path tmp = fs::path(dir_) / (".tmp-" + std::to_string(::getpid()) + "-" + name);
  files_.emplace_back(tmp.string(), final_path.string());
  return tmp.string();
}

void StudyOutput::write(const std::string& name, const std::string& text) {
  const std::string tmp = temp_path(name);
  std::ofstream f(tmp, std::ios::binary);
  if (!f || !(f << text) || !f.flush()) throw InputError(dir_ + "/" + name + ": cannot write");
}

std::vector<std::string> StudyOutput::commit() {
  std::vector<std::string> out;
  for (const auto& [tmp, final_path] : files_) {
    std::error_code ec;
    if (!fs::exists(tmp, ec)) throw InputError(final_path + ": was not written");
  }
  for (const auto& [tmp, final_path] : files_) {
    std::error_code ec;
    fs::rename(tmp, final_path, ec);
    if (ec) throw InputError(final_path + ": cannot rename into place: " + ec.message());
    out.push_back(final_path);
  }
  committed_ = true;
  return out;
}

namespace {
double now_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}
}  // namespace

StudyProgress::StudyProgress(std::string name, double total_weight, std::function<void(const std::string&)> sink)
    : name_(std::move(name)), total_(total_weight), sink_(std::move(sink)), t0_(now_s()) {}

double StudyProgress::elapsed_s() const { return now_s() - t0_; }

void StudyProgress::update(double done, const std::string& message, bool force) {
  if (!sink_) return;
  const double t = now_s();
  if (!force && t - last_ < 2.0) return;
  last_ = t;
  const double elapsed = t - t0_;
  const double fraction = total_ > 0 ? std::clamp(done / total_, 0.0, 1.0) : 0.0;
  char buf[512];
  if (fraction > 0.01)
    std::snprintf(buf, sizeof buf, "study %s: %s, %.0f%% done, %.0f s elapsed, about %.0f s left", name_.c_str(),
                  message.c_str(), 100 * fraction, elapsed, elapsed * (1 - fraction) / fraction);
  else
    std::snprintf(buf, sizeof buf, "study %s: %s, %.0f s elapsed", name_.c_str(), message.c_str(), elapsed);
  sink_(buf);
}

// ---------------------------------------------------------------------------
// The stability study.

StudyResult run_stability_study(const StudyOptions& options) {
  StudyOutput out(options.output_dir);
  // Full size: 8 × 8 swatches (2.6× the test's loops) and twice the steps
  // (the same stretches, half as fast); measured ≈ 5 min here. Quick: 4 × 4
  // and a quarter of the steps.
  HardCaseSize size;
  size.swatch = options.size > 0 ? options.size : options.quick ? 4 : 8;
  size.step_factor = options.step_factor > 0 ? options.step_factor : options.quick ? 0.25 : 2.0;
  const std::vector<HardCase>& cases = hard_cases();
  // Weight of a case: its steps (the static case's relaxation counts like
  // 20 steps, as measured).
  std::vector<double> weight;
  double total = 0;
  for (const HardCase& c : cases) {
    weight.push_back(c.name == "stretch static" ? 20 + 3.0 * c.base_steps * size.step_factor
                                                : c.base_steps * size.step_factor);
    total += weight.back();
  }
  StudyProgress progress("stability", total, options.progress);
  std::vector<HardCaseReport> reports;
  double done = 0;
  for (size_t i = 0; i < cases.size(); ++i) {
    HardCaseSize s = size;
    const std::string label = "case " + std::to_string(i + 1) + "/" + std::to_string(cases.size()) + " (" +
                              cases[i].name + ")";
    s.on_step = [&, i, label](int step, int steps) {
      progress.update(done + weight[i] * step / std::max(steps, 1), label + " step " + std::to_string(step) + "/" +
                                                                    std::to_string(steps));
    };
    progress.update(done, label, i == 0);
    reports.push_back(run_hard_case(cases[i], s));
    done += weight[i];
  }

  std::ostringstream csv, md;
  StudyResult result;
  csv << "case,description,swatch,outcome,steps,expected_steps,steps_retried,halvings,unconverged_steps,"
         "max_energy_increase_rel,max_energy_increase_J,newton_iterations,max_newton_per_step,wall_s,nan_seen,"
         "min_material_length_m,message\n";
  md << "# Solver stability: the hard-case matrix\n\n"
     << "Garter swatches " << size.swatch << " × " << size.swatch << ", sweater preset; each case's steps × "
     << size.step_factor << " (a forced case imposes the same stretch over the longer time). "
     << "Outcome: *converged* (every step at its nominal size), *recovered by halving* (some steps only "
        "after halving), *failed* (a step failed at the smallest halving, did not converge, went non-finite, "
        "or a segment's material length reached 0). Max energy increase: the largest relative step-to-step "
        "increase of elastic + gravitational + kinetic energy, max (E_{k+1} − E_k)/|E_k|, in the unforced "
        "damped cases (should be ≤ "
     << study_number(kHardCaseEnergyTolerance) << "; negative: the energy fell at every step); n/a for forced cases.\n\n"
     << "| case | outcome | steps | steps retried | max energy increase | Newton iterations (max/step) | time, s | note |\n"
     << "|---|---|---|---|---|---|---|---|\n";
  for (size_t i = 0; i < reports.size(); ++i) {
    const HardCaseReport& r = reports[i];
    csv << csv_cell(r.name) << "," << csv_cell(cases[i].description) << "," << r.swatch << ","
        << csv_cell(to_string(r.outcome)) << "," << r.steps << "," << r.expected_steps << "," << r.steps_retried
        << "," << r.retries << "," << r.unconverged_steps << "," << json_number(r.max_energy_increase) << ","
        << json_number(r.max_energy_increase_J) << "," << r.newton_iterations << "," << r.max_newton << ","
        << json_number(r.wall_s) << "," << (r.nan_seen ? 1 : 0) << "," << json_number(r.min_material) << ","
        << csv_cell(r.message) << "\n";
    md << "| " << r.name << " | " << to_string(r.outcome) << " | " << r.steps << "/" << r.expected_steps << " | "
       << r.steps_retried << " | " << study_number(r.max_energy_increase, "%.2e") << " | " << r.newton_iterations
       << " (" << r.max_newton << ") | " << study_number(r.wall_s, "%.1f") << " | " << r.message << " |\n";
    std::ostringstream j;
    j << "{\"study\": \"stability\", \"case\": " << json_string(r.name) << ", \"swatch\": " << r.swatch
      << ", \"step_factor\": " << json_number(size.step_factor) << ", \"outcome\": " << json_string(to_string(r.outcome))
      << ", \"steps\": " << r.steps << ", \"expected_steps\": " << r.expected_steps
      << ", \"steps_retried\": " << r.steps_retried << ", \"halvings\": " << r.retries
      << ", \"unconverged_steps\": " << r.unconverged_steps
      << ", \"max_energy_increase_rel\": " << json_number(r.max_energy_increase)
      << ", \"newton_iterations\": " << r.newton_iterations << ", \"max_newton_per_step\": " << r.max_newton
      << ", \"wall_s\": " << json_number(r.wall_s) << ", \"nan_seen\": " << (r.nan_seen ? "true" : "false")
      << ", \"message\": " << json_string(r.message) << "}";
    result.json_rows.push_back(j.str());
  }
  int failed = 0, recovered = 0;
  for (const HardCaseReport& r : reports) {
    failed += r.outcome == HardCaseOutcome::Failed;
    recovered += r.outcome == HardCaseOutcome::Recovered;
  }
  md << "\n" << reports.size() - failed - recovered << " converged, " << recovered << " recovered by halving, "
     << failed << " failed; total " << study_number(progress.elapsed_s(), "%.0f") << " s.\n";
  out.write("stability.csv", csv.str());
  out.write("stability.md", md.str());
  result.markdown = md.str();
  result.files = out.commit();
  result.wall_s = progress.elapsed_s();
  return result;
}

}  // namespace knitcal
