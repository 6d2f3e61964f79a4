#pragma once
// Reading knitcal result files for reports and export: whatever kind of run
// wrote them (simulate, protocol, fit, swatch), the groups a report shows.
//
// Every knitcal result carries the root attribute format = "knitcal"; a file
// without it is rejected with InputError ("FILE: not a knitcal result"). The
// kind is the root attribute `kind` ("protocol", "fit") when present, else
// "simulate" when `command` starts with "simulate" or there are frames, else
// "swatch" (a model alone). Groups that a file lacks are absent from the
// reader's answers (std::nullopt / empty), never an error: protocol and fit
// files are written by other stages and may carry more or less than this
// reader knows about.
#include <array>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "sim/hdf5_io.hpp"
#include "sim/types.hpp"

namespace knitcal {

enum class ResultKind { Simulate, Protocol, Fit, Swatch };
std::string to_string(ResultKind kind);

// The yarn polylines of /topology: pass p visits nodes[p][k] through slot
// slots[p][k] (0 = u, the head pass; 1 = v, the leg pass).
struct ResultTopology {
  int courses = 0, wales = 0;
  std::string pattern;
  std::vector<std::vector<int>> pass_nodes, pass_slots;
  std::vector<int> node_loop;                  // per node: the loop whose head it is
  std::vector<int> loop_course, loop_wale, loop_stitch;
  std::vector<std::array<int, 4>> loop_heads;  // H1..H4 node indices
  // Rows of /topology/stitch_contacts: q0, q1, pass_u, pass_v, x2, x3, x4,
  // x5, loop, stitch (−1 where a pass ends).
  std::vector<std::array<int, 10>> stitch_contacts;
  int num_nodes() const { return static_cast<int>(node_loop.size()); }
  int loop_index(int course, int wale) const { return course * wales + wale; }
};

// One saved state: /frames/NNNNNN (or /state for a file without frames).
struct FrameInfo {
  std::string group;   // "/frames/000003" or "/state"
  int index = 0;
  std::string label;   // attribute `label` (protocol files), else empty
  double time = std::numeric_limits<double>::quiet_NaN();  // attribute `time`, s
  double x = std::numeric_limits<double>::quiet_NaN();     // attribute `curve_x` (or `x`)
};

struct FrameState {
  FrameInfo info;
  std::vector<Vec3> x;                      // per node, m
  std::vector<std::array<double, 2>> s;     // per node, arc coordinates u, v (m; NaN: absent)
};

struct CurveData {
  std::vector<double> x, y;
  std::vector<int> branch;                  // 0 load, 1 unload
  std::string x_name = "x", y_name = "y";
  bool complete = true;
  std::string stop_reason;
  // Per-sample elastic energy of each force term (/curve/energy_NAME, J),
  // where the run recorded them: (term name, values aligned with x).
  std::vector<std::pair<std::string, std::vector<double>>> energies;
};

struct KesEntry {
  std::string name;
  double si = std::numeric_limits<double>::quiet_NaN();
  std::string si_units;
  double kes = std::numeric_limits<double>::quiet_NaN();
  std::string kes_units;
  std::string note;
};

// Rib tensile regimes: two break strains and three slopes (N/m per unit
// strain); intercepts when the file has them, else empty.
struct RegimesData {
  std::vector<double> breaks, slopes, intercepts;
};

struct ReleaseData {
  std::vector<double> time_s, strain;
  double residual_strain_at_release = std::numeric_limits<double>::quiet_NaN();
  double residual_strain_after_recovery = std::numeric_limits<double>::quiet_NaN();
  double mean_sliding_m = std::numeric_limits<double>::quiet_NaN();
};

// The relax protocol's loop size after relaxing.
struct RelaxData {
  double loop_width_m = std::numeric_limits<double>::quiet_NaN();
  double loop_height_m = std::numeric_limits<double>::quiet_NaN();
  double width_shrinkage = std::numeric_limits<double>::quiet_NaN();
  double height_shrinkage = std::numeric_limits<double>::quiet_NaN();
};

struct FitTarget {
  std::string name;
  std::vector<double> x, y_target, y_fit;
  std::string x_name = "x", y_name = "y";
  double rms = std::numeric_limits<double>::quiet_NaN();
  double relative_rms = std::numeric_limits<double>::quiet_NaN();
};

struct FitData {
  std::vector<std::string> names;
  std::vector<std::string> units;                       // per parameter, or empty
  // /fit attributes (NaN / empty when absent).
  std::optional<bool> converged;
  std::string message;
  double final_cost = std::numeric_limits<double>::quiet_NaN();
  double residual_sigma = std::numeric_limits<double>::quiet_NaN();
  double simulations = std::numeric_limits<double>::quiet_NaN();
  double wall = std::numeric_limits<double>::quiet_NaN();  // s
  std::vector<double> value, std, start, lower, upper;  // each empty or of size p
  std::vector<double> correlation;                      // p × p row-major, or empty
  std::vector<int> determined;                          // p (1 determined) or empty
  std::vector<std::string> std_jacobian;                // p (where each std's column came from) or empty
  std::vector<int> std_reliable;                        // p (0: the std rests on rough differences) or empty
  std::vector<double> iteration, cost, wall_s;          // /history
  std::vector<FitTarget> targets;
  size_t size() const { return names.size(); }
};

struct EnergyData {
  std::vector<double> time;                 // per frame, s
  std::vector<std::string> columns;         // term names
  std::vector<std::vector<double>> values;  // [column][frame], J
};

class ResultFile {
 public:
  // Opens and checks the file: missing, not HDF5 or without format =
  // "knitcal" → InputError naming the file.
  static ResultFile open(const std::string& path);

