#include "reports/gnuplot.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cctype>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <thread>

namespace knitcal {

namespace fs = std::filesystem;

namespace {

// A figure must render within this, or gnuplot is stuck (waiting for input).
constexpr double kTimeoutS = 60.0;

bool executable(const fs::path& p) {
  std::error_code ec;
  return fs::is_regular_file(p, ec) && ::access(p.c_str(), X_OK) == 0;
}

std::string read_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

void write_text(const fs::path& p, const std::string& text) {
  std::ofstream out(p, std::ios::binary);
  out << text;
  out.close();
  if (!out) throw GnuplotError("cannot write " + p.string() + " for gnuplot");
}

// A temporary folder removed when it goes out of scope.
struct TempDir {
  fs::path path;
  explicit TempDir(const fs::path& parent) {
    std::string tmpl = (parent / ".gnuplot-XXXXXX").string();
    if (!::mkdtemp(tmpl.data()))
      throw GnuplotError("cannot create a temporary folder in " + parent.string() + ": " +
                         std::strerror(errno));
    path = tmpl;
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

std::string trim(std::string s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) s.pop_back();
  size_t b = 0;
  while (b < s.size() && std::isspace(static_cast<unsigned char>(s[b]))) ++b;
  return s.substr(b);
}

}  // namespace

std::string find_gnuplot() {
  const char* env = std::getenv("KNITCAL_GNUPLOT");
  const std::string name = env && *env ? env : "gnuplot";
  if (name.find('/') != std::string::npos) {
    if (executable(name)) return fs::absolute(name).string();
    throw GnuplotError("gnuplot not found: KNITCAL_GNUPLOT = '" + name +
                       "' is not an executable file");
  }
  const char* path = std::getenv("PATH");
  std::string dirs = path ? path : "";
  size_t start = 0;
  while (start <= dirs.size()) {
    const size_t end = std::min(dirs.find(':', start), dirs.size());
    const std::string dir = dirs.substr(start, end - start);
    if (!dir.empty() && executable(fs::path(dir) / name)) return (fs::path(dir) / name).string();
    start = end + 1;
  }
  throw GnuplotError("gnuplot not found on PATH (report figures need it: install the "
                     "Debian package gnuplot-nox, or set KNITCAL_GNUPLOT to its path)");
}

std::string gp_quote(const std::string& text) {
  std::string out = "'";
  for (char c : text) {
    if (c == '\'') out += "''";
    else if (c == '\n') out += ' ';
    else out += c;
  }
  return out + "'";
}

std::string gp_range(double lo, double hi, double pad_fraction) {
  if (!std::isfinite(lo) || !std::isfinite(hi)) {
    lo = 0;
    hi = 1;
  }
  if (hi < lo) std::swap(lo, hi);
  double span = hi - lo;
  if (span <= 1e-12 * std::max(1.0, std::max(std::abs(lo), std::abs(hi)))) {
    const double half = std::abs(lo) > 0 ? 0.1 * std::abs(lo) : 1.0;
    lo -= half;
    hi += half;
    span = hi - lo;
    pad_fraction = 0;
  }
  std::ostringstream o;
  o.precision(10);
  o << "[" << lo - pad_fraction * span << ":" << hi + pad_fraction * span << "]";
  return o.str();
}

GnuplotFigure::GnuplotFigure(std::string png_path, int width, int height)
    : png_path_(std::move(png_path)), width_(width), height_(height) {
  script_.precision(10);
}

std::string GnuplotFigure::data(const std::string& name, const std::string& text) {
  for (char c : name)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.'))
      throw std::logic_error("gnuplot data file name '" + name + "' must be plain");
  files_.emplace_back(name, text);
  return "'" + name + "'";
}

void GnuplotFigure::run() const {
  const std::string exe = find_gnuplot();
  const fs::path target = fs::absolute(png_path_);
  const fs::path parent = target.parent_path();
  std::error_code ec;
  if (!fs::is_directory(parent, ec))
    throw GnuplotError(png_path_ + ": folder '" + parent.string() + "' does not exist");
  TempDir tmp(parent);
  for (const auto& [name, text] : files_) write_text(tmp.path / name, text);
  std::ostringstream full;
  full << "set terminal pngcairo noenhanced color rounded font 'Sans," << font_points_ << "' size " << width_
       << "," << height_ << "\n"
       << "set output 'figure.png'\n"
       << "set encoding utf8\n"
       << script_.str() << "\nunset output\n";
  write_text(tmp.path / "script.gp", full.str());

  // fork + exec, with the temporary folder as working directory, stdin from
  // /dev/null (gnuplot must never wait for input), stdout and stderr to a file.
  const std::string dir = tmp.path.string();
  const std::string log = (tmp.path / "gnuplot.log").string();
  const pid_t pid = ::fork();
  if (pid < 0) throw GnuplotError(std::string("cannot start gnuplot: ") + std::strerror(errno));
  if (pid == 0) {
    if (::chdir(dir.c_str()) != 0) ::_exit(126);
    const int in = ::open("/dev/null", O_RDONLY);
    const int out = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (in < 0 || out < 0) ::_exit(126);
    ::dup2(in, 0);
    ::dup2(out, 1);
    ::dup2(out, 2);
    char* const argv[] = {const_cast<char*>("gnuplot"), const_cast<char*>("script.gp"), nullptr};
    ::execv(exe.c_str(), argv);
    ::_exit(127);
  }
  int status = 0;
  const auto t0 = std::chrono::steady_clock::now();
  for (;;) {
    const pid_t r = ::waitpid(pid, &status, WNOHANG);
    if (r == pid) break;
    if (r < 0 && errno != EINTR) throw GnuplotError(std::string("waiting for gnuplot: ") + std::strerror(errno));
    if (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() > kTimeoutS) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, &status, 0);
      throw GnuplotError("gnuplot did not finish " + png_path_ + " within " +
                         std::to_string(static_cast<int>(kTimeoutS)) + " s");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  const std::string message = trim(read_text(log));
  const bool exited_ok = WIFEXITED(status) && WEXITSTATUS(status) == 0;
  if (!message.empty() || !exited_ok) {
    std::string why = message;
    if (why.empty())
      why = WIFEXITED(status) ? "exit status " + std::to_string(WEXITSTATUS(status))
                              : "killed by signal " + std::to_string(WTERMSIG(status));
    if (WIFEXITED(status) && WEXITSTATUS(status) == 127 && message.empty())
      why = "cannot execute " + exe;
    if (why.size() > 4000) why = why.substr(0, 4000) + " ...";
    throw GnuplotError("gnuplot (" + exe + ") failed on " + png_path_ + ":\n" + why);
  }
  const fs::path png = tmp.path / "figure.png";
  const auto bytes = fs::exists(png, ec) ? static_cast<long long>(fs::file_size(png, ec)) : -1;
  if (bytes < 0) throw GnuplotError("gnuplot wrote no PNG for " + png_path_);
  if (bytes <= kMinFigureBytes)
    throw GnuplotError("gnuplot wrote a " + std::to_string(bytes) + "-byte PNG for " + png_path_ +
                       " (at most " + std::to_string(kMinFigureBytes) + " bytes: an empty figure)");
  fs::rename(png, target, ec);
  if (ec) throw GnuplotError("cannot move the figure into place at " + png_path_ + ": " + ec.message());
}

}  // namespace knitcal
