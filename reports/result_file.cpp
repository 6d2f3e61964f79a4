#include "reports/result_file.hpp"

#include <hdf5.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>

#include "sim/errors.hpp"

namespace knitcal {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// A raw read-only HDF5 handle for what h5::File does not offer: listing a
// group's members and the type class of an attribute.
class RawFile {
 public:
  explicit RawFile(const std::string& path) {
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
    id_ = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  }
  ~RawFile() {
    if (id_ >= 0) H5Fclose(id_);
  }
  RawFile(const RawFile&) = delete;
  RawFile& operator=(const RawFile&) = delete;
  hid_t id() const { return id_; }

 private:
  hid_t id_ = -1;
};

herr_t collect_name(hid_t, const char* name, const H5L_info_t*, void* out) {
  static_cast<std::vector<std::string>*>(out)->push_back(name);
  return 0;
}

// H5T_STRING, H5T_INTEGER, H5T_FLOAT ... of an attribute; H5T_NO_CLASS when absent.
H5T_class_t attr_class(const std::string& file_path, const std::string& object,
                       const std::string& name) {
  RawFile f(file_path);
  if (f.id() < 0) return H5T_NO_CLASS;
  if (object != "/" && H5Lexists(f.id(), object.c_str(), H5P_DEFAULT) <= 0) return H5T_NO_CLASS;
  if (H5Aexists_by_name(f.id(), object.c_str(), name.c_str(), H5P_DEFAULT) <= 0) return H5T_NO_CLASS;
  const hid_t a = H5Aopen_by_name(f.id(), object.c_str(), name.c_str(), H5P_DEFAULT, H5P_DEFAULT);
  if (a < 0) return H5T_NO_CLASS;
  const hid_t t = H5Aget_type(a);
  const H5T_class_t c = H5Tget_class(t);
  H5Tclose(t);
  H5Aclose(a);
  return c;
}

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}

// `yarn_radius_m = 0.00075` in the [swatch] table of the config TOML text.
std::optional<double> radius_from_config(const std::string& toml) {
  std::istringstream in(toml);
  std::string line, table;
  while (std::getline(in, line)) {
    const std::string t = trim(line);
    if (!t.empty() && t.front() == '[') {
      table = t;
      continue;
    }
    if (table != "[swatch]" || t.rfind("yarn_radius_m", 0) != 0) continue;
    const auto eq = t.find('=');
    if (eq == std::string::npos) continue;
    try {
      return std::stod(t.substr(eq + 1));
    } catch (const std::exception&) {
      return std::nullopt;
    }
  }
  return std::nullopt;
}

}  // namespace

std::string to_string(ResultKind kind) {
  switch (kind) {
    case ResultKind::Simulate: return "simulate";
    case ResultKind::Protocol: return "protocol";
    case ResultKind::Fit: return "fit";
    case ResultKind::Swatch: return "swatch";
  }
  return "?";
}

std::vector<std::string> list_group(const std::string& file_path, const std::string& group) {
  std::vector<std::string> names;
  RawFile f(file_path);
  if (f.id() < 0) return names;
  if (group != "/" && H5Lexists(f.id(), group.c_str(), H5P_DEFAULT) <= 0) return names;
  const hid_t g = H5Gopen2(f.id(), group.c_str(), H5P_DEFAULT);
  if (g < 0) return names;  // a dataset, not a group
  hsize_t idx = 0;
  H5Literate(g, H5_INDEX_NAME, H5_ITER_INC, &idx, collect_name, &names);
  H5Gclose(g);
  std::sort(names.begin(), names.end());
  return names;
}

std::vector<std::string> split_list(const std::string& text) {
  std::vector<std::string> out;
  std::string item;
  std::istringstream in(text);
  while (std::getline(in, item, ',')) {
    item = trim(item);
    if (!item.empty()) out.push_back(item);
  }
  return out;
}

