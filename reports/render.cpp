#include "reports/render.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>

#include "reports/gnuplot.hpp"
#include "sim/errors.hpp"

namespace knitcal {

namespace {

// Columns of /topology/stitch_contacts.
enum Col { kQ0 = 0, kQ1, kPassU, kPassV, kX2, kX3, kX4, kX5, kLoop, kStitch };

// Unit normal of the fabric at every loop: (∂c/∂wale) × (∂c/∂course) from
// the centroids c of the neighbouring loops (central differences, one-sided
// at the edges). For the flat layout (wales along +x, courses along +y) this
// is +z. A degenerate estimate falls back to +z.
std::vector<Vec3> loop_normals(const ResultTopology& t, const std::vector<Vec3>& x) {
  const int nl = static_cast<int>(t.loop_course.size());
  std::vector<Vec3> centroid(nl, Vec3::Zero());
  std::vector<int> count(nl, 0);
  if (static_cast<int>(t.loop_heads.size()) == nl) {
    for (int l = 0; l < nl; ++l)
      for (int h : t.loop_heads[l])
        if (h >= 0 && h < static_cast<int>(x.size())) {
          centroid[l] += x[h];
          ++count[l];
        }
  } else {
    for (int i = 0; i < static_cast<int>(t.node_loop.size()); ++i)
      if (t.node_loop[i] >= 0 && t.node_loop[i] < nl) {
        centroid[t.node_loop[i]] += x[i];
        ++count[t.node_loop[i]];
      }
  }
  for (int l = 0; l < nl; ++l)
    if (count[l] > 0) centroid[l] /= count[l];
  std::map<std::pair<int, int>, int> at;
  for (int l = 0; l < nl; ++l)
    if (count[l] > 0) at[{t.loop_course[l], t.loop_wale[l]}] = l;
  auto find = [&](int r, int w) {
    auto it = at.find({r, w});
    return it == at.end() ? -1 : it->second;
  };
  std::vector<Vec3> normal(nl, Vec3::UnitZ());
  for (int l = 0; l < nl; ++l) {
    if (count[l] == 0) continue;
    const int r = t.loop_course[l], w = t.loop_wale[l];
    auto diff = [&](int a, int b) -> Vec3 {
      const int la = a >= 0 ? a : l, lb = b >= 0 ? b : l;
      return centroid[la] - centroid[lb];
    };
    const Vec3 tw = diff(find(r, w + 1), find(r, w - 1));
    const Vec3 tc = diff(find(r + 1, w), find(r - 1, w));
    const Vec3 n = tw.cross(tc);
    if (n.norm() > 1e-12 * std::max(1e-30, tw.squaredNorm() + tc.squaredNorm()) && n.norm() > 0)
      normal[l] = n.normalized();
  }
  return normal;
}

// Closest points of the lines a + s(b − a) and c + t(d − c): returns
// p_ab − p_cd (the midpoints' difference when the lines are parallel).
Vec3 skew_offset(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {
  const Vec3 u = b - a, v = d - c, w0 = a - c;
  const double A = u.dot(u), B = u.dot(v), C = v.dot(v), D = u.dot(w0), E = v.dot(w0);
  const double den = A * C - B * B;
  if (A <= 0 || C <= 0 || den <= 1e-12 * A * C) return 0.5 * (a + b) - 0.5 * (c + d);
  const double s = (B * E - C * D) / den, t = (A * E - B * D) / den;
  return (a + s * u) - (c + t * v);
}

Vec3 node_or(const std::vector<Vec3>& x, int node, int fallback) {
  return x[node >= 0 && node < static_cast<int>(x.size()) ? node : fallback];
}

Vec3 contact_normal(const std::vector<Vec3>& normals, const ResultTopology& t,
                    const std::array<int, 10>& c) {
  Vec3 n = Vec3::Zero();
  const int head_loop = c[kQ0] < static_cast<int>(t.node_loop.size()) ? t.node_loop[c[kQ0]] : -1;
  if (head_loop >= 0 && head_loop < static_cast<int>(normals.size())) n += normals[head_loop];
  if (c[kLoop] >= 0 && c[kLoop] < static_cast<int>(normals.size())) n += normals[c[kLoop]];
  return n.norm() > 0 ? n.normalized() : Vec3::UnitZ();
}

}  // namespace

std::vector<std::vector<Vec3>> contact_offsets(const ResultTopology& t,
                                               const std::vector<Vec3>& rest,
                                               const std::vector<Vec3>& x, double radius) {
  const int n = static_cast<int>(x.size());
  if (static_cast<int>(rest.size()) != n)
    throw InputError("rendering: rest state has " + std::to_string(rest.size()) +
                     " nodes, the frame " + std::to_string(n));
  const std::vector<Vec3> rest_normals = loop_normals(t, rest);
  const std::vector<Vec3> normals = loop_normals(t, x);
  // Per node: the offset of its slot-u pass (the slot-v pass gets the opposite).
  std::vector<Vec3> offset_u(n, Vec3::Zero());
  for (const auto& c : t.stitch_contacts) {
    if (c[kQ0] < 0 || c[kQ0] >= n || c[kQ1] < 0 || c[kQ1] >= n) continue;
    const Vec3 nr = contact_normal(rest_normals, t, c);
    const Vec3 w = skew_offset(node_or(rest, c[kX4], c[kQ0]), node_or(rest, c[kX5], c[kQ1]),
                               node_or(rest, c[kX2], c[kQ0]), node_or(rest, c[kX3], c[kQ1]));
    double side = w.dot(nr);
    if (std::abs(side) < 1e-9 * radius) {
      // Chords that meet: the leg (v) lies in front for a knit stitch, behind for a purl one.
      side = c[kStitch] >= 0 ? -1.0 : 1.0;
    }
    const Vec3 off = (side > 0 ? 1.0 : -1.0) * radius * contact_normal(normals, t, c);
    offset_u[c[kQ0]] = off;
    offset_u[c[kQ1]] = off;
  }
  std::vector<std::vector<Vec3>> out(t.pass_nodes.size());
  for (size_t p = 0; p < t.pass_nodes.size(); ++p) {
    out[p].resize(t.pass_nodes[p].size(), Vec3::Zero());
    for (size_t k = 0; k < t.pass_nodes[p].size(); ++k) {
      const int node = t.pass_nodes[p][k];
      out[p][k] = t.pass_slots[p][k] == 0 ? offset_u[node] : Vec3(-offset_u[node]);
    }
  }
  return out;
}

std::vector<Vec3> catmull_rom(const std::vector<Vec3>& input, int samples) {
  samples = std::max(1, samples);
  // Drop repeated points: a zero-length segment has no direction.
  std::vector<Vec3> p;
  for (const Vec3& q : input)
    if (p.empty() || (q - p.back()).norm() > 1e-15) p.push_back(q);
  if (p.size() < 2) return p;
  const size_t m = p.size();
  auto at = [&](long i) -> Vec3 {
    if (i < 0) return 2 * p[0] - p[1];
    if (i >= static_cast<long>(m)) return 2 * p[m - 1] - p[m - 2];
    return p[i];
  };
  std::vector<Vec3> out;
  out.reserve((m - 1) * samples + 1);
  for (size_t i = 0; i + 1 < m; ++i) {
    const Vec3 p0 = at(static_cast<long>(i) - 1), p1 = p[i], p2 = p[i + 1], p3 = at(static_cast<long>(i) + 2);
    // Centripetal knots: t_{k+1} = t_k + |p_{k+1} − p_k|^½.
    auto knot = [](const Vec3& a, const Vec3& b) { return std::max(std::sqrt((b - a).norm()), 1e-12); };
    const double t0 = 0, t1 = t0 + knot(p0, p1), t2 = t1 + knot(p1, p2), t3 = t2 + knot(p2, p3);
    for (int j = 0; j < samples; ++j) {
      const double t = t1 + (t2 - t1) * j / samples;
      const Vec3 a1 = (t1 - t) / (t1 - t0) * p0 + (t - t0) / (t1 - t0) * p1;
      const Vec3 a2 = (t2 - t) / (t2 - t1) * p1 + (t - t1) / (t2 - t1) * p2;
      const Vec3 a3 = (t3 - t) / (t3 - t2) * p2 + (t - t2) / (t3 - t2) * p3;
      const Vec3 b1 = (t2 - t) / (t2 - t0) * a1 + (t - t0) / (t2 - t0) * a2;
      const Vec3 b2 = (t3 - t) / (t3 - t1) * a2 + (t - t1) / (t3 - t1) * a3;
      out.push_back((t2 - t) / (t2 - t1) * b1 + (t - t1) / (t2 - t1) * b2);
    }
  }
  out.push_back(p.back());
  return out;
}

Centrelines smooth_centrelines(const ResultTopology& t, const std::vector<Vec3>& rest,
                               const std::vector<Vec3>& x, double radius,
                               const SmoothingOptions& options) {
  std::vector<std::vector<Vec3>> offsets;
  if (options.offset_contacts) offsets = contact_offsets(t, rest, x, radius);
  Centrelines lines;
  for (size_t p = 0; p < t.pass_nodes.size(); ++p) {
    std::vector<Vec3> pts;
    for (size_t k = 0; k < t.pass_nodes[p].size(); ++k) {
      Vec3 q = x[t.pass_nodes[p][k]];
      if (options.offset_contacts) q += offsets[p][k];
      pts.push_back(q);
    }
    lines.push_back(catmull_rom(pts, options.samples_per_segment));
  }
  return lines;
}

void bounds(const Centrelines& lines, Vec3& lo, Vec3& hi) {
  lo = Vec3::Constant(std::numeric_limits<double>::infinity());
  hi = -lo;
  for (const auto& l : lines)
    for (const Vec3& p : l) {
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
  if (!(lo.array() <= hi.array()).all()) lo = hi = Vec3::Zero();
}

namespace {

// A viridis-like palette for z: dark (back) to bright (front).
const char* kDepthPalette =
    "set palette defined (0 '#30123b', 0.2 '#4662d7', 0.4 '#36aaf9', 0.6 '#1ae4b6', "
    "0.8 '#a2fc3c', 1 '#fabb39')\n";

void check_lines(const Centrelines& lines) {
  size_t points = 0;
  for (const auto& l : lines) {
    points += l.size();
    for (const Vec3& p : l)
      if (!p.allFinite()) throw InputError("rendering: a yarn point is not finite (NaN in the state?)");
  }
  if (points < 2) throw InputError("rendering: no yarn to draw");
}

// Checked lines' bounding box, grown by the tube radius.
void tube_bounds(const Centrelines& lines, double radius, Vec3& lo, Vec3& hi) {
  check_lines(lines);
  bounds(lines, lo, hi);
  lo -= Vec3::Constant(radius);
  hi += Vec3::Constant(radius);
}

}  // namespace

namespace {

// Rings of a tube of radius r around every centreline: per yarn, per
// centreline sample, `sides` points. The ring frame is parallel transported
// along the curve so the tube does not twist.
struct Tubes {
  int sides = 8;
  std::vector<std::vector<std::vector<Vec3>>> rings;  // [yarn][sample][side]
  std::vector<std::vector<double>> centre_z;          // [yarn][sample]
};

Tubes tubes(const Centrelines& lines, double r) {
  Tubes out;
  size_t samples = 0;
  for (const auto& l : lines) samples += l.size();
  // Keep a big swatch's mesh around 150 000 quadrilaterals.
  out.sides = samples * 12 <= 40000 ? 12 : samples * 8 <= 150000 ? 8 : samples * 6 <= 150000 ? 6 : 4;
  for (const auto& l : lines) {
    if (l.size() < 2) continue;
    std::vector<std::vector<Vec3>> rings;
    std::vector<double> zc;
    Vec3 normal = Vec3::Zero();
    for (size_t i = 0; i < l.size(); ++i) {
      const Vec3 t = (l[std::min(i + 1, l.size() - 1)] - l[i == 0 ? 0 : i - 1]).normalized();
      auto any_normal = [&] {
        return Vec3(std::abs(t.z()) < 0.9 ? t.cross(Vec3::UnitZ()) : t.cross(Vec3::UnitX()));
      };
      if (i == 0) normal = any_normal();
      normal = normal - normal.dot(t) * t;
      if (normal.norm() < 1e-12) normal = any_normal();
      normal.normalize();
      const Vec3 binormal = t.cross(normal);
      std::vector<Vec3> ring(out.sides);
      for (int j = 0; j < out.sides; ++j) {
        const double a = 2 * M_PI * j / out.sides;
        ring[j] = l[i] + r * (std::cos(a) * normal + std::sin(a) * binormal);
      }
      // The yarn ends are closed by a flat cap: a ring shrunk to the end point.
      if (i == 0) {
        rings.emplace_back(out.sides, l[0]);
        zc.push_back(l[0].z());
      }
      rings.push_back(std::move(ring));
      zc.push_back(l[i].z());
    }
    rings.emplace_back(out.sides, l.back());
    zc.push_back(l.back().z());
    out.rings.push_back(std::move(rings));
    out.centre_z.push_back(std::move(zc));
  }
  return out;
}

// gnuplot grid data for pm3d: one scan (a closed ring) per sample, blank
// lines between rings, two between yarns. Columns x y z (mm) and the
// centreline's z (mm) for the colour.
std::string tube_grid(const Tubes& t) {
  constexpr double mm = 1e3;
  std::ostringstream d;
  d.precision(6);
  for (size_t y = 0; y < t.rings.size(); ++y) {
    for (size_t i = 0; i < t.rings[y].size(); ++i) {
      for (int j = 0; j <= t.sides; ++j) {
        const Vec3& p = t.rings[y][i][j % t.sides];
        d << mm * p.x() << " " << mm * p.y() << " " << mm * p.z() << " " << mm * t.centre_z[y][i] << "\n";
      }
      d << "\n";
    }
    d << "\n";
  }
  return d.str();
}

// Every quadrilateral of the tubes as its own 2 × 2 surface, sorted by
// depth (mean z, back first). For the top view: gnuplot's map view draws
// pm3d surfaces in data order (its depth sorting there works from below), so
// the order written is the painter's order.
std::string tube_quads_sorted(const Tubes& t) {
  constexpr double mm = 1e3;
  struct Quad {
    const Vec3 *a, *b, *c, *d;
    double z, colour;
  };
  std::vector<Quad> quads;
  for (size_t y = 0; y < t.rings.size(); ++y)
    for (size_t i = 0; i + 1 < t.rings[y].size(); ++i)
      for (int j = 0; j < t.sides; ++j) {
        const int k = (j + 1) % t.sides;
        const Vec3 &a = t.rings[y][i][j], &b = t.rings[y][i][k], &c = t.rings[y][i + 1][j],
                   &d = t.rings[y][i + 1][k];
        quads.push_back({&a, &b, &c, &d, 0.25 * (a.z() + b.z() + c.z() + d.z()),
                         0.5 * (t.centre_z[y][i] + t.centre_z[y][i + 1])});
      }
  std::stable_sort(quads.begin(), quads.end(), [](const Quad& p, const Quad& q) { return p.z < q.z; });
  std::ostringstream o;
  o.precision(6);
  auto row = [&](const Vec3& p, double colour) {
    o << mm * p.x() << " " << mm * p.y() << " " << mm * p.z() << " " << mm * colour << "\n";
  };
  for (const Quad& q : quads) {
    row(*q.a, q.colour);
    row(*q.b, q.colour);
    o << "\n";
    row(*q.c, q.colour);
    row(*q.d, q.colour);
    o << "\n\n";
  }
  return o.str();
}

// The pm3d rendering shared by both views: lit tubes, depth sorted.
// Margins of the top view, pixels: tics and labels left and below, the
// colour box right, the title above.
constexpr int kLeft = 85, kRight = 165, kBottom = 75, kTop = 50;

void tube_script(GnuplotFigure& fig, const Centrelines& lines, double radius, const SwatchPicture& pic,
                 const Vec3& lo, const Vec3& hi, bool map_view, int width = 0, int height = 0) {
  constexpr double mm = 1e3;
  const double z_lo = std::isfinite(pic.z_min) ? pic.z_min : lo.z();
  const double z_hi = std::isfinite(pic.z_max) ? pic.z_max : hi.z();
  const Tubes mesh = tubes(lines, radius);
  const std::string file =
      map_view ? fig.data("quads.dat", tube_quads_sorted(mesh)) : fig.data("tubes.dat", tube_grid(mesh));
  auto& s = fig.script();
  s << "set title " << gp_quote(pic.title) << "\n"
    << "set xrange " << gp_range(mm * lo.x(), mm * hi.x(), 0.02) << "\n"
    << "set yrange " << gp_range(mm * lo.y(), mm * hi.y(), 0.02) << "\n"
    << "set zrange " << gp_range(mm * lo.z(), mm * hi.z(), 0.02) << "\n"
    << "set cbrange " << gp_range(mm * z_lo, mm * z_hi, 0.0) << "\n"
    << kDepthPalette << "unset key\n"
    << "set pm3d " << (map_view ? "" : "depthorder ") << "lighting primary 0.5 specular 0.25 spec2 0.0\n"
    << "set pm3d noborder\nset style fill solid 1.0 noborder\n";
  if (map_view) {
    // Looking down −z: x to the right, y up, z towards the viewer.
    // (`set view equal` must come before `set view map`, or it tilts the view.)
    s << "set view equal xy\nset view map\nset size ratio -1\n"
      << "unset ztics\nunset zlabel\nset xlabel 'x (mm)'\nset ylabel 'y (mm)' rotate parallel\n"
      << "set cblabel 'z (mm), towards the viewer'\n"
      << "set colorbox vertical user origin " << (width - kRight + 45.0) / width << ", "
      << double(kBottom) / height << " size " << 22.0 / width << ", "
      << double(height - kBottom - kTop) / height << "\n"
      << "set xtics offset 0,-0.3 nomirror\nset ytics nomirror\nset border 3\n"
      << "set lmargin at screen " << double(kLeft) / width << "\nset rmargin at screen "
      << double(width - kRight) / width << "\n"
      << "set bmargin at screen " << double(kBottom) / height << "\nset tmargin at screen "
      << double(height - kTop) / height << "\n";
  } else {
    // Equal scales make z thin: zoom in and keep three or four z tics.
    const double span_z = mm * (hi.z() - lo.z());
    double step = std::pow(10.0, std::floor(std::log10(std::max(span_z, 1e-6) / 3)));
    while (span_z / step > 4) step *= 2;
    s << "set view 55, 28, 1.55\nset view equal xyz\nset xyplane relative 0\n"
      << "set xlabel 'x (mm)' offset 0,-0.5\nset ylabel 'y (mm)' offset 1,0\nset zlabel 'z (mm)' rotate\n"
      << "set ztics " << step << "\nset ticslevel 0\nunset colorbox\n"
      << "set lmargin 0\nset rmargin 0\nset tmargin 1\nset bmargin 0\n";
  }
  s << "splot " << file << " using 1:2:3:4 with pm3d\n";
}

}  // namespace

void render_swatch_xy(const Centrelines& lines, double radius, const std::string& png_path,
                      const SwatchPicture& pic) {
  Vec3 lo, hi;
  tube_bounds(lines, radius, lo, hi);
  // Equal scales: a plot area of the swatch's aspect ratio leaves no bands.
  const int width = std::max(pic.width, kLeft + kRight + 100);
  int height = pic.height;
  if (height <= 0) {
    const double aspect = (hi.y() - lo.y()) / std::max(hi.x() - lo.x(), 1e-12);
    height = static_cast<int>(std::clamp((width - kLeft - kRight) * aspect + kBottom + kTop, 350.0, 1600.0));
  }
  height = std::max(height, kBottom + kTop + 100);
  GnuplotFigure fig(png_path, width, height);
  tube_script(fig, lines, radius, pic, lo, hi, true, width, height);
  fig.run();
}

void render_swatch_3d(const Centrelines& lines, double radius, const std::string& png_path,
                      const SwatchPicture& pic) {
  Vec3 lo, hi;
  tube_bounds(lines, radius, lo, hi);
  GnuplotFigure fig(png_path, pic.width, pic.height > 0 ? pic.height : 800);
  tube_script(fig, lines, radius, pic, lo, hi, false);
  fig.run();
}

}  // namespace knitcal
