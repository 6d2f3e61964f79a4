// knitcal fit FIT.toml -o fit.h5: fit material parameters to target curves
// (fit/fit.hpp). Progress per iteration on stderr; a checkpoint next to the
// output after every iteration (OUTPUT.checkpoint), which --resume continues.
//
// Exit status: 0 when the fit ran, converged or not ("converged" in the JSON
// and a line on stderr say which; the best point is written either way, so
// that a fit cut short by --max-iterations can be resumed); 2 for bad input,
// 3 for a numerical failure, a start whose simulation fails included (one
// message naming the target and why; no result file, no checkpoint).
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>
#include <vector>

#include "apps/commands.hpp"
#include "apps/common.hpp"
#include "fit/fit.hpp"
#include "sim/errors.hpp"

namespace knitcal::app {

namespace {

struct FitFlags {
  std::string file, output, checkpoint;
  bool json = false, resume = false;
  std::optional<int> max_iterations;
};

}  // namespace

void register_fit(CLI::App& app) {
  auto* cmd = app.add_subcommand("fit", "fit material parameters to target curves (Ceres least squares)");
  auto f = std::make_shared<FitFlags>();
  cmd->add_option("fit_file", f->file, "fit TOML file ([swatch], [material], [[parameters]], [[targets]], [fit])")
      ->required();
  cmd->add_option("-o,--output", f->output, "output HDF5 file")->required();
  cmd->add_option("--checkpoint", f->checkpoint, "checkpoint file (default: OUTPUT.checkpoint)");
  cmd->add_flag("--json", f->json, "print a JSON summary on stdout");
  cmd->add_flag("--resume", f->resume, "continue from the checkpoint");
  cmd->add_option("--max-iterations", f->max_iterations, "iteration limit (overrides [fit] max_iterations)")
      ->check(CLI::Range(0, 10000));  // as [fit] max_iterations
  cmd->callback([f] {
    set_selected([f] {
      const FitProblem pb = load_fit_file(f->file);
      FitRunOptions run;
      run.checkpoint = f->checkpoint.empty() ? f->output + ".checkpoint" : f->checkpoint;
      // The fit file, its curves and loop shape are inputs; the result and
      // the checkpoint (rewritten every iteration) are outputs.
      std::vector<std::string> inputs{f->file};
      for (const auto& t : pb.targets) inputs.push_back(t.curve_path);
      if (!pb.swatch.loop_shape_file.empty()) inputs.push_back(pb.swatch.loop_shape_file);
      check_outputs({{"-o", f->output}, {"--checkpoint", run.checkpoint}}, inputs);
      run.resume = f->resume;
      run.max_iterations = f->max_iterations;
      run.log = [](const std::string& line) { std::fprintf(stderr, "%s\n", line.c_str()); };
      std::fprintf(stderr, "fit %s: %zu parameters, %zu targets, checkpoint %s\n", f->file.c_str(),
                   pb.parameters.size(), pb.targets.size(), run.checkpoint.c_str());
      const FitResult r = run_fit(pb, run);
      // Nothing was fitted: one message, no result file, nothing to resume.
      if (r.start_failed) throw NumericalError("fit " + f->file + ": " + r.message);
      write_fit_result(f->output, pb, r, "fit " + f->file);
      if (!r.converged)
        std::fprintf(stderr, "knitcal: fit did not converge: %s (best point written; --resume continues)\n",
                     r.message.c_str());
      if (f->json) {
        std::cout << fit_json(r) << "\n";
      } else {
        std::printf("%s after %d iterations, %d simulations, %.1f s: %s\n", r.converged ? "converged" : "NOT converged",
                    r.history.empty() ? 0 : r.history.back().iteration, r.simulations, r.wall_s, r.message.c_str());
        if (r.static_stages_restored > 0)
          std::printf("  static stages of dynamic runs restored instead of solved: %d\n", r.static_stages_restored);
        for (size_t j = 0; j < r.names.size(); ++j)
          std::printf("  %-6s %.6g ± %.3g  (start %.4g)%s%s\n", r.names[j].c_str(), r.value[j], r.std[j], r.start[j],
                      r.determined[j] ? "" : "  NOT DETERMINED by these targets",
                      j < r.std_reliable.size() && !r.std_reliable[j]
                          ? "  (std unreliable: the curves jump within the difference step)"
                          : "");
        for (const auto& t : r.targets)
          std::printf("  target %s: RMS %.4g (%s), relative %.2f %%%s\n", t.name.c_str(), t.rms, t.y_name.c_str(),
                      100 * t.relative_rms, t.complete ? "" : " (simulation did not cover the whole target)");
        std::printf("wrote %s\n", f->output.c_str());
      }
      return 0;
    });
  });
}

}  // namespace knitcal::app
