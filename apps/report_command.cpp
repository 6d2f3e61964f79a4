// knitcal report FILE.h5 -o DIR/: figures (PNG, gnuplot) and DIR/report.md
// for any knitcal result file (reports/report.hpp).
#include <iostream>
#include <memory>
#include <optional>

#include "apps/commands.hpp"
#include "apps/common.hpp"
#include "reports/gnuplot.hpp"
#include "reports/report.hpp"
#include "sim/errors.hpp"

namespace knitcal::app {

namespace {

struct ReportFlags {
  std::string input, output;
  std::optional<int> frame;
  bool no_3d = false, no_swatch = false;
  int samples = 6;
};

}  // namespace

void register_report(CLI::App& app) {
  auto* cmd = app.add_subcommand("report", "figures (PNG) and a markdown report for a result "
                                           "file: simulate, protocol (run) or fit");
  auto f = std::make_shared<ReportFlags>();
  cmd->add_option("file", f->input, "knitcal result file (HDF5)")->required();
  cmd->add_option("-o,--output", f->output, "report folder (created; report.md and the PNGs)")
      ->required();
  cmd->add_option("--frame", f->frame,
                  "the deformed frame to picture (default: label 'extreme', else the last)");
  cmd->add_flag("--no-3d", f->no_3d, "skip the 3-D views of the swatch");
  cmd->add_flag("--no-swatch", f->no_swatch, "skip the swatch pictures altogether");
  cmd->add_option("--samples", f->samples, "spline points per yarn segment (default 6)");
  cmd->callback([f] {
    set_selected([f] {
      ReportOptions o;
      o.frame = f->frame;
      o.view_3d = !f->no_3d;
      o.swatch = !f->no_swatch;
      o.samples_per_segment = f->samples;
      try {
        const ReportSummary s = write_report(f->input, f->output, o);
        const size_t figures = s.files.size() - 1;
        std::cout << "wrote " << s.dir << "/report.md (" << to_string(s.kind) << ", " << figures
                  << (figures == 1 ? " figure)\n" : " figures)\n");
        return 0;
      } catch (const GnuplotError& e) {
        // Not bad input: the plotting tool is missing or failed.
        std::cerr << "knitcal: error: " << e.what() << "\n";
        return 1;
      }
    });
  });
}

}  // namespace knitcal::app
