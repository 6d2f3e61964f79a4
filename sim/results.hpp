#pragma once
// HDF5 result files of simulations: the model (swatch_io), frames at chosen
// times (x, s, energy per term), per-step solver statistics, the effects and
// the effective configuration. Written under NAME.tmp and renamed by
// finish(); every frame is flushed as it is written, so an interrupted run
// leaves NAME.tmp with its finished frames readable.
#include <string>
#include <vector>

#include <Eigen/Core>

#include "sim/hdf5_io.hpp"
#include "sim/model.hpp"
#include "sim/simulator.hpp"

namespace knitcal {

class ResultWriter {
 public:
  ResultWriter(const std::string& path, const Model& model, const std::string& effective_config,
               const std::string& kind);
  void add_frame(double time_s, const Eigen::VectorXd& config, const EnergyBreakdown& energy);
  void add_step(const StepStats& stats) { steps_.push_back(stats); }
  h5::File& file() { return file_; }
  int frames() const { return frames_; }
  // Writes the step table and the per-frame energy table, then renames.
  void finish();

 private:
  h5::File file_;
  int frames_ = 0;
  std::vector<StepStats> steps_;
  std::vector<double> frame_times_;
  std::vector<std::string> term_names_;
  std::vector<std::vector<double>> frame_energy_;  // per frame, per column
};

}  // namespace knitcal