ResultFile ResultFile::open(const std::string& path) {
  if (!std::filesystem::exists(path)) throw InputError(path + ": no such file");
  if (std::filesystem::is_directory(path))
    throw InputError(path + ": not a knitcal result (a folder, not a file)");
  if (H5Fis_hdf5(path.c_str()) <= 0)
    throw InputError(path + ": not a knitcal result (not an HDF5 file)");
  h5::File file = h5::File::open(path);
  ResultFile r(std::move(file), path);
  const auto format = r.attr_string("/", "format");
  if (!format || *format != "knitcal")
    throw InputError(path + ": not a knitcal result (root attribute format = " +
                     (format ? "'" + *format + "'" : std::string("absent")) +
                     ", expected 'knitcal')");

  // Frames: the members of /frames in name order (NNNNNN sorts numerically).
  for (const std::string& name : list_group(path, "/frames")) {
    const std::string group = "/frames/" + name;
    if (!r.file_.exists(group + "/x")) continue;
    FrameInfo info;
    info.group = group;
    info.index = static_cast<int>(r.frames_.size());
    info.label = r.attr_string(group, "label").value_or("");
    info.time = r.attr_number(group, "time").value_or(kNaN);
    info.x = r.attr_number(group, "curve_x").value_or(r.attr_number(group, "x").value_or(kNaN));
    r.frames_.push_back(info);
  }
  if (r.frames_.empty() && r.file_.exists("/state/x")) {
    FrameInfo info;
    info.group = "/state";
    info.label = "rest";
    r.frames_.push_back(info);
  }

  const std::string kind = r.root_string("kind");
  const std::string command = r.root_string("command");
  if (kind == "protocol") r.kind_ = ResultKind::Protocol;
  else if (kind == "fit") r.kind_ = ResultKind::Fit;
  else if (kind == "simulate" || command.rfind("simulate", 0) == 0) r.kind_ = ResultKind::Simulate;
  else if (r.file_.exists("/curve")) r.kind_ = ResultKind::Protocol;
  else if (r.file_.exists("/fit")) r.kind_ = ResultKind::Fit;
  else if (r.file_.exists("/frames") && r.frames_.size() > 0 && r.frames_[0].group != "/state")
    r.kind_ = ResultKind::Simulate;
  else if (r.file_.exists("/topology")) r.kind_ = ResultKind::Swatch;
  else
    // Such as a fit's checkpoint (knitcal fit --resume reads it): format
    // knitcal, but none of a result's groups.
    throw InputError(path + ": not a knitcal result (it has no /topology, /curve, /fit or /frames; a fit's "
                            "checkpoint is read by knitcal fit --resume, and its result file is the one to report)");
  return r;
}

std::optional<std::string> ResultFile::attr_string(const std::string& object,
                                                   const std::string& name) const {
  if (!file_.has_attr(object, name)) return std::nullopt;
  const H5T_class_t c = attr_class(path_, object, name);
  if (c == H5T_STRING) return file_.read_attr_string(object, name);
  if (c == H5T_INTEGER) return std::to_string(file_.read_attr_int(object, name));
  if (c == H5T_FLOAT) {
    std::ostringstream o;
    o << file_.read_attr_double(object, name);
    return o.str();
  }
  return std::nullopt;
}

std::optional<double> ResultFile::attr_number(const std::string& object,
                                              const std::string& name) const {
  if (!file_.has_attr(object, name)) return std::nullopt;
  const H5T_class_t c = attr_class(path_, object, name);
  if (c == H5T_FLOAT || c == H5T_INTEGER) return file_.read_attr_double(object, name);
  if (c == H5T_STRING) {
    try {
      return std::stod(file_.read_attr_string(object, name));
    } catch (const std::exception&) {
      return std::nullopt;
    }
  }
  return std::nullopt;
}

std::string ResultFile::root_string(const std::string& name) const {
  return attr_string("/", name).value_or("");
}

std::vector<double> ResultFile::doubles_if(const std::string& dataset) const {
  if (!file_.exists(dataset)) return {};
  return file_.read_doubles(dataset);
}

bool ResultFile::has_model() const {
  return file_.exists("/topology/pass_offsets") && file_.exists("/topology/pass_visit_node") &&
         file_.exists("/state/x");
}

