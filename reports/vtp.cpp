#include "reports/vtp.hpp"

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "reports/result_file.hpp"
#include "sim/errors.hpp"

namespace knitcal {

namespace fs = std::filesystem;

namespace {

// VTK's ASCII reader does not accept "nan"; an absent value is written as 0.
double finite_or_zero(double v) { return std::isfinite(v) ? v : 0.0; }

// Values of one DataArray, a few per line.
template <class T, class Get>
void array_body(std::ostream& o, size_t count, Get&& get) {
  for (size_t i = 0; i < count; ++i) {
    o << (i % 9 == 0 ? "\n          " : " ") << static_cast<T>(get(i));
  }
  o << "\n        ";
}

}  // namespace

int parse_frame(const std::string& text, const std::string& source) {
  if (text == "last") return kLastFrame;
  try {
    size_t used = 0;
    const long v = std::stol(text, &used);
    if (used == text.size() && v >= 0 && v < (1L << 30)) return static_cast<int>(v);
  } catch (const std::exception&) {
  }
  throw ConfigError(source, "frame", text, "must be a frame index (0, 1, ...) or 'last'");
}

VtpSummary export_vtp(const std::string& h5_path, int frame, const std::string& out_path) {
  const ResultFile rf = ResultFile::open(h5_path);
  if (!rf.has_model())
    throw InputError(h5_path + ": no swatch model (/topology, /state) to export");
  if (rf.frame_count() == 0) throw InputError(h5_path + ": no frames to export");
  const int k = frame == kLastFrame ? rf.frame_count() - 1 : frame;
  const FrameState st = rf.frame(k);  // throws when out of range
  const FrameState rest = rf.rest();
  const ResultTopology topo = rf.topology();
  const double radius = rf.yarn_radius();
  if (st.x.size() != rest.x.size())
    throw InputError(h5_path + ": " + st.info.group + " has " + std::to_string(st.x.size()) +
                     " nodes, /state has " + std::to_string(rest.x.size()));
  for (const Vec3& p : st.x)
    if (!p.allFinite())
      throw InputError(h5_path + ": " + st.info.group + "/x has a non-finite position");

  // Points: every visit of every pass.
  struct Point {
    int node, slot;
  };
  std::vector<Point> pts;
  std::vector<long long> offsets;
  std::vector<int> pass_of_line;
  for (size_t p = 0; p < topo.pass_nodes.size(); ++p) {
    if (topo.pass_nodes[p].size() < 2) continue;  // a polyline needs two points
    for (size_t v = 0; v < topo.pass_nodes[p].size(); ++v)
      pts.push_back({topo.pass_nodes[p][v], topo.pass_slots[p][v]});
    offsets.push_back(static_cast<long long>(pts.size()));
    pass_of_line.push_back(static_cast<int>(p));
  }
  if (pts.empty()) throw InputError(h5_path + ": the topology has no yarn passes");

  const fs::path target(out_path);
  std::error_code ec;
  if (target.has_parent_path() && !fs::is_directory(target.parent_path(), ec))
    throw InputError(out_path + ": output folder '" + target.parent_path().string() +
                     "' does not exist");
  if (fs::is_directory(target, ec)) throw InputError(out_path + ": is a folder, expected a .vtp file name");
  const std::string tmp = out_path + ".tmp-" + std::to_string(::getpid());

  {
    std::ofstream o(tmp, std::ios::binary);
    if (!o) throw InputError(out_path + ": cannot create the file (is the folder writable?)");
    o.precision(12);
    o << "<?xml version=\"1.0\"?>\n"
      << "<!-- knitcal export of " << fs::path(h5_path).filename().string() << ", frame " << k << " ("
      << st.info.group << ") -->\n"
      << "<VTKFile type=\"PolyData\" version=\"0.1\" byte_order=\"LittleEndian\">\n"
      << "  <PolyData>\n";
    if (std::isfinite(st.info.time))
      o << "    <FieldData>\n"
        << "      <DataArray type=\"Float64\" Name=\"TimeValue\" NumberOfTuples=\"1\" format=\"ascii\">"
        << st.info.time << "</DataArray>\n"
        << "    </FieldData>\n";
    o << "    <Piece NumberOfPoints=\"" << pts.size() << "\" NumberOfVerts=\"0\" NumberOfLines=\""
      << offsets.size() << "\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">\n";
    o << "      <PointData Scalars=\"radius\" Vectors=\"displacement\">\n";
    o << "        <DataArray type=\"Float64\" Name=\"radius\" format=\"ascii\">";
    array_body<double>(o, pts.size(), [&](size_t) { return radius; });
    o << "</DataArray>\n";
    o << "        <DataArray type=\"Float64\" Name=\"arc_s\" format=\"ascii\">";
    array_body<double>(o, pts.size(),
                       [&](size_t i) { return finite_or_zero(st.s[pts[i].node][pts[i].slot == 1 ? 1 : 0]); });
    o << "</DataArray>\n";
    o << "        <DataArray type=\"Int32\" Name=\"node\" format=\"ascii\">";
    array_body<int>(o, pts.size(), [&](size_t i) { return pts[i].node; });
    o << "</DataArray>\n";
    o << "        <DataArray type=\"Float64\" Name=\"displacement\" NumberOfComponents=\"3\" format=\"ascii\">";
    array_body<double>(o, 3 * pts.size(), [&](size_t i) {
      const int n = pts[i / 3].node;
      return st.x[n][i % 3] - rest.x[n][i % 3];
    });
    o << "</DataArray>\n";
    o << "      </PointData>\n";
    o << "      <CellData Scalars=\"pass\">\n"
      << "        <DataArray type=\"Int32\" Name=\"pass\" format=\"ascii\">";
    array_body<int>(o, pass_of_line.size(), [&](size_t i) { return pass_of_line[i]; });
    o << "</DataArray>\n      </CellData>\n";
    o << "      <Points>\n"
      << "        <DataArray type=\"Float64\" Name=\"Points\" NumberOfComponents=\"3\" format=\"ascii\">";
    array_body<double>(o, 3 * pts.size(), [&](size_t i) { return st.x[pts[i / 3].node][i % 3]; });
    o << "</DataArray>\n      </Points>\n";
    o << "      <Lines>\n"
      << "        <DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">";
    array_body<long long>(o, pts.size(), [&](size_t i) { return static_cast<long long>(i); });
    o << "</DataArray>\n"
      << "        <DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">";
    array_body<long long>(o, offsets.size(), [&](size_t i) { return offsets[i]; });
    o << "</DataArray>\n      </Lines>\n";
    o << "    </Piece>\n  </PolyData>\n</VTKFile>\n";
    o.close();
    if (!o) {
      std::remove(tmp.c_str());
      throw InputError(out_path + ": writing failed (disk full?)");
    }
  }
  fs::rename(tmp, target, ec);
  if (ec) {
    std::remove(tmp.c_str());
    throw InputError(out_path + ": cannot rename the finished file into place: " + ec.message());
  }
  VtpSummary s;
  s.path = out_path;
  s.frame = k;
  s.frames = rf.frame_count();
  s.points = static_cast<long long>(pts.size());
  s.lines = static_cast<long long>(offsets.size());
  return s;
}

}  // namespace knitcal
