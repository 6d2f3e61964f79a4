// knitcal bench protocols: for each protocol, the curve and the time with the
// effects the protocol declares against everything on, so a user sees
// whether dropping the irrelevant effects changes the curve by less than 1 %
// of its maximum and what it saves. A third run, with the declared effects
// and the Newton tolerance halved, gives the curve's own path noise: the
// change that any perturbation of the solves makes, against which an
// effect's change can be told apart.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <sstream>

#include "apps/commands.hpp"
#include "apps/common.hpp"
#include "protocols/protocol.hpp"
#include "sim/errors.hpp"

namespace knitcal::app {

namespace {

struct Case {
  std::string name;
  std::vector<std::string> sets;
  ProtocolOptions options;  // from `sets`, checked before the table's header
};

// Largest |y_a − y_b| over a's samples, b interpolated at a's abscissae on
// the same branch (the adaptive load steps of two runs need not coincide),
// relative to max |y_b|. Counts the samples compared.
double curve_change(const Curve& a, const Curve& b, int* paired) {
  double peak = 0, worst = 0;
  *paired = 0;
  for (double y : b.y) peak = std::max(peak, std::abs(y));
  for (Branch br : {Branch::Load, Branch::Unload}) {
    const Curve ab = a.select(br), bb = b.select(br);
    if (ab.size() < 2 || bb.size() < 2) continue;
    for (size_t i = 0; i < ab.size(); ++i) {
      double yb = NAN;
      try {
        yb = interpolate(bb, br, ab.x[i]);
      } catch (const InputError&) {
        // A branch that is not monotone in x (a shear or bending cycle has
        // two legs per branch): compare sample by sample instead.
        if (i < bb.size() && bb.x[i] == ab.x[i]) yb = bb.y[i];
      }
      if (!std::isfinite(yb)) continue;
      worst = std::max(worst, std::abs(ab.y[i] - yb));
      ++*paired;
    }
  }
  return peak > 0 ? worst / peak : 0.0;
}

}  // namespace

void register_bench_protocols(CLI::App& bench) {
  auto* cmd = bench.add_subcommand(
      "protocols", "each protocol with its own effects against all effects on: curve change and time ratio");
  auto flags = std::make_shared<SwatchFlags>();
  auto protocols = std::make_shared<std::string>("tensile,shear,bend,release");
  auto load_steps = std::make_shared<int>(10);
  flags->add_to(*cmd, false);
  cmd->add_option("--protocols", *protocols, "comma list of tensile, shear, bend, release");
  cmd->add_option("--load-steps", *load_steps, "load steps per leg");
  cmd->callback([=] {
    set_selected([=] {
      SwatchFlags f = *flags;
      if (!f.courses) f.courses = 6;
      if (!f.wales) f.wales = 6;
      const SwatchSpec spec = f.spec();
      const Material material = f.material();
      std::vector<Case> cases;
      std::stringstream ss(*protocols);
      for (std::string name; std::getline(ss, name, ',');) {
        Case c{name, {"protocol=" + name, "load_steps=" + std::to_string(*load_steps)}};
        if (name == "tensile") c.sets.push_back("max_force_N_per_m=5");
        if (name == "release") {
          c.sets.push_back("release_strain=0.3");
          c.sets.push_back("recovery_s=0.1");
          c.sets.push_back("hold_s=0.01");
        }
        if (name == "bend" && spec.courses > 5) c.sets.push_back("max_curvature_per_m=150");
        const ProtocolKind kind = parse_protocol(name, "--protocols", "protocols");
        if (kind == ProtocolKind::Relax || kind == ProtocolKind::Swing)
          throw ConfigError("--protocols", "protocols", name,
                            kind == ProtocolKind::Relax
                                ? "relax has no curve to compare; known here: tensile, shear, bend, release"
                                : "swing declares every effect, so nothing is dropped to compare; known here: "
                                  "tensile, shear, bend, release");
        // The options checked before the table's header is printed: the
        // only one the user sets is --load-steps; the rest are this bench's.
        ProtocolOptions& o = c.options;
        for (const std::string& s : c.sets) set_protocol_option(o, s);
        if (const std::string problem = o.validate(); !problem.empty()) {
          const OptionProblem p = split_option_problem(problem);
          throw ConfigError(p.key == "load_steps" ? "--load-steps" : "bench protocols", p.key, "", p.problem);
        }
        try {
          check_protocol_fits_swatch(spec, o);
        } catch (const ConfigError& e) {
          throw ConfigError("bench protocols " + name, e.key(), e.value(), e.problem());
        }
        cases.push_back(c);
      }
      if (cases.empty()) throw ConfigError("--protocols", "protocols", *protocols, "empty list");
      if (!flags->json)
        std::printf("%-9s %-58s %9s %9s %7s %12s %12s\n", "protocol", "effects (declared)", "time_s", "all_on_s",
                    "ratio", "curve_change", "path_noise");
      for (const Case& c : cases) {
        const ProtocolOptions& o = c.options;
        const Effects declared = protocol_effects(o);
        const ProtocolResult a = run_protocol(spec, material, declared, o);
        Effects all = Effects::all();
        ProtocolOptions o_all = o;
        const ProtocolResult b = run_protocol(spec, material, all, o_all);
        ProtocolOptions o_tight = o;
        o_tight.tolerance = 0.5 * o.tolerance;
        const ProtocolResult n = run_protocol(spec, material, declared, o_tight);
        int paired = 0, paired_noise = 0;
        const double change = curve_change(a.curve, b.curve, &paired);
        const double noise = curve_change(n.curve, a.curve, &paired_noise);
        if (flags->json)
          std::printf("{\"protocol\": \"%s\", \"effects\": \"%s\", \"time_s\": %.4g, \"all_effects_time_s\": %.4g, "
                      "\"time_ratio\": %.4g, \"curve_change_of_max\": %.4g, \"path_noise_of_max\": %.4g, "
                      "\"paired_samples\": %d, \"complete\": %s}\n",
                      c.name.c_str(), declared.to_string().c_str(), a.wall_s, b.wall_s, b.wall_s / a.wall_s, change,
                      noise, paired, a.complete && b.complete && n.complete ? "true" : "false");
        else
          std::printf("%-9s %-58s %9.2f %9.2f %7.2f %11.2f%% %11.2f%%\n", c.name.c_str(),
                      declared.to_string().c_str(), a.wall_s, b.wall_s, b.wall_s / a.wall_s, 100 * change,
                      100 * noise);
        std::fflush(stdout);
      }
      return 0;
    });
  });
}

}  // namespace knitcal::app