ResultTopology ResultFile::topology() const {
  if (!has_model())
    throw InputError(path_ + ": no swatch model (/topology, /state) in this " +
                     to_string(kind_) + " file");
  ResultTopology t;
  t.courses = static_cast<int>(attr_number("/topology", "courses").value_or(0));
  t.wales = static_cast<int>(attr_number("/topology", "wales").value_or(0));
  t.pattern = attr_string("/topology", "pattern").value_or("");
  const auto offsets = file_.read_ints("/topology/pass_offsets");
  const auto nodes = file_.read_ints("/topology/pass_visit_node");
  const auto slots = file_.exists("/topology/pass_visit_slot")
                         ? file_.read_ints("/topology/pass_visit_slot")
                         : std::vector<std::int32_t>(nodes.size(), 0);
  std::vector<std::uint64_t> dims;
  file_.read_doubles("/state/x", &dims);
  const int n = dims.empty() ? 0 : static_cast<int>(dims[0]);
  for (size_t p = 0; p + 1 < offsets.size(); ++p) {
    const int a = offsets[p], b = offsets[p + 1];
    if (a < 0 || b < a || b > static_cast<int>(nodes.size()))
      throw InputError(path_ + ": /topology/pass_offsets is inconsistent at pass " + std::to_string(p));
    std::vector<int> pn, ps;
    for (int k = a; k < b; ++k) {
      if (nodes[k] < 0 || nodes[k] >= n)
        throw InputError(path_ + ": /topology/pass_visit_node[" + std::to_string(k) +
                         "] = " + std::to_string(nodes[k]) + " is not a node (" +
                         std::to_string(n) + " nodes)");
      pn.push_back(nodes[k]);
      ps.push_back(k < static_cast<int>(slots.size()) ? slots[k] : 0);
    }
    t.pass_nodes.push_back(std::move(pn));
    t.pass_slots.push_back(std::move(ps));
  }
  if (file_.exists("/topology/node_loop")) {
    const auto nl = file_.read_ints("/topology/node_loop");
    t.node_loop.assign(nl.begin(), nl.end());
  }
  t.node_loop.resize(n, -1);
  auto ints = [&](const std::string& name, std::vector<int>& out) {
    if (!file_.exists(name)) return;
    const auto v = file_.read_ints(name);
    out.assign(v.begin(), v.end());
  };
  ints("/topology/loop_course", t.loop_course);
  ints("/topology/loop_wale", t.loop_wale);
  ints("/topology/loop_stitch", t.loop_stitch);
  if (file_.exists("/topology/loop_head_nodes")) {
    const auto h = file_.read_ints("/topology/loop_head_nodes");
    for (size_t i = 0; i + 3 < h.size(); i += 4) t.loop_heads.push_back({h[i], h[i + 1], h[i + 2], h[i + 3]});
  }
  if (file_.exists("/topology/stitch_contacts")) {
    std::vector<std::uint64_t> d;
    const auto sc = file_.read_ints("/topology/stitch_contacts", &d);
    if (d.size() == 2 && d[1] == 10)
      for (size_t i = 0; i < d[0]; ++i) {
        std::array<int, 10> row;
        for (int k = 0; k < 10; ++k) row[k] = sc[10 * i + k];
        t.stitch_contacts.push_back(row);
      }
  }
  if (t.wales <= 0 && !t.loop_wale.empty())
    t.wales = 1 + *std::max_element(t.loop_wale.begin(), t.loop_wale.end());
  if (t.courses <= 0 && !t.loop_course.empty())
    t.courses = 1 + *std::max_element(t.loop_course.begin(), t.loop_course.end());
  return t;
}

double ResultFile::yarn_radius() const {
  if (auto r = attr_number("/parameters", "yarn_radius"); r && *r > 0) return *r;
  if (auto c = attr_string("/", "config"))
    if (auto r = radius_from_config(*c); r && *r > 0) return *r;
  throw InputError(path_ + ": no yarn radius (/parameters yarn_radius or [swatch] yarn_radius_m)");
}

FrameState ResultFile::read_state(const FrameInfo& info) const {
  FrameState st;
  st.info = info;
  std::vector<std::uint64_t> dims;
  const auto x = file_.read_doubles(info.group + "/x", &dims);
  if (dims.size() != 2 || dims[1] != 3)
    throw InputError(path_ + ": " + info.group + "/x is not a (nodes × 3) array");
  st.x.resize(dims[0]);
  for (size_t i = 0; i < dims[0]; ++i) st.x[i] = Vec3(x[3 * i], x[3 * i + 1], x[3 * i + 2]);
  st.s.assign(dims[0], {kNaN, kNaN});
  if (file_.exists(info.group + "/s")) {
    std::vector<std::uint64_t> sd;
    const auto s = file_.read_doubles(info.group + "/s", &sd);
    if (sd.size() == 2 && sd[1] == 2 && sd[0] == dims[0])
      for (size_t i = 0; i < dims[0]; ++i) st.s[i] = {s[2 * i], s[2 * i + 1]};
  }
  return st;
}

FrameState ResultFile::frame(int index) const {
  if (index < 0 || index >= frame_count())
    throw InputError(path_ + ": frame " + std::to_string(index) + " out of range (" +
                     std::to_string(frame_count()) + " frame" + (frame_count() == 1 ? "" : "s") +
                     (frame_count() > 0 ? ", 0.." + std::to_string(frame_count() - 1) : "") + ")");
  return read_state(frames_[index]);
}

