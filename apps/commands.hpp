#pragma once
#include <functional>

#include <CLI/CLI.hpp>

namespace knitcal::app {

// Each register_* adds a subcommand whose callback stores its body; the body
// runs after parsing, under guarded().
void register_swatch(CLI::App& app);
void register_simulate(CLI::App& app);
void register_bench(CLI::App& app);
void register_run(CLI::App& app);
// `knitcal bench protocols` (apps/bench_protocols_command.cpp).
void register_bench_protocols(CLI::App& bench);
void register_report(CLI::App& app);
void register_export(CLI::App& app);
void register_fit(CLI::App& app);
// `knitcal study accuracy|stability|effects` (apps/study_command.cpp).
void register_study(CLI::App& app);

void set_selected(std::function<int()> body);
int run_selected();

}  // namespace knitcal::app
