// The knitcal command: one subcommand per job.
#include <iostream>

#include <CLI/CLI.hpp>

#include "apps/common.hpp"
#include "apps/commands.hpp"

int main(int argc, char** argv) {
  CLI::App app{"knitcal: calibrate and test yarn-level simulations of knitted cloth"};
  app.require_subcommand(1);
  knitcal::app::register_swatch(app);
  knitcal::app::register_simulate(app);
  knitcal::app::register_bench(app);
  knitcal::app::register_run(app);
  knitcal::app::register_report(app);
  knitcal::app::register_export(app);
  knitcal::app::register_fit(app);
  knitcal::app::register_study(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  return knitcal::app::run_selected();
}
