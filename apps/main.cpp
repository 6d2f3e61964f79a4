// The knitcal command: one subcommand per job.
#include <dlfcn.h>

#include <cstdlib>
#include <iostream>

#include <CLI/CLI.hpp>

#include "apps/common.hpp"
#include "apps/commands.hpp"

namespace {

// OpenBLAS's worker threads (Debian's libopenblas0-pthread) busy-wait with
// sched_yield after each call and compete with the OpenMP assembly threads
// and the fit's parallel simulations on a small machine. One BLAS thread:
// `knitcal bench step --loops 1000 --schemes linearised --linear-solver
// cholesky` 18.1–19.6 → 13.7–14.9 µs/DoF/step (three runs each,
// alternating), the same within noise at 10 K loops. A user who sets
// OPENBLAS_NUM_THREADS keeps it; without OpenBLAS this does nothing.
void single_threaded_blas() {
  if (std::getenv("OPENBLAS_NUM_THREADS")) return;
  using SetThreads = void (*)(int);
  if (auto set = reinterpret_cast<SetThreads>(dlsym(RTLD_DEFAULT, "openblas_set_num_threads"))) set(1);
}

}  // namespace

int main(int argc, char** argv) {
  single_threaded_blas();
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
