// knitcal run PROTOCOL: a swatch lab protocol (tensile, shear, bend,
// release, relax, swing) to an HDF5 result, a CSV curve and a JSON summary.
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <optional>

#include <toml++/toml.h>

#include "apps/commands.hpp"
#include "apps/common.hpp"
#include "protocols/protocol.hpp"
#include "sim/errors.hpp"

namespace knitcal::app {

namespace {

// SIGINT / SIGTERM: ask the protocol to stop (async-signal-safe); the next
// one gets the default action.
extern "C" void stop_on_signal(int sig) {
  request_protocol_stop();
  std::signal(sig, SIG_DFL);
}

struct RunFlags {
  std::string protocol;
  std::optional<std::string> direction, config_file, rate;
  std::vector<std::string> sets;
  std::string output, csv, loop_shape_out;
};

// Progress on stderr at most every 2 s, with an estimate of the time left.
ProtocolProgress stderr_progress(const std::string& name) {
  using Clock = std::chrono::steady_clock;
  auto t0 = std::make_shared<Clock::time_point>(Clock::now());
  auto last = std::make_shared<Clock::time_point>(Clock::now());
  return [=](double fraction, const std::string& message) {
    const auto now = Clock::now();
    if (std::chrono::duration<double>(now - *last).count() < 2.0 || fraction >= 1.0) return;
    *last = now;
    const double elapsed = std::chrono::duration<double>(now - *t0).count();
    if (fraction > 0.02)
      std::fprintf(stderr, "run %s: %s, %.0f%% done, %.0f s elapsed, about %.0f s left\n", name.c_str(),
                   message.c_str(), 100 * fraction, elapsed, elapsed * (1 - fraction) / fraction);
    else
      std::fprintf(stderr, "run %s: %s, %.0f s elapsed\n", name.c_str(), message.c_str(), elapsed);
  };
}

}  // namespace

namespace {

// Keys that one protocol alone reads: given to another, they would be
// ignored, so `knitcal run` refuses them (a key every protocol can read,
// such as load_steps or tolerance, is not listed).
std::optional<ProtocolKind> owner_of(const std::string& key) {
  static const std::map<std::string, ProtocolKind> owners = {
      {"turn_at_max_strain", ProtocolKind::Tensile},  {"regimes", ProtocolKind::Tensile},
      {"shear_angle_deg", ProtocolKind::Shear},       {"constant_pretension", ProtocolKind::Shear},
      {"pretension_N_per_m", ProtocolKind::Shear},    {"pretension_tolerance", ProtocolKind::Shear},
      {"kes.g_from_deg", ProtocolKind::Shear},        {"kes.g_to_deg", ProtocolKind::Shear},
      {"kes.hg_at_deg", ProtocolKind::Shear},         {"kes.hg5_at_deg", ProtocolKind::Shear},
      {"max_curvature_per_m", ProtocolKind::Bend},    {"bend_gauge_m", ProtocolKind::Bend},
      {"kes.b_from_per_m", ProtocolKind::Bend},       {"kes.b_to_per_m", ProtocolKind::Bend},
      {"kes.hb_at_per_m", ProtocolKind::Bend},        {"release_strain", ProtocolKind::Release},
      {"hold_s", ProtocolKind::Release},              {"recovery_s", ProtocolKind::Release},
      {"swing_amplitude_m", ProtocolKind::Swing},     {"swing_s", ProtocolKind::Swing},
  };
  const auto it = owners.find(key);
  if (it == owners.end()) return std::nullopt;
  return it->second;
}

}  // namespace

void register_run(CLI::App& app) {
  auto* cmd = app.add_subcommand("run", "run a swatch protocol: tensile, shear, bend, release, relax or swing");
  auto flags = std::make_shared<SwatchFlags>();
  auto run = std::make_shared<RunFlags>();
  cmd->add_option("protocol", run->protocol, "tensile, shear, bend, release, relax or swing")->required();
  flags->add_to(*cmd);
  cmd->add_option("--direction", run->direction, "course or wale (tensile, shear, bend, release, swing)");
  cmd->add_option("--config", run->config_file, "protocol TOML file with a [protocol] table");
  cmd->add_option("--set", run->sets, "override a protocol option: key=value (repeatable)");
  cmd->add_option("--rate", run->rate, "run dynamically at this rate (strain/s, deg/s or 1/m/s)");
  cmd->add_option("-o,--output", run->output, "output HDF5 file");
  cmd->add_option("--csv", run->csv, "write the curve as CSV with unit-named columns");
  cmd->add_option("--loop-shape-out", run->loop_shape_out,
                  "relax: write the measured loop shape (a file the swatch builder accepts)");
  cmd->callback([flags, run] {
    set_selected([flags, run] {
      ProtocolOptions o;
      if (run->config_file) o = load_protocol_file(*run->config_file);
      // The file's own keys (it has just been read and checked), for the
      // refusals and messages below.
      const toml::table file = run->config_file ? toml::parse_file(*run->config_file) : toml::table{};
      const ProtocolKind file_kind = o.kind;
      o.kind = parse_protocol(run->protocol, "knitcal run", "protocol");  // the command names the protocol
      const ProtocolKind command_kind = o.kind;
      if (run->config_file && o.kind_set && o.kind != file_kind)
        throw ConfigError(*run->config_file, "protocol", to_string(file_kind),
                          "the file is for another protocol than `knitcal run " + run->protocol + "`");
      if (flags->effects_spec && o.kind == ProtocolKind::Relax)
        throw ConfigError("--effects", "effects", *flags->effects_spec,
                          "the relax protocol simulates its own effects (stretch, bending, jamming, wrapping, "
                          "sliding); --effects does not apply to it");
      if (run->direction && o.kind == ProtocolKind::Relax)
        throw ConfigError("--direction", "direction", *run->direction, "the relax protocol has no direction (a free patch)");
      if (run->direction) o.direction = parse_direction(*run->direction, "--direction", "direction");
      if (run->rate) set_protocol_option(o, "rate=" + *run->rate);
      // A key of another protocol, from the protocol file or a --set.
      auto refuse_foreign = [&](const std::string& source, const std::string& key, const std::string& shown,
                                const std::string& value) {
        if (const auto owner = owner_of(key); owner && *owner != command_kind)
          throw ConfigError(source, shown, value,
                            "only the " + to_string(*owner) + " protocol uses this key; `knitcal run " +
                                run->protocol + "` would ignore it");
      };
      if (run->config_file) {
        if (const toml::table* t = file["protocol"].as_table())
          for (const auto& [k, v] : *t) {
            if (const toml::table* kes = v.as_table(); kes && k.str() == "kes") {
              for (const auto& [kk, vv] : *kes)
                refuse_foreign(*run->config_file, "kes." + std::string(kk.str()),
                               "protocol.kes." + std::string(kk.str()), "");
            } else {
              refuse_foreign(*run->config_file, std::string(k.str()), "protocol." + std::string(k.str()), "");
            }
          }
      }
      for (const std::string& s : run->sets) {
        const auto eq = s.find('=');
        if (eq != std::string::npos) {
          const std::string key = s.substr(0, eq), value = s.substr(eq + 1);
          refuse_foreign("--set", key, key, value);
          if ((key == "direction" && run->direction) || (key == "rate" && run->rate))
            throw ConfigError("--set", key, value,
                              "also given as --" + key + " " + (key == "rate" ? *run->rate : *run->direction) +
                                  "; give it once");
          if (key == "direction" && o.kind == ProtocolKind::Relax)
            throw ConfigError("--set", key, value, "the relax protocol has no direction (a free patch)");
        }
        set_protocol_option(o, s);
        if (o.kind != command_kind)
          throw ConfigError("--set", "protocol", to_string(o.kind),
                            "the command runs `knitcal run " + run->protocol + "`; another protocol cannot be set");
      }
      // A bad protocol value, named by where it came from: a --set of the
      // key, else --rate or --direction, else the protocol file when it
      // gives the key (as protocol.KEY), else the defaults or the swatch.
      auto bad_value = [run, &file](const std::string& key, const std::string& value, const std::string& problem) {
        for (const std::string& s : run->sets)
          if (s.rfind(key + "=", 0) == 0) return ConfigError("--set", key, value, problem);
        if (key == "rate" && run->rate) return ConfigError("--rate", key, value, problem);
        if (key == "direction" && run->direction) return ConfigError("--direction", key, value, problem);
        if (run->config_file && file.at_path("protocol." + key))
          return ConfigError(*run->config_file, "protocol." + key, value, problem);
        return ConfigError("knitcal run", key, value, problem);
      };
      if (const std::string problem = o.validate(); !problem.empty()) {
        const OptionProblem p = split_option_problem(problem);
        throw bad_value(p.key, "", p.problem);
      }
      if (!run->loop_shape_out.empty() && o.kind != ProtocolKind::Relax)
        throw ConfigError("--loop-shape-out", "loop_shape_out", run->loop_shape_out,
                          "only the relax protocol measures a loop shape");
      // Check that outputs can be written before the run, not after.
      std::vector<std::string> inputs = flags->inputs();
      if (run->config_file) inputs.push_back(*run->config_file);
      check_outputs({{"-o", run->output}, {"--csv", run->csv}, {"--loop-shape-out", run->loop_shape_out}}, inputs);
      const SwatchSpec spec = flags->spec();
      if (o.kind == ProtocolKind::Relax)
        if (const auto p = relax_size_problem(spec)) {
          // Name what the user gave: the flag, else the swatch file.
          const bool flag = p->key == "courses" ? flags->courses.has_value() : flags->wales.has_value();
          throw ConfigError(flag ? "--" + p->key : flags->swatch_file.value_or("knitcal run relax"), p->key, p->value,
                            p->problem);
        }
      const Material material = flags->material();
      const Effects effects = flags->effects(protocol_effects(o));
      if (!effects.stretch && !effects.bending && !effects.wrapping)
        throw ConfigError("--effects", "effects", flags->effects_spec.value_or(effects.to_string()),
                          "no elastic term is on (stretch, bending, wrapping): the swatch has no stiffness to measure");
      // SIGINT / SIGTERM end the run at its next load or time step with the
      // curve so far, written as an incomplete result (a second one kills).
      std::signal(SIGINT, stop_on_signal);
      std::signal(SIGTERM, stop_on_signal);
      // A value that does not suit this swatch (checked by run_protocol, as
      // "protocol") is named by where it came from.
      const ProtocolResult r = [&] {
        try {
          return run_protocol(spec, material, effects, o, stderr_progress(run->protocol));
        } catch (const ConfigError& e) {
          if (e.source() != "protocol") throw;
          throw bad_value(e.key(), e.value(), e.problem());
        }
      }();
      std::signal(SIGINT, SIG_DFL);
      std::signal(SIGTERM, SIG_DFL);
      std::string command = "run " + run->protocol;
      if (!run->output.empty()) write_protocol_result(run->output, r, command);
      if (!run->csv.empty() && !r.curve.empty()) write_curve_csv(run->csv, r.curve, r.extra_columns);
      if (!run->loop_shape_out.empty() && r.relax) {
        const std::string tmp = run->loop_shape_out + ".tmp";
        {
          std::ofstream out(tmp);
          out << "# Loop shape measured by knitcal run relax (" << spec.pattern.name() << ")\n"
              << loop_shape_to_toml(r.relax->shape);
          if (!out) throw InputError(run->loop_shape_out + ": cannot write");
        }
        std::error_code ec;
        std::filesystem::rename(tmp, run->loop_shape_out, ec);
        if (ec) {
          std::filesystem::remove(tmp);
          throw InputError(run->loop_shape_out + ": cannot write: " + ec.message());
        }
      }
      if (flags->json) {
        std::cout << protocol_json(r) << "\n";
      } else {
        std::printf("%s%s: %d load steps, %d Newton iterations, %d failed solves, %.2f s\n", run->protocol.c_str(),
                    o.kind == ProtocolKind::Relax ? "" : (" (" + to_string(o.direction) + ")").c_str(),
                    r.load_steps, r.newton_iterations, r.failed_solves, r.wall_s);
        std::printf("effects: %s\n", r.effects.to_string().c_str());
        if (r.bend_gauge_effective_m)
          std::printf("free length between the clamps %.3g mm (bend_gauge_m %.3g mm, rounded to whole loops)\n",
                      1e3 * *r.bend_gauge_effective_m, 1e3 * o.bend_gauge_m);
        if (!r.kes.empty()) std::printf("%s", kes_table_text(r.kes).c_str());
        if (r.release)
          std::printf("residual strain at release %.4f, after recovery %.4f; mean sliding %.3g mm\n",
                      r.release->residual_strain_at_release, r.release->residual_strain_after_recovery,
                      1e3 * r.release->mean_sliding_m);
        if (r.relax)
          std::printf("loop width %.4f mm, height %.4f mm; shrinkage %+.4f across, %+.4f along\n",
                      1e3 * r.relax->loop_width_m, 1e3 * r.relax->loop_height_m, r.relax->width_shrinkage,
                      r.relax->height_shrinkage);
        if (r.regimes)
          std::printf("regimes: breaks at strain %.4f and %.4f; slopes %.4g, %.4g, %.4g N/m\n", r.regimes->breaks[0],
                      r.regimes->breaks[1], r.regimes->slopes[0], r.regimes->slopes[1], r.regimes->slopes[2]);
        if (!run->output.empty()) std::printf("wrote %s\n", run->output.c_str());
      }
      if (!r.complete) {
        std::fprintf(stderr, "knitcal: run %s incomplete: %s%s\n", run->protocol.c_str(), r.stop_reason.c_str(),
                     run->output.empty()  ? ""
                     : r.curve.empty()    ? " (it stopped before the first sample: the output has no curve, only the stop reason)"
                                          : " (the partial curve is in the output, marked incomplete)");
        return 4;
      }
      return 0;
    });
  });
}

}  // namespace knitcal::app
