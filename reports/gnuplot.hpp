#pragma once
// Running gnuplot for report figures: a script plus inline data files,
// written to a temporary folder next to the PNG, rendered with the pngcairo
// terminal. gnuplot's stderr is captured: any error or warning it prints (an
// empty range, an unknown keyword, a missing column) fails the figure with
// gnuplot's own message, and the PNG must exist and be larger than 2 KB (a
// smaller one is a blank canvas). The PNG is renamed into place only when it
// passes, so a failed figure leaves nothing behind.
//
// The executable is `gnuplot` on PATH, or the environment variable
// KNITCAL_GNUPLOT when set (a path or a name looked up on PATH).
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace knitcal {

// gnuplot missing, failing, warning, or producing no usable PNG.
class GnuplotError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The smallest PNG accepted as a rendered figure, bytes.
constexpr long long kMinFigureBytes = 2048;

class GnuplotFigure {
 public:
  // A figure to be written to `png_path` at width × height pixels.
  GnuplotFigure(std::string png_path, int width = 900, int height = 600);

  // Adds a data file; the script refers to it by the returned quoted name
  // ('name.dat'), since gnuplot runs inside the temporary folder.
  std::string data(const std::string& name, const std::string& text);
  // The script body (after the terminal and output lines, which run() adds).
  std::ostringstream& script() { return script_; }
  // Font size of the terminal, points.
  void set_font_size(int points) { font_points_ = points; }

  // Renders; throws GnuplotError with gnuplot's message on any failure.
  void run() const;

  const std::string& png_path() const { return png_path_; }

 private:
  std::string png_path_;
  int width_, height_, font_points_ = 11;
  std::vector<std::pair<std::string, std::string>> files_;
  std::ostringstream script_;
};

// The gnuplot executable that would run (absolute path); throws GnuplotError
// "gnuplot not found ..." when there is none.
std::string find_gnuplot();

// A gnuplot string literal: 'text' with single quotes doubled.
std::string gp_quote(const std::string& text);

// "set xrange [a:b]"-style bounds that are never empty: a zero span (one
// sample, a constant) is widened symmetrically, a NaN-only range gives [0:1].
std::string gp_range(double lo, double hi, double pad_fraction = 0.05);

}  // namespace knitcal
