#pragma once
// Studies of the solver itself (issue 6): `knitcal study accuracy`,
// `stability` and `effects`. Each runs a fixed set of simulations, writes
// its tables (CSV, markdown, and for accuracy one Pareto PNG per protocol)
// into an output folder and returns one JSON row per table row.
//
// Output: every file is written under a temporary name in the output folder
// and renamed into place only when the whole study has succeeded, so a
// failed or interrupted study leaves none of its files behind (an older
// study's files stay as they were). The folder is created when missing and
// checked for writing before anything runs.
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "protocols/curve.hpp"

namespace knitcal {

struct StudyOptions {
  std::string output_dir;
  // A much smaller version (smaller swatches, fewer steps and settings)
  // for tests; minutes become seconds.
  bool quick = false;
  // Swatch size (courses = wales) to use instead of the study's default
  // (0: default). Stability: the hard-case swatch; effects: every protocol.
  int size = 0;
  // Stability only: factor on every case's number of steps (0: default).
  double step_factor = 0;
  // Receives one progress line at a time (with an estimate of the time
  // left); empty: silent.
  std::function<void(const std::string&)> progress;
};

struct StudyResult {
  std::vector<std::string> files;      // written, final paths
  std::vector<std::string> json_rows;  // one JSON object per table row
  std::string markdown;                // the markdown report as written
  double wall_s = 0;
};

StudyResult run_stability_study(const StudyOptions& options);
StudyResult run_accuracy_study(const StudyOptions& options);
StudyResult run_effects_study(const StudyOptions& options);

// --- shared helpers (reports/study_common in study_stability.cpp) ---------

// Difference of `test` from `reference`, at the reference's abscissae per
// branch. A branch's samples are split into monotone runs of x (a shear or
// bending cycle has two legs per branch) and run i of the reference is
// compared with run i of the test, which is interpolated linearly; samples
// outside the test run's range are skipped. RMS and max of the difference,
// relative to the reference's max |y|.
struct CurveDifference {
  double rms = std::numeric_limits<double>::quiet_NaN();
  double max = std::numeric_limits<double>::quiet_NaN();
  int paired = 0;  // reference samples compared
};
CurveDifference curve_difference(const Curve& test, const Curve& reference);

// Files of one study: written under temporary names, renamed by commit().
class StudyOutput {
 public:
  // Creates the folder when missing and checks it can be written; throws
  // InputError naming the folder and the reason.
  explicit StudyOutput(const std::string& dir);
  ~StudyOutput();  // removes the temporary files unless committed
  StudyOutput(const StudyOutput&) = delete;
  StudyOutput& operator=(const StudyOutput&) = delete;

  // Writes `text` to the temporary twin of DIR/name.
  void write(const std::string& name, const std::string& text);
  // A temporary path for DIR/name for a writer of its own (a PNG), renamed
  // with the others.
  std::string temp_path(const std::string& name);
  // Renames every file into place; returns the final paths.
  std::vector<std::string> commit();
  const std::string& dir() const { return dir_; }

 private:
  std::string dir_;
  std::vector<std::pair<std::string, std::string>> files_;  // temp, final
  bool committed_ = false;
};

// Progress over weighted work items, at most one line every 2 s: "study
// NAME: MESSAGE, P% done, E s elapsed, about L s left".
class StudyProgress {
 public:
  StudyProgress(std::string name, double total_weight, std::function<void(const std::string&)> sink);
  // `done` weight finished so far (including the fraction of the running item).
  void update(double done, const std::string& message, bool force = false);
  double elapsed_s() const;

 private:
  std::string name_;
  double total_;
  std::function<void(const std::string&)> sink_;
  double t0_, last_ = -1e9;
};

// Formatting for tables: "%.3g" or "n/a" for NaN; JSON numbers ("null" for NaN).
std::string study_number(double v, const char* format = "%.3g");
std::string json_number(double v);
std::string json_string(const std::string& s);
std::string csv_cell(const std::string& s);

}  // namespace knitcal