FrameState ResultFile::rest() const {
  if (!file_.exists("/state/x")) throw InputError(path_ + ": no rest state /state/x");
  FrameInfo info;
  info.group = "/state";
  info.label = "rest";
  return read_state(info);
}

int ResultFile::rest_frame() const {
  for (const auto& f : frames_)
    if (f.label == "start") return f.index;
  return 0;
}

int ResultFile::extreme_frame() const {
  for (const auto& f : frames_)
    if (f.label == "extreme") return f.index;
  return frame_count() - 1;
}

std::optional<CurveData> ResultFile::curve() const {
  if (!file_.exists("/curve/x") || !file_.exists("/curve/y")) return std::nullopt;
  CurveData c;
  c.x = file_.read_doubles("/curve/x");
  c.y = file_.read_doubles("/curve/y");
  if (c.x.size() != c.y.size())
    throw InputError(path_ + ": /curve/x and /curve/y differ in length (" +
                     std::to_string(c.x.size()) + " and " + std::to_string(c.y.size()) + ")");
  if (file_.exists("/curve/branch")) {
    const auto b = file_.read_ints("/curve/branch");
    c.branch.assign(b.begin(), b.end());
  }
  c.branch.resize(c.x.size(), 0);
  c.x_name = attr_string("/curve", "x_name").value_or("x");
  c.y_name = attr_string("/curve", "y_name").value_or("y");
  c.complete = attr_number("/curve", "complete").value_or(1) != 0;
  c.stop_reason = attr_string("/curve", "stop_reason").value_or("");
  for (const char* term : {"stretch", "bending", "wrapping", "stitch_length", "loop_contact", "friction", "gravity"}) {
    const std::string path = std::string("/curve/energy_") + term;
    if (!file_.exists(path)) continue;
    auto values = file_.read_doubles(path);
    if (values.size() != c.x.size())
      throw InputError(path_ + ": " + path + " has " + std::to_string(values.size()) + " values for " +
                       std::to_string(c.x.size()) + " curve samples");
    c.energies.emplace_back(term, std::move(values));
  }
  return c;
}

std::vector<KesEntry> ResultFile::kes() const {
  std::vector<KesEntry> out;
  if (!file_.exists("/kes")) return out;
  for (const char* name : {"EMT", "LT", "WT", "RT", "G", "2HG", "2HG5", "B", "2HB"}) {
    const std::string n = name;
    const auto si = attr_number("/kes", n);
    const auto kes = attr_number("/kes", n + "_kes");
    if (!si && !kes) continue;
    KesEntry e;
    e.name = n;
    e.si = si.value_or(kNaN);
    e.kes = kes.value_or(kNaN);
    e.si_units = attr_string("/kes", n + "_units").value_or("");
    e.kes_units = attr_string("/kes", n + "_kes_units").value_or("");
    e.note = attr_string("/kes", n + "_note").value_or("");
    out.push_back(e);
  }
  return out;
}

std::optional<RegimesData> ResultFile::regimes() const {
  if (!file_.exists("/regimes/breaks") || !file_.exists("/regimes/slopes")) return std::nullopt;
  RegimesData r;
  r.breaks = file_.read_doubles("/regimes/breaks");
  r.slopes = file_.read_doubles("/regimes/slopes");
  r.intercepts = doubles_if("/regimes/intercepts");
  if (r.breaks.size() != 2 || r.slopes.size() != 3) return std::nullopt;
  if (r.intercepts.size() != 3) r.intercepts.clear();
  return r;
}

std::optional<ReleaseData> ResultFile::release() const {
  if (!file_.exists("/release")) return std::nullopt;
  ReleaseData r;
  r.time_s = doubles_if("/release/time_s");
  r.strain = doubles_if("/release/strain");
  if (r.time_s.size() != r.strain.size()) {
    r.time_s.clear();
    r.strain.clear();
  }
  r.residual_strain_at_release = attr_number("/release", "residual_strain_at_release").value_or(kNaN);
  r.residual_strain_after_recovery =
      attr_number("/release", "residual_strain_after_recovery").value_or(kNaN);
  r.mean_sliding_m = attr_number("/release", "mean_sliding_m").value_or(kNaN);
  return r;
}

std::optional<RelaxData> ResultFile::relax() const {
  if (!file_.exists("/relax")) return std::nullopt;
  RelaxData r;
  r.loop_width_m = attr_number("/relax", "loop_width_m").value_or(kNaN);
  r.loop_height_m = attr_number("/relax", "loop_height_m").value_or(kNaN);
  r.width_shrinkage = attr_number("/relax", "width_shrinkage").value_or(kNaN);
  r.height_shrinkage = attr_number("/relax", "height_shrinkage").value_or(kNaN);
  return r;
}

