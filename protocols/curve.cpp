// Curves and their CSV format (curve.hpp).
//
// The reader checks every cell it uses (x, y, branch) and names the file, the
// row (a line number of the file) and the column of the first bad one; other
// columns are only counted (ragged rows) and may hold anything. Numbers are
// parsed with std::from_chars, which is locale-independent and exact, and
// written in their shortest round-trip form, so write → read gives back the
// same doubles.
#include "protocols/curve.hpp"

#include <gsl/gsl_interp.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <optional>
#include <system_error>

#include "protocols/json.hpp"
#include "sim/errors.hpp"

namespace knitcal {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string_view trim(std::string_view s) {
  const auto space = [](char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n'; };
  while (!s.empty() && space(s.front())) s.remove_prefix(1);
  while (!s.empty() && space(s.back())) s.remove_suffix(1);
  return s;
}

bool ends_with(std::string_view s, std::string_view suffix) {
  return s.size() >= suffix.size() && s.substr(s.size() - suffix.size()) == suffix;
}

bool starts_with(std::string_view s, std::string_view prefix) {
  return s.substr(0, prefix.size()) == prefix;
}

std::vector<std::string> split_cells(std::string_view line) {
  std::vector<std::string> cells;
  size_t start = 0;
  while (true) {
    const size_t comma = line.find(',', start);
    cells.emplace_back(trim(line.substr(start, comma == std::string_view::npos ? line.npos : comma - start)));
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  return cells;
}

// The whole cell as a double (NaN and Inf included: they are numbers here and
// rejected by the caller with their own message), or nothing.
std::optional<double> parse_number(std::string_view cell) {
  if (!cell.empty() && cell.front() == '+') cell.remove_prefix(1);  // from_chars rejects '+'
  if (cell.empty()) return std::nullopt;
  double x = 0;
  const auto res = std::from_chars(cell.data(), cell.data() + cell.size(), x);
  if (res.ec != std::errc() || res.ptr != cell.data() + cell.size()) return std::nullopt;
  return x;
}

std::optional<Branch> parse_branch(std::string_view cell) {
  if (cell == "load" || cell == "0") return Branch::Load;
  if (cell == "unload" || cell == "1") return Branch::Unload;
  return std::nullopt;
}

// Columns the default y rule passes over: the branch, a spread, a count.
bool is_auxiliary_column(std::string_view name) {
  return name == "branch" || ends_with(name, "_std") || name == "n" || name == "count" ||
         starts_with(name, "n_") || ends_with(name, "_count") || ends_with(name, "_n");
}

std::string cell_text(const std::string& cell) { return cell.empty() ? "an empty cell" : cell; }

std::string join(const std::vector<std::string>& names, const char* separator = ", ") {
  std::string out;
  for (size_t i = 0; i < names.size(); ++i) out += (i ? separator : "") + names[i];
  return out;
}

// The samples of one branch, ordered by increasing x; throws when the branch
// is not strictly monotone (then no ordering makes a function of x).
struct Samples {
  std::vector<double> x, y;
};

Samples branch_samples(const Curve& curve, Branch branch, const char* caller) {
  Samples s;
  for (size_t i = 0; i < curve.size(); ++i)
    if (curve.branch[i] == branch) {
      s.x.push_back(curve.x[i]);
      s.y.push_back(curve.y[i]);
    }
  if (s.x.size() < 2) return s;
  const bool decreasing = s.x[1] < s.x[0];
  for (size_t i = 1; i < s.x.size(); ++i)
    if (decreasing ? !(s.x[i] < s.x[i - 1]) : !(s.x[i] > s.x[i - 1]))
      throw InputError(std::string(caller) + ": the " +
                       (branch == Branch::Load ? "loading" : "unloading") + " samples of the curve (" +
                       curve.x_name + ", " + curve.y_name + ") are not strictly monotone in x: " +
                       curve.x_name + " = " + format_number(s.x[i - 1]) + " then " +
                       format_number(s.x[i]));
  if (decreasing) {
    std::reverse(s.x.begin(), s.x.end());
    std::reverse(s.y.begin(), s.y.end());
  }
  return s;
}

// A GSL linear interpolant over sorted samples (the samples must outlive it).
// GSL's error handler aborts by default, so every call is range-checked here
// first: GSL is never asked anything it would reject.
class LinearInterpolant {
 public:
  explicit LinearInterpolant(const Samples& s)
      : s_(s), interp_(gsl_interp_alloc(gsl_interp_linear, s.x.size()), &gsl_interp_free) {
    if (!interp_) throw NumericalError("gsl_interp_alloc failed");
    gsl_interp_init(interp_.get(), s_.x.data(), s_.y.data(), s_.x.size());
  }
  bool covers(double a) const { return a >= s_.x.front() && a <= s_.x.back(); }
  double eval(double a) const {
    return gsl_interp_eval(interp_.get(), s_.x.data(), s_.y.data(), a, nullptr);
  }
  double integral(double a, double b) const {
    return gsl_interp_eval_integ(interp_.get(), s_.x.data(), s_.y.data(), a, b, nullptr);
  }

 private:
  const Samples& s_;
  std::unique_ptr<gsl_interp, decltype(&gsl_interp_free)> interp_;
};

// The first problem of x within the runs of one branch label: each run must
// be strictly monotone, in the direction of its first step.
void check_monotone(const std::string& path, const Curve& c, const std::vector<int>& rows,
                    const std::vector<std::string>& x_cells) {
  size_t run_start = 0;
  for (size_t i = 1; i < c.size(); ++i) {
    if (c.branch[i] != c.branch[i - 1]) {
      run_start = i;
      continue;
    }
    const bool increasing = c.x[run_start + 1] > c.x[run_start];
    const bool ok = increasing ? c.x[i] > c.x[i - 1] : c.x[i] < c.x[i - 1];
    if (!ok)
      throw ConfigError(path, "row " + std::to_string(rows[i]) + ", column " + c.x_name, x_cells[i],
                        c.x_name + " must be strictly monotone within each run of one branch (row " +
                            std::to_string(rows[i - 1]) + " has " + x_cells[i - 1] + ")");
  }
}

}  // namespace

Curve Curve::select(Branch b) const {
  Curve out;
  out.x_name = x_name;
  out.y_name = y_name;
  for (size_t i = 0; i < size(); ++i)
    if (branch[i] == b) out.add(x[i], y[i], b);
  return out;
}

std::string Curve::validate() const {
  if (y.size() != x.size())
    return "x has " + std::to_string(x.size()) + " values but y has " + std::to_string(y.size());
  if (branch.size() != x.size())
    return "x has " + std::to_string(x.size()) + " values but branch has " +
           std::to_string(branch.size());
  for (size_t i = 0; i < size(); ++i) {
    if (!std::isfinite(x[i])) return x_name + "[" + std::to_string(i) + "]: must be finite (got " + format_number(x[i]) + ")";
    if (!std::isfinite(y[i])) return y_name + "[" + std::to_string(i) + "]: must be finite (got " + format_number(y[i]) + ")";
    if (branch[i] != Branch::Load && branch[i] != Branch::Unload)
      return "branch[" + std::to_string(i) + "]: must be load or unload (got " +
             std::to_string(static_cast<int>(branch[i])) + ")";
  }
  return {};
}

std::string column_units(const std::string& column) {
  std::string_view name = column;
  // A statistic of a quantity has the quantity's units.
  for (std::string_view stat : {"_mean", "_std", "_min", "_max", "_median"})
    if (ends_with(name, stat)) {
      name.remove_suffix(stat.size());
      break;
    }
  if (name == "strain" || ends_with(name, "_strain")) return "1";
  // Longest suffix first: "_N_m_per_m" also ends in "_per_m" and "_m".
  static const std::pair<std::string_view, std::string_view> kSuffixes[] = {
      {"_N_m_per_m", "N·m/m"}, {"_N_m2_per_m", "N·m²/m"}, {"_N_per_m_per_deg", "N/m/deg"},
      {"_N_per_m", "N/m"},     {"_per_m", "1/m"},         {"_per_s", "1/s"},
      {"_deg", "deg"},         {"_rad", "rad"},           {"_N_m", "N·m"},
      {"_N", "N"},             {"_Pa", "Pa"},             {"_mm", "mm"},
      {"_m", "m"},             {"_s", "s"},
  };
  for (const auto& [suffix, units] : kSuffixes)
    if (ends_with(name, suffix) && name.size() > suffix.size()) return std::string(units);
  return {};
}

Curve read_curve_csv(const std::string& path, const CsvReadOptions& options) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::exists(path, ec)) throw ConfigError(path, "file", path, "file not found");
  if (fs::is_directory(path, ec)) throw ConfigError(path, "file", path, "is a directory, not a file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError(path, "file", path, "cannot open file for reading");

  // Header: the first line that is neither blank nor a comment.
  std::string line;
  int row = 0;
  std::vector<std::string> header;
  while (std::getline(in, line)) {
    ++row;
    if (row == 1 && starts_with(line, "\xEF\xBB\xBF")) line.erase(0, 3);  // UTF-8 byte-order mark
    const std::string_view t = trim(line);
    if (t.empty() || t.front() == '#') continue;
    header = split_cells(t);
    break;
  }
  if (header.empty()) throw ConfigError(path, "header", "", "no header row (the file is empty)");
  for (size_t c = 0; c < header.size(); ++c) {
    if (header[c].empty())
      throw ConfigError(path, "header, column " + std::to_string(c + 1), "", "empty column name");
    for (size_t d = 0; d < c; ++d)
      if (header[d] == header[c]) throw ConfigError(path, "header", header[c], "duplicate column name");
  }
  if (header.size() < 2)
    throw ConfigError(path, "header", join(header), "at least two columns (x and y) are needed");

  // Data rows, kept as text until the columns are chosen.
  std::vector<std::vector<std::string>> cells;
  std::vector<int> rows;
  while (std::getline(in, line)) {
    ++row;
    const std::string_view t = trim(line);
    if (t.empty() || t.front() == '#') continue;
    auto r = split_cells(t);
    if (r.size() != header.size())
      throw ConfigError(path, "row " + std::to_string(row), std::string(t),
                        "has " + std::to_string(r.size()) + " cells but the header has " +
                            std::to_string(header.size()) + " columns");
    cells.push_back(std::move(r));
    rows.push_back(row);
  }
  if (in.bad()) throw ConfigError(path, "file", path, "error while reading file");

  auto column_index = [&](const std::string& name, const char* which) -> size_t {
    for (size_t c = 0; c < header.size(); ++c)
      if (header[c] == name) {
        if (name == "branch")
          throw ConfigError(path, std::string("column ") + which, name, "the branch column cannot be x or y");
        return c;
      }
    throw ConfigError(path, std::string("column ") + which, name,
                      "no such column (the columns are " + join(header) + ")");
  };
  const size_t xc = options.x_column.empty() ? 0 : column_index(options.x_column, "x");
  if (header[xc] == "branch")
    throw ConfigError(path, "column x", header[xc], "the branch column cannot be x");
  size_t yc = header.size();
  if (!options.y_column.empty()) {
    yc = column_index(options.y_column, "y");
  } else {
    // The first column after x that is not auxiliary and looks like a
    // quantity: a unit-named column, or one whose first cell is a number.
    for (size_t c = xc + 1; c < header.size() && yc == header.size(); ++c)
      if (!is_auxiliary_column(header[c]) &&
          (!column_units(header[c]).empty() || (!cells.empty() && parse_number(cells[0][c]))))
        yc = c;
    if (yc == header.size())
      throw ConfigError(path, "column y", join(header),
                        "no numeric column after the x column '" + header[xc] +
                            "' (name one with the y column option)");
  }
  if (yc == xc) throw ConfigError(path, "column y", header[yc], "the y column is the x column");
  size_t bc = header.size();
  for (size_t c = 0; c < header.size(); ++c)
    if (header[c] == "branch") bc = c;

  Curve curve;
  curve.x_name = header[xc];
  curve.y_name = header[yc];
  std::vector<std::string> x_cells;
  for (size_t i = 0; i < cells.size(); ++i) {
    auto number = [&](size_t c) {
      const std::string key = "row " + std::to_string(rows[i]) + ", column " + header[c];
      const auto v = parse_number(cells[i][c]);
      if (!v) throw ConfigError(path, key, cell_text(cells[i][c]), "not a number");
      if (!std::isfinite(*v)) throw ConfigError(path, key, cells[i][c], "must be finite");
      return *v;
    };
    const double xv = number(xc), yv = number(yc);
    Branch b = Branch::Load;
    if (bc < header.size()) {
      const auto parsed = parse_branch(cells[i][bc]);
      if (!parsed)
        throw ConfigError(path, "row " + std::to_string(rows[i]) + ", column branch",
                          cell_text(cells[i][bc]), "unknown branch label (expected load, unload, 0 or 1)");
      b = *parsed;
    }
    curve.add(xv, yv, b);
    x_cells.push_back(cells[i][xc]);
  }
  if (static_cast<long>(curve.size()) < options.min_samples)
    throw ConfigError(path, "rows", std::to_string(curve.size()) + " samples",
                      "too few samples (at least " + std::to_string(options.min_samples) + " needed)");
  if (options.require_monotone) check_monotone(path, curve, rows, x_cells);
  return curve;
}

void write_curve_csv(const std::string& path, const Curve& curve,
                     const std::vector<std::pair<std::string, std::vector<double>>>& extra) {
  if (const std::string problem = curve.validate(); !problem.empty())
    throw ConfigError(path, "curve", "", "cannot write an inconsistent curve: " + problem);
  std::vector<std::string> names = {curve.x_name, curve.y_name, "branch"};
  for (const auto& [name, values] : extra) {
    if (values.size() != curve.size())
      throw ConfigError(path, "column " + name, std::to_string(values.size()) + " values",
                        "an extra column must have one value per sample (" +
                            std::to_string(curve.size()) + ")");
    names.push_back(name);
  }
  for (size_t c = 0; c < names.size(); ++c) {
    if (names[c].empty() || names[c].find_first_of(",\n\r#") != std::string::npos ||
        trim(names[c]) != names[c])
      throw ConfigError(path, "column " + std::to_string(c + 1), names[c],
                        "a column name must be non-empty, without surrounding spaces, and hold no ',', '#' or line break");
    for (size_t d = 0; d < c; ++d)
      if (names[d] == names[c]) throw ConfigError(path, "header", names[c], "duplicate column name");
  }

  namespace fs = std::filesystem;
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw InputError(path + ": cannot open '" + tmp + "' for writing");
    out << join(names, ",") << '\n';
    for (size_t i = 0; i < curve.size(); ++i) {
      out << format_number(curve.x[i]) << ',' << format_number(curve.y[i]) << ','
          << (curve.branch[i] == Branch::Load ? "load" : "unload");
      for (const auto& col : extra) out << ',' << format_number(col.second[i]);
      out << '\n';
    }
    out.flush();
    if (!out) {
      std::error_code ec;
      fs::remove(tmp, ec);
      throw InputError(path + ": error while writing '" + tmp + "'");
    }
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    std::error_code ignored;
    fs::remove(tmp, ignored);
    throw InputError(path + ": cannot rename '" + tmp + "' to it: " + ec.message());
  }
}

double interpolate(const Curve& curve, Branch branch, double at) {
  const Samples s = branch_samples(curve, branch, "interpolate");
  if (s.x.empty() || !std::isfinite(at)) return kNaN;
  if (s.x.size() == 1) return at == s.x[0] ? s.y[0] : kNaN;  // GSL needs two points
  const LinearInterpolant f(s);
  return f.covers(at) ? f.eval(at) : kNaN;
}

double integrate(const Curve& curve, Branch branch, double from, double to) {
  const Samples s = branch_samples(curve, branch, "integrate");
  if (s.x.empty() || !std::isfinite(from) || !std::isfinite(to)) return kNaN;
  if (from == to) return (from >= s.x.front() && from <= s.x.back()) ? 0.0 : kNaN;
  if (s.x.size() == 1) return kNaN;
  const LinearInterpolant f(s);
  if (!f.covers(from) || !f.covers(to)) return kNaN;
  return from < to ? f.integral(from, to) : -f.integral(to, from);
}

}  // namespace knitcal
