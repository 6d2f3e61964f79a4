// knitcal study accuracy|stability|effects -o DIR/: studies of the solver
// itself (reports/study.hpp): tables (CSV, markdown), Pareto plots, and JSON
// rows on stdout with --json. Progress with an estimate of the time left
// goes to stderr.
#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>

#include "apps/commands.hpp"
#include "apps/common.hpp"
#include "reports/study.hpp"
#include "sim/errors.hpp"

namespace knitcal::app {

namespace {

struct StudyFlags {
  std::string output;
  bool quick = false;
  bool json = false;
  int size = 0;
  double step_factor = 0;
};

void add_study(CLI::App& study, const std::string& name, const std::string& help,
               StudyResult (*run)(const StudyOptions&), bool with_size, bool with_steps) {
  auto* cmd = study.add_subcommand(name, help);
  auto f = std::make_shared<StudyFlags>();
  cmd->add_option("-o,--output", f->output, "output folder (created when missing)")->required();
  cmd->add_flag("--quick", f->quick, "a much smaller version (seconds; for tests)");
  cmd->add_flag("--json", f->json, "print one JSON object per table row on stdout");
  if (with_size) cmd->add_option("--size", f->size, "swatch courses = wales instead of the study's default");
  CLI::Option* steps = nullptr;
  if (with_steps)
    steps = cmd->add_option("--step-factor", f->step_factor, "factor on every hard case's number of steps (default 2)");
  cmd->callback([=] {
    set_selected([=] {
      if (f->size != 0 && (f->size < 4 || static_cast<long long>(f->size) * f->size > SwatchSpec::kMaxLoops))
        throw ConfigError("--size", "size", std::to_string(f->size),
                          "must be at least 4 and size² at most " + std::to_string(SwatchSpec::kMaxLoops) + " loops");
      // Checked only when given: 0 (not given) is the study's own default.
      if (steps && steps->count() > 0 && !(std::isfinite(f->step_factor) && f->step_factor > 0))
        throw ConfigError("--step-factor", "step_factor", std::to_string(f->step_factor), "must be positive and finite");
      StudyOptions o;
      o.output_dir = f->output;
      o.quick = f->quick;
      o.size = f->size;
      o.step_factor = f->step_factor;
      o.progress = [](const std::string& line) {
        std::fprintf(stderr, "%s\n", line.c_str());
        std::fflush(stderr);
      };
      const StudyResult r = run(o);
      if (f->json) {
        for (const std::string& row : r.json_rows) std::cout << row << "\n";
      } else {
        std::cout << r.markdown;
        for (const std::string& path : r.files) std::cout << "wrote " << path << "\n";
      }
      return 0;
    });
  });
}

}  // namespace

void register_study(CLI::App& app) {
  auto* study = app.add_subcommand("study", "studies of the solver: accuracy vs time, stability, effects");
  study->require_subcommand(1);
  add_study(*study, "accuracy",
            "sweep load steps, tolerance, anchor iterations, swatch size and time step against fine "
            "references: error vs time, Pareto plots, recommended defaults",
            run_accuracy_study, false, false);
  add_study(*study, "stability",
            "the hard-case matrix at full size: outcome, retries, energy increase, Newton iterations, time",
            run_stability_study, true, true);
  add_study(*study, "effects",
            "each protocol with one more effect than it declares, and all on: time and curve change",
            run_effects_study, true, false);
}

}  // namespace knitcal::app