std::optional<FitData> ResultFile::fit() const {
  if (!file_.exists("/fit")) return std::nullopt;
  FitData f;
  f.names = split_list(attr_string("/fit", "names").value_or(""));
  f.value = doubles_if("/fit/value");
  if (f.names.empty())
    for (size_t i = 0; i < f.value.size(); ++i) f.names.push_back("p" + std::to_string(i));
  const size_t p = f.names.size();
  f.units = split_list(attr_string("/fit", "units").value_or(""));
  if (f.units.size() != p) f.units.clear();
  if (auto c = attr_number("/fit", "converged")) f.converged = *c != 0;
  f.message = attr_string("/fit", "message").value_or("");
  f.final_cost = attr_number("/fit", "cost").value_or(kNaN);
  f.residual_sigma = attr_number("/fit", "residual_sigma").value_or(kNaN);
  f.simulations = attr_number("/fit", "simulations").value_or(kNaN);
  f.wall = attr_number("/fit", "wall_s").value_or(kNaN);
  auto sized = [&](const std::string& ds) {
    auto v = doubles_if(ds);
    if (v.size() != p) v.clear();
    return v;
  };
  f.value = sized("/fit/value");
  f.std = sized("/fit/std");
  f.start = sized("/fit/start");
  f.lower = sized("/fit/lower");
  f.upper = sized("/fit/upper");
  f.correlation = doubles_if("/fit/correlation");
  if (f.correlation.size() != p * p) f.correlation.clear();
  if (file_.exists("/fit/determined")) {
    const auto d = file_.read_ints("/fit/determined");
    if (d.size() == p) f.determined.assign(d.begin(), d.end());
  }
  f.std_jacobian = split_list(attr_string("/fit", "std_jacobian").value_or(""));
  if (f.std_jacobian.size() != p) f.std_jacobian.clear();
  if (file_.exists("/fit/std_reliable")) {
    const auto d = file_.read_ints("/fit/std_reliable");
    if (d.size() == p) f.std_reliable.assign(d.begin(), d.end());
  }
  f.iteration = doubles_if("/history/iteration");  // int32 in the file: HDF5 converts
  f.cost = doubles_if("/history/cost");
  f.wall_s = doubles_if("/history/wall_s");
  if (f.iteration.size() != f.cost.size()) {
    f.iteration.clear();
    for (size_t i = 0; i < f.cost.size(); ++i) f.iteration.push_back(static_cast<double>(i));
  }
  if (f.wall_s.size() != f.cost.size()) f.wall_s.clear();
  for (const std::string& name : list_group(path_, "/targets")) {
    const std::string g = "/targets/" + name;
    FitTarget t;
    t.name = name;
    t.x = doubles_if(g + "/x");
    t.y_target = doubles_if(g + "/y_target");
    t.y_fit = doubles_if(g + "/y_fit");
    if (t.x.empty() || t.y_target.size() != t.x.size()) continue;
    if (t.y_fit.size() != t.x.size()) t.y_fit.clear();
    t.x_name = attr_string(g, "x_name").value_or("x");
    t.y_name = attr_string(g, "y_name").value_or("y");
    t.rms = attr_number(g, "rms").value_or(kNaN);
    t.relative_rms = attr_number(g, "relative_rms").value_or(kNaN);
    f.targets.push_back(std::move(t));
  }
  return f;
}

std::optional<EnergyData> ResultFile::energy() const {
  if (!file_.exists("/energy/per_term") || !file_.exists("/energy/time")) return std::nullopt;
  EnergyData e;
  e.time = file_.read_doubles("/energy/time");
  std::vector<std::uint64_t> dims;
  const auto table = file_.read_doubles("/energy/per_term", &dims);
  if (dims.size() != 2 || dims[0] != e.time.size()) return std::nullopt;
  e.columns = split_list(attr_string("/energy/per_term", "columns").value_or(""));
  const size_t nt = dims[1];
  for (size_t k = e.columns.size(); k < nt; ++k) e.columns.push_back("term" + std::to_string(k));
  e.columns.resize(nt);
  e.values.assign(nt, std::vector<double>(dims[0]));
  for (size_t f = 0; f < dims[0]; ++f)
    for (size_t k = 0; k < nt; ++k) e.values[k][f] = table[f * nt + k];
  return e;
}

}  // namespace knitcal
