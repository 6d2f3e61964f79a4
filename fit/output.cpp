// Fit result file and JSON summary (fit/README.md).
#include "protocols/json.hpp"
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

#include "fit/fit.hpp"
#include "sim/hdf5_io.hpp"

namespace knitcal {

namespace {

std::string json_number(double v) { return json::number(v, 10); }
std::string json_string(const std::string& s) { return json::string(s); }

std::string units_of(FitParameter id) {
  switch (id) {
    case FitParameter::BendingStiffness: return "N·m²";
    case FitParameter::WrappingStiffness: return "N";
    case FitParameter::Friction: return "1";
    case FitParameter::Alpha: return "1/s";
    case FitParameter::Beta: return "s";
    case FitParameter::Youngs: return "Pa";
    case FitParameter::FrictionStiffness: return "N/m";
  }
  return "";
}

}  // namespace

void write_fit_result(const std::string& path, const FitProblem& pb, const FitResult& r, const std::string& command) {
  h5::File f = h5::File::create(path);
  f.attr("/", "format", "knitcal");
  f.attr("/", "kind", "fit");
  f.attr("/", "command", command);
  f.attr("/", "fit_file", pb.source);
  f.attr("/", "swatch", pb.swatch.to_toml());
  f.attr("/", "material_start", pb.material.to_toml());
  f.create_group("/fit");
  std::string names, units;
  for (size_t j = 0; j < r.names.size(); ++j) {
    names += (j ? "," : "") + r.names[j];
    units += (j ? "," : "") + units_of(pb.parameters[j].id);
  }
  const std::uint64_t p = r.names.size();
  f.attr("/fit", "names", names);
  f.attr("/fit", "units", units);
  f.attr("/fit", "converged", static_cast<std::int64_t>(r.converged ? 1 : 0));
  f.attr("/fit", "message", r.message);
  f.attr("/fit", "cost", r.cost);
  f.attr("/fit", "edm", r.edm);
  f.attr("/fit", "residual_sigma", r.residual_sigma);
  f.attr("/fit", "simulations", static_cast<std::int64_t>(r.simulations));
  f.attr("/fit", "guided_solves", static_cast<std::int64_t>(r.guided_solves));
  f.attr("/fit", "guide_fallbacks", static_cast<std::int64_t>(r.guide_fallbacks));
  f.attr("/fit", "static_stages_restored", static_cast<std::int64_t>(r.static_stages_restored));
  f.attr("/fit", "guided_differences", static_cast<std::int64_t>(pb.options.guided_differences ? 1 : 0));
  f.attr("/fit", "wall_s", r.wall_s, "s");
  f.attr("/fit", "jacobian", pb.options.jacobian);
  f.attr("/fit", "loss", pb.options.loss);
  {
    std::string notes;
    for (const auto& n : r.notes) notes += (notes.empty() ? "" : "\n") + n;
    f.attr("/fit", "notes", notes);
  }
  f.write("/fit/value", r.value, {p});
  f.write("/fit/std", r.std, {p});
  f.write("/fit/start", r.start, {p});
  f.write("/fit/lower", r.lower, {p});
  f.write("/fit/upper", r.upper, {p});
  std::vector<std::int32_t> det(r.determined.begin(), r.determined.end());
  f.write("/fit/determined", det, {p});
  if (r.roughness.size() == r.value.size()) f.write("/fit/jacobian_roughness", r.roughness, {p});
  {
    std::string sj;
    for (size_t j = 0; j < r.std_jacobian.size(); ++j) sj += (j ? "," : "") + r.std_jacobian[j];
    f.attr("/fit", "std_jacobian", sj);
  }
  if (r.std_reliable.size() == r.value.size()) {
    std::vector<std::int32_t> rel(r.std_reliable.begin(), r.std_reliable.end());
    f.write("/fit/std_reliable", rel, {p});
  }
  std::vector<double> corr;
  for (const auto& row : r.correlation) corr.insert(corr.end(), row.begin(), row.end());
  f.write("/fit/correlation", corr, {p, p});
  {
    std::vector<std::int32_t> l;
    for (const auto& ps : pb.parameters) l.push_back(ps.log ? 1 : 0);
    f.write("/fit/log", l, {p});
  }
  Material fitted = pb.material;
  for (size_t j = 0; j < r.names.size(); ++j) set_parameter(fitted, pb.parameters[j].id, r.value[j]);
  f.attr("/fit", "material", fitted.to_toml());

  f.create_group("/history");
  const std::uint64_t n = r.history.size();
  std::vector<std::int32_t> it, accepted;
  std::vector<double> cost, candidate, wall;
  for (const auto& h : r.history) {
    it.push_back(h.iteration);
    cost.push_back(h.cost);
    candidate.push_back(h.candidate_cost);
    accepted.push_back(h.accepted ? 1 : 0);
    wall.push_back(h.wall_s);
  }
  f.write("/history/iteration", it, {n});
  f.write("/history/cost", cost, {n});
  f.write("/history/candidate_cost", candidate, {n});
  f.write("/history/accepted", accepted, {n});
  f.write("/history/wall_s", wall, {n}, "s");
  for (size_t j = 0; j < p; ++j) {
    std::vector<double> v;
    for (const auto& h : r.history) v.push_back(h.values[j]);
    f.write("/history/" + r.names[j], v, {n}, units_of(pb.parameters[j].id));
  }

  f.create_group("/targets");
  for (size_t t = 0; t < r.targets.size(); ++t) {
    const TargetFit& tf = r.targets[t];
    const TargetSpec& ts = pb.targets[t];
    const std::string g = "/targets/" + tf.name;
    f.create_group(g);
    const std::uint64_t k = tf.x.size();
    f.write(g + "/x", tf.x, {k}, column_units(tf.x_name));
    f.write(g + "/y_target", tf.y_target, {k}, column_units(tf.y_name));
    f.write(g + "/y_fit", tf.y_fit, {k}, column_units(tf.y_name));
    f.attr(g, "x_name", tf.x_name);
    f.attr(g, "y_name", tf.y_name);
    f.attr(g, "rms", tf.rms, column_units(tf.y_name));
    f.attr(g, "relative_rms", tf.relative_rms);
    f.attr(g, "scale", ts.scale, column_units(tf.y_name));
    f.attr(g, "weight", ts.weight);
    f.attr(g, "curve", ts.curve_path);
    f.attr(g, "complete", static_cast<std::int64_t>(tf.complete ? 1 : 0));
    f.attr(g, "protocol", protocol_options_toml(ts.protocol));
    f.attr(g, "effects", ts.effects.to_string());
  }
  f.commit();
}

std::string fit_json(const FitResult& r) {
  std::ostringstream o;
  o << "{\"converged\": " << (r.converged ? "true" : "false") << ", \"message\": " << json_string(r.message)
    << ", \"parameters\": {";
  for (size_t j = 0; j < r.names.size(); ++j)
    o << (j ? ", " : "") << json_string(r.names[j]) << ": {\"value\": " << json_number(r.value[j])
      << ", \"std\": " << json_number(r.std[j]) << ", \"start\": " << json_number(r.start[j])
      << ", \"determined\": " << (r.determined[j] ? "true" : "false") << ", \"jacobian_roughness\": "
      << json_number(j < r.roughness.size() ? r.roughness[j] : std::numeric_limits<double>::quiet_NaN())
      << ", \"std_jacobian\": " << json_string(j < r.std_jacobian.size() ? r.std_jacobian[j] : "")
      << ", \"std_reliable\": " << (j < r.std_reliable.size() && !r.std_reliable[j] ? "false" : "true") << "}";
  o << "}, \"targets\": {";
  for (size_t t = 0; t < r.targets.size(); ++t)
    o << (t ? ", " : "") << json_string(r.targets[t].name) << ": {\"rms\": " << json_number(r.targets[t].rms)
      << ", \"relative_rms\": " << json_number(r.targets[t].relative_rms)
      << ", \"complete\": " << (r.targets[t].complete ? "true" : "false") << "}";
  o << "}, \"notes\": [";
  for (size_t k = 0; k < r.notes.size(); ++k) o << (k ? ", " : "") << json_string(r.notes[k]);
  o << "], \"cost\": " << json_number(r.cost) << ", \"edm\": " << json_number(r.edm) << ", \"iterations\": "
    << (r.history.empty() ? 0 : r.history.back().iteration) << ", \"simulations\": " << r.simulations
    << ", \"guided_solves\": " << r.guided_solves << ", \"guide_fallbacks\": " << r.guide_fallbacks
    << ", \"static_stages_restored\": " << r.static_stages_restored
    << ", \"wall_s\": " << json_number(r.wall_s) << ", \"resumed\": " << (r.resumed ? "true" : "false") << "}";
  return o.str();
}

}  // namespace knitcal
