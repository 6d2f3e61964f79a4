#include "sim/results.hpp"

#include <cstdio>

#include "sim/configuration.hpp"
#include "sim/swatch_io.hpp"

namespace knitcal {

ResultWriter::ResultWriter(const std::string& path, const Model& model,
                           const std::string& effective_config, const std::string& kind)
    : file_(h5::File::create(path)) {
  write_model(file_, model, model.swatch.config, effective_config);
  file_.attr("/", "command", kind);
  file_.create_group("/frames");
  file_.flush();
}

void ResultWriter::add_frame(double time_s, const Eigen::VectorXd& config,
                             const EnergyBreakdown& energy) {
  char name[32];
  std::snprintf(name, sizeof name, "/frames/%06d", frames_);
  file_.create_group(name);
  const std::uint64_t n = static_cast<std::uint64_t>(config.size() / kNodeStride);
  std::vector<double> x(3 * n), s(2 * n);
  for (std::uint64_t i = 0; i < n; ++i) {
    for (int k = 0; k < 3; ++k) x[3 * i + k] = config[kNodeStride * i + k];
    for (int k = 0; k < 2; ++k) s[2 * i + k] = config[kNodeStride * i + 3 + k];
  }
  file_.write(std::string(name) + "/x", x, {n, 3}, "m");
  file_.write(std::string(name) + "/s", s, {n, 2}, "m");
  file_.attr(name, "time", time_s, "s");
  std::vector<double> row;
  if (term_names_.empty()) {
    for (const auto& [term, e] : energy.terms) term_names_.push_back(term);
    term_names_.push_back("kinetic");
  }
  for (const auto& [term, e] : energy.terms) {
    file_.attr(name, "energy_" + term, e, "J");
    row.push_back(e);
  }
  file_.attr(name, "energy_kinetic", energy.kinetic, "J");
  row.push_back(energy.kinetic);
  frame_energy_.push_back(row);
  frame_times_.push_back(time_s);
  ++frames_;
  file_.attr("/frames", "count", static_cast<std::int64_t>(frames_));
  file_.flush();
}

void ResultWriter::finish() {
  const std::uint64_t ns = steps_.size();
  file_.create_group("/steps");
  std::vector<double> t, h, res, wall, asm_s, solve_s;
  std::vector<std::int32_t> newton, ls, retries, anchors, converged;
  for (const StepStats& st : steps_) {
    t.push_back(st.time);
    h.push_back(st.h);
    res.push_back(st.residual);
    wall.push_back(st.wall_s);
    asm_s.push_back(st.assembly_s);
    solve_s.push_back(st.solve_s);
    newton.push_back(st.newton_iterations);
    ls.push_back(st.line_search_steps);
    retries.push_back(st.retries);
    anchors.push_back(st.anchors_moved);
    converged.push_back(st.converged ? 1 : 0);
  }
  file_.write("/steps/time", t, {ns}, "s");
  file_.write("/steps/step_size", h, {ns}, "s");
  file_.write("/steps/residual", res, {ns}, "1 (force-scaled)");
  file_.write("/steps/wall_time", wall, {ns}, "s");
  file_.write("/steps/assembly_time", asm_s, {ns}, "s");
  file_.write("/steps/solve_time", solve_s, {ns}, "s");
  file_.write("/steps/newton_iterations", newton, {ns});
  file_.write("/steps/line_search_steps", ls, {ns});
  file_.write("/steps/retries", retries, {ns});
  file_.write("/steps/anchors_moved", anchors, {ns});
  file_.write("/steps/converged", converged, {ns});

  const std::uint64_t nf = frame_energy_.size(), nt = term_names_.size();
  std::vector<double> table;
  for (const auto& row : frame_energy_) table.insert(table.end(), row.begin(), row.end());
  file_.create_group("/energy");
  file_.write("/energy/per_term", table, {nf, nt}, "J");
  std::string cols;
  for (const auto& n : term_names_) cols += (cols.empty() ? "" : ", ") + n;
  file_.attr("/energy/per_term", "columns", cols);
  file_.write("/energy/time", frame_times_, {nf}, "s");
  file_.commit();
}

}  // namespace knitcal
