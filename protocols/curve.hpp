#pragma once
// A measured or simulated curve: abscissa x, ordinate y, and the branch of
// every sample, with unit-named columns (PROTOCOLS.md). The CSV format is
// the one `knitcal run --csv` writes and `knitcal fit` reads: a header row of
// unit-named columns (for example `strain,force_N_per_m,branch`), one sample
// per row. The branch column holds `load` / `unload` (or 0 / 1) and is
// optional on input (then every sample is loading).
#include <string>
#include <vector>

namespace knitcal {

enum class Branch : int { Load = 0, Unload = 1 };

struct Curve {
  std::string x_name = "strain";         // column name, unit in the name
  std::string y_name = "force_N_per_m";
  std::vector<double> x, y;
  std::vector<Branch> branch;            // same length as x

  size_t size() const { return x.size(); }
  bool empty() const { return x.empty(); }
  void add(double xv, double yv, Branch b = Branch::Load) {
    x.push_back(xv);
    y.push_back(yv);
    branch.push_back(b);
  }
  // The samples of one branch, in order.
  Curve select(Branch b) const;
  // Empty when consistent (equal lengths, finite values), else the problem.
  std::string validate() const;
};

// The unit of a unit-named column ("force_N_per_m" → "N/m", "strain" → "1",
// "shear_angle_deg" → "deg", "curvature_per_m" → "1/m",
// "moment_N_m_per_m" → "N·m/m", "time_s" → "s"); empty when unknown. Read
// from the name's unit suffix, after a statistic suffix (`_mean`, `_std`,
// `_min`, `_max`, `_median`) is dropped: "stress_N_per_m_mean" → "N/m".
std::string column_units(const std::string& column);

struct CsvReadOptions {
  // Column to read as x / y; empty: the first column / the first numeric
  // column after it that is not `branch`, `*_std` or a count.
  std::string x_column, y_column;
  // Fewest samples accepted.
  int min_samples = 3;
  // Reject an x that is not strictly increasing within each branch's
  // monotone run (loading curves must be monotone in x).
  bool require_monotone = false;
};

// Reads a curve CSV. Throws ConfigError naming the file, the row or column
// and the value for: a missing file, a missing or unknown column, a
// non-numeric cell, NaN/Inf, a ragged row, an unknown branch label, fewer
// than min_samples rows, or (with require_monotone) a non-monotone x.
// Rows are numbered as lines of the file (the header is row 1); blank lines
// and lines starting with '#' are skipped; cells are trimmed.
Curve read_curve_csv(const std::string& path, const CsvReadOptions& options = {});

// Writes `curve` (columns x_name, y_name, branch) to `path` through a
// temporary file renamed at the end. Extra columns (same length) follow.
void write_curve_csv(const std::string& path, const Curve& curve,
                     const std::vector<std::pair<std::string, std::vector<double>>>& extra = {});

// Linear interpolation of y at `at` on the samples of `branch` (x sorted
// within the branch, increasing or decreasing), through GSL; outside the
// sampled range: NaN.
double interpolate(const Curve& curve, Branch branch, double at);

// ∫ y dx from `from` to `to` of the same piecewise-linear interpolant of the
// samples of `branch` (exact for piecewise-linear data, through
// gsl_interp_eval_integ); from > to gives the negative; NaN when [from, to]
// leaves the sampled range. Both throw InputError when the branch's x is not
// strictly monotone (an increasing or a decreasing branch are both accepted).
double integrate(const Curve& curve, Branch branch, double from, double to);

}  // namespace knitcal
