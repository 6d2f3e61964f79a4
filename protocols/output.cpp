// Protocol results: the HDF5 file and the JSON summary.
#include "protocols/json.hpp"
#include <cmath>
#include <cstdio>
#include <sstream>

#include "protocols/protocol.hpp"
#include "sim/configuration.hpp"
#include "sim/hdf5_io.hpp"
#include "sim/swatch.hpp"
#include "sim/swatch_io.hpp"

namespace knitcal {

namespace {

std::string json_number(double v) { return json::number(v, 9); }
std::string json_string(const std::string& s) { return json::string(s); }

void write_curve(h5::File& f, const std::string& group, const Curve& c) {
  f.create_group(group);
  const std::uint64_t n = c.size();
  std::vector<std::int32_t> b;
  for (Branch x : c.branch) b.push_back(static_cast<std::int32_t>(x));
  f.write(group + "/x", c.x, {n}, column_units(c.x_name));
  f.write(group + "/y", c.y, {n}, column_units(c.y_name));
  f.write(group + "/branch", b, {n});
  f.attr(group, "x_name", c.x_name);
  f.attr(group, "y_name", c.y_name);
  f.attr(group + "/branch", "meaning", "0 = loading, 1 = unloading");
}

}  // namespace

void write_protocol_result(const std::string& path, const ProtocolResult& r, const std::string& command) {
  // The material as simulated: the protocol turns gravity (across a
  // horizontal rig, along the swatch for a swing).
  const Model model = build_model(build_swatch(r.spec), protocol_material(r.material, r.options), r.effects);
  h5::File f = h5::File::create(path);
  const std::string config = effective_config_toml(model) + "\n" + protocol_options_toml(r.options);
  write_model(f, model, r.frames.empty() ? model.swatch.config : r.frames.front().config, config);
  f.attr("/", "command", command);
  f.attr("/", "kind", "protocol");
  f.attr("/", "protocol", to_string(r.options.kind));
  f.attr("/", "direction", to_string(r.options.direction));
  f.attr("/", "complete", static_cast<std::int64_t>(r.complete ? 1 : 0));
  f.attr("/", "stop_reason", r.stop_reason);
  f.attr("/", "load_steps", static_cast<std::int64_t>(r.load_steps));
  f.attr("/", "newton_iterations", static_cast<std::int64_t>(r.newton_iterations));
  f.attr("/", "wall_time", r.wall_s, "s");
  if (r.bend_gauge_effective_m) f.attr("/", "bend_gauge_m_effective", *r.bend_gauge_effective_m, "m");
  if (!r.curve.empty()) {
    write_curve(f, "/curve", r.curve);
    f.attr("/curve", "complete", static_cast<std::int64_t>(r.complete ? 1 : 0));
    f.attr("/curve", "stop_reason", r.stop_reason);
    for (const auto& [name, values] : r.term_energy)
      if (values.size() == r.curve.size()) f.write("/curve/energy_" + name, values, {values.size()}, "J");
    if (r.options.kind == ProtocolKind::Shear && r.options.constant_pretension) {
      f.attr("/curve", "pretension_corrections", static_cast<std::int64_t>(r.pretension_corrections));
      f.attr("/curve", "pretension_misses", static_cast<std::int64_t>(r.pretension_misses));
      f.attr("/curve", "pretension_max_deviation", r.pretension_max_deviation_N_per_m, "N/m");
    }
    for (const auto& [name, values] : r.extra_columns)
      if (values.size() == r.curve.size()) f.write("/curve/" + name, values, {values.size()}, column_units(name));
  }
  if (!r.kes.empty()) {
    f.create_group("/kes");
    for (const KesFigure& k : r.kes) {
      f.attr("/kes", k.name, k.value, k.units);
      f.attr("/kes", k.name + "_units", k.units);
      f.attr("/kes", k.name + "_kes", k.kes_value, k.kes_units);
      f.attr("/kes", k.name + "_kes_units", k.kes_units);
      if (!k.note.empty()) f.attr("/kes", k.name + "_note", k.note);
    }
  }
  if (r.release) {
    const ReleaseFigures& rel = *r.release;
    f.create_group("/release");
    f.write("/release/time_s", rel.recovery.x, {rel.recovery.size()}, "s");
    f.write("/release/strain", rel.recovery.y, {rel.recovery.size()}, "1");
    f.attr("/release", "residual_strain_at_release", rel.residual_strain_at_release, "1");
    f.attr("/release", "residual_strain_after_recovery", rel.residual_strain_after_recovery, "1");
    f.attr("/release", "mean_sliding_m", rel.mean_sliding_m, "m");
  }
  if (r.relax) {
    const RelaxFigures& rx = *r.relax;
    f.create_group("/relax");
    f.attr("/relax", "loop_width_m", rx.loop_width_m, "m");
    f.attr("/relax", "loop_height_m", rx.loop_height_m, "m");
    f.attr("/relax", "width_shrinkage", rx.width_shrinkage, "1");
    f.attr("/relax", "height_shrinkage", rx.height_shrinkage, "1");
    f.attr("/relax", "loop_shape", loop_shape_to_toml(rx.shape));
  }
  if (r.regimes) {
    f.create_group("/regimes");
    f.write("/regimes/breaks", std::vector<double>(r.regimes->breaks.begin(), r.regimes->breaks.end()), {2}, "1");
    f.write("/regimes/slopes", std::vector<double>(r.regimes->slopes.begin(), r.regimes->slopes.end()), {3}, "N/m");
    f.write("/regimes/intercepts",
            std::vector<double>(r.regimes->intercepts.begin(), r.regimes->intercepts.end()), {3}, "N/m");
  }
  if (!r.solves.empty()) {
    f.create_group("/solves");
    const std::uint64_t n = r.solves.size();
    std::vector<std::int32_t> sample, dynamic, converged, restored, iterations, backtracks;
    std::vector<double> residual, wall;
    for (const SolveRecord& s : r.solves) {
      sample.push_back(s.sample);
      dynamic.push_back(s.dynamic ? 1 : 0);
      converged.push_back(s.converged ? 1 : 0);
      restored.push_back(s.restored ? 1 : 0);
      iterations.push_back(s.newton_iterations);
      backtracks.push_back(s.line_search_steps);
      residual.push_back(s.residual);
      wall.push_back(s.wall_s);
    }
    f.write("/solves/sample", sample, {n});
    f.write("/solves/dynamic", dynamic, {n});
    f.write("/solves/converged", converged, {n});
    f.write("/solves/restored", restored, {n});
    f.write("/solves/newton_iterations", iterations, {n});
    f.write("/solves/line_search_steps", backtracks, {n});
    f.write("/solves/residual", residual, {n}, "1");
    f.write("/solves/wall_s", wall, {n}, "s");
    f.attr("/solves", "meaning",
           "one row per solve in the order taken: sample = curve samples recorded before it; dynamic = a time "
           "step; restored = kept from an earlier run, not solved in this one; residual force-scaled");
  }
  f.create_group("/frames");
  int i = 0;
  for (const ProtocolFrame& fr : r.frames) {
    char name[32];
    std::snprintf(name, sizeof name, "/frames/%06d", i++);
    f.create_group(name);
    const std::uint64_t n = static_cast<std::uint64_t>(fr.config.size() / kNodeStride);
    std::vector<double> x(3 * n), s(2 * n);
    for (std::uint64_t k = 0; k < n; ++k) {
      for (int d = 0; d < 3; ++d) x[3 * k + d] = fr.config[kNodeStride * k + d];
      for (int d = 0; d < 2; ++d) s[2 * k + d] = fr.config[kNodeStride * k + 3 + d];
    }
    f.write(std::string(name) + "/x", x, {n, 3}, "m");
    f.write(std::string(name) + "/s", s, {n, 2}, "m");
    f.attr(name, "label", fr.label);
    f.attr(name, "curve_x", fr.x, column_units(r.curve.x_name));
  }
  f.attr("/frames", "count", static_cast<std::int64_t>(r.frames.size()));
  f.commit();
}

std::string protocol_json(const ProtocolResult& r) {
  std::ostringstream o;
  o << "{\"protocol\": " << json_string(to_string(r.options.kind));
  if (r.options.kind != ProtocolKind::Relax) o << ", \"direction\": " << json_string(to_string(r.options.direction));
  o << ", \"complete\": " << (r.complete ? "true" : "false");
  if (!r.complete) o << ", \"stop_reason\": " << json_string(r.stop_reason);
  o << ", \"effects\": " << json_string(r.effects.to_string()) << ", \"load_steps\": " << r.load_steps
    << ", \"newton_iterations\": " << r.newton_iterations << ", \"failed_solves\": " << r.failed_solves
    << ", \"wall_s\": " << json_number(r.wall_s) << ", \"samples\": " << r.curve.size();
  if (r.options.kind == ProtocolKind::Shear && r.options.constant_pretension)
    o << ", \"pretension_corrections\": " << r.pretension_corrections
      << ", \"pretension_misses\": " << r.pretension_misses
      << ", \"pretension_max_deviation_N_per_m\": " << json_number(r.pretension_max_deviation_N_per_m);
  if (r.bend_gauge_effective_m) o << ", \"bend_gauge_m_effective\": " << json_number(*r.bend_gauge_effective_m);
  o << ", \"kes\": " << (r.kes.empty() ? std::string("{}") : kes_json(r.kes));
  if (r.release)
    o << ", \"residual_strain_at_release\": " << json_number(r.release->residual_strain_at_release)
      << ", \"residual_strain_after_recovery\": " << json_number(r.release->residual_strain_after_recovery)
      << ", \"mean_sliding_m\": " << json_number(r.release->mean_sliding_m);
  if (r.relax)
    o << ", \"loop_width_m\": " << json_number(r.relax->loop_width_m)
      << ", \"loop_height_m\": " << json_number(r.relax->loop_height_m)
      << ", \"width_shrinkage\": " << json_number(r.relax->width_shrinkage)
      << ", \"height_shrinkage\": " << json_number(r.relax->height_shrinkage);
  if (r.regimes) {
    o << ", \"regimes\": {\"breaks\": [" << json_number(r.regimes->breaks[0]) << ", "
      << json_number(r.regimes->breaks[1]) << "], \"slopes_N_per_m\": [";
    for (int i = 0; i < 3; ++i) o << (i ? ", " : "") << json_number(r.regimes->slopes[i]);
    o << "]}";
  }
  o << "}";
  return o.str();
}

}  // namespace knitcal
