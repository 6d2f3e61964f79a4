// knitcal export FILE.h5 --frame K -o swatch.vtp: one state as VTK XML
// PolyData, one polyline per yarn pass (reports/vtp.hpp).
#include <iostream>
#include <memory>

#include "apps/commands.hpp"
#include "apps/common.hpp"
#include "reports/vtp.hpp"
#include "sim/errors.hpp"

namespace knitcal::app {

void register_export(CLI::App& app) {
  auto* cmd = app.add_subcommand("export", "write one frame of a result file as VTK PolyData (.vtp)");
  auto input = std::make_shared<std::string>();
  auto output = std::make_shared<std::string>();
  auto frame = std::make_shared<std::string>("last");
  cmd->add_option("file", *input, "knitcal result file (HDF5)")->required();
  cmd->add_option("--frame", *frame, "frame index (0, 1, ...) or 'last' (default)");
  cmd->add_option("-o,--output", *output, "output .vtp file")->required();
  cmd->callback([input, output, frame] {
    set_selected([input, output, frame] {
      check_outputs({{"-o", *output}}, {*input});
      const int k = parse_frame(*frame, "--frame");
      const VtpSummary s = export_vtp(*input, k, *output);
      std::cout << "wrote " << s.path << ": frame " << s.frame << " of " << s.frames << ", "
                << s.lines << " yarn passes, " << s.points << " points\n";
      return 0;
    });
  });
}

}  // namespace knitcal::app
