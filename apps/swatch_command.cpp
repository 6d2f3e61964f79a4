// knitcal swatch: build a swatch, write it to HDF5, print its summary.
#include <iostream>
#include <memory>

#include "apps/commands.hpp"
#include "apps/common.hpp"
#include "sim/assembler.hpp"
#include "sim/errors.hpp"
#include "sim/swatch_io.hpp"

namespace knitcal::app {

namespace {
std::function<int()> selected;
}

void set_selected(std::function<int()> body) { selected = std::move(body); }
int run_selected() { return selected ? guarded(selected) : 2; }

void register_swatch(CLI::App& app) {
  auto* cmd = app.add_subcommand("swatch", "build a swatch and write topology, state, "
                                           "parameters and effects to HDF5");
  auto flags = std::make_shared<SwatchFlags>();
  auto output = std::make_shared<std::string>();
  flags->add_to(*cmd);
  cmd->add_option("-o,--output", *output, "output HDF5 file");
  cmd->callback([flags, output] {
    set_selected([flags, output] {
      check_outputs({{"-o", *output}}, flags->inputs());
      const SwatchSpec spec = flags->spec();
      Model model = build_model(build_swatch(spec), flags->material(), flags->effects());
      Assembler assembler(model);
      const SwatchSummary summary = summarize(model, assembler);
      if (!output->empty()) {
        h5::File file = h5::File::create(*output);
        write_model(file, model, model.swatch.config, effective_config_toml(model));
        file.attr("/", "command", std::string("swatch"));
        file.commit();
      }
      if (flags->json) {
        std::cout << summary.to_json() << std::endl;
      } else {
        std::cout << spec.pattern.name() << " " << spec.courses << " × " << spec.wales
                  << " loops, material " << model.material.name << ", effects "
                  << model.effects.to_string() << "\n"
                  << summary.to_text();
        if (!output->empty()) std::cout << "wrote " << *output << "\n";
      }
      return 0;
    });
  });
}

}  // namespace knitcal::app