  const std::string& path() const { return path_; }
  ResultKind kind() const { return kind_; }
  std::string root_string(const std::string& name) const;  // "" when absent
  // An attribute as text or as a number, whatever its stored type; nullopt
  // when absent (or a number that does not parse).
  std::optional<std::string> attr_string(const std::string& object, const std::string& name) const;
  std::optional<double> attr_number(const std::string& object, const std::string& name) const;
  const h5::File& h5() const { return file_; }

  // Topology, rest state and yarn radius; has_model() false for a fit file
  // without model groups.
  bool has_model() const;
  ResultTopology topology() const;
  double yarn_radius() const;               // m (/parameters yarn_radius, else config TOML)

  // Saved states, in order; a file without /frames has the one /state.
  const std::vector<FrameInfo>& frames() const { return frames_; }
  int frame_count() const { return static_cast<int>(frames_.size()); }
  // Throws InputError "FILE: frame K out of range (N frames, 0..N-1)".
  FrameState frame(int index) const;
  FrameState rest() const;                  // /state
  // The frame shown as "rest": label "start", else the first.
  int rest_frame() const;
  // The frame of largest deformation: label "extreme", else the last.
  int extreme_frame() const;

  std::optional<CurveData> curve() const;
  std::vector<KesEntry> kes() const;        // figures present in /kes, KES order
  std::optional<RegimesData> regimes() const;
  std::optional<ReleaseData> release() const;
  std::optional<RelaxData> relax() const;
  std::optional<FitData> fit() const;
  std::optional<EnergyData> energy() const;

 private:
  ResultFile(h5::File file, std::string path) : file_(std::move(file)), path_(std::move(path)) {}
  std::vector<double> doubles_if(const std::string& dataset) const;
  FrameState read_state(const FrameInfo& info) const;

  h5::File file_;
  std::string path_;
  ResultKind kind_ = ResultKind::Swatch;
  std::vector<FrameInfo> frames_;
};

// Names of the members (groups and datasets) of `group` in an HDF5 file, in
// name order; empty when the group is absent.
std::vector<std::string> list_group(const std::string& file_path, const std::string& group);

// Splits "a, b,c" into {"a", "b", "c"} (trimmed, empty items dropped).
std::vector<std::string> split_list(const std::string& text);

}  // namespace knitcal
