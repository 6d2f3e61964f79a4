// knitcal study effects: for each protocol, what each effect the protocol
// leaves out would change and cost. One at a time, on top of the declared
// effects (protocol_effects): gravity, inertia + damping, friction; then
// everything on. The curve change is the RMS (and max) difference from the
// declared run's curve at its abscissae, relative to its max |y|.
//
// What to expect, honestly: the quasi-static protocols (tensile, shear, bend
// without `rate`) solve statics at every load step, where the mass matrix and
// damping do not enter; switching inertia on only allocates and assembles the
// mass matrix, so it can cost time but cannot change the curve. Gravity does
// act in statics (the swatch sags against its clamps). No protocol in this
// list drops friction (only relax does), so the friction row says so.
#include <algorithm>
#include <cmath>
#include <sstream>

#include "protocols/protocol.hpp"
#include "reports/study.hpp"
#include "sim/errors.hpp"
#include "sim/presets.hpp"

namespace knitcal {

namespace {

struct EffectsCase {
  std::string protocol;
  int size;
  std::vector<std::string> sets;
  double weight;  // relative cost, for the progress estimate
};

struct Variant {
  std::string name;  // declared, +gravity, +inertia+damping, +friction, all on
  Effects effects;
  bool run = true;
  std::string note;
};

}  // namespace

StudyResult run_effects_study(const StudyOptions& options) {
  StudyOutput out(options.output_dir);
  // Sizes and settings of bench protocols (measured here: tensile ≈ 10 s,
  // shear ≈ 6 s, bend ≈ 4 s per run on 6 × 6 / 5 × 5).
  const bool q = options.quick;
  auto sz = [&](int full) { return options.size > 0 ? options.size : q ? 4 : full; };
  std::vector<EffectsCase> cases = {
      {"tensile", sz(6), {"load_steps=" + std::string(q ? "4" : "15"), "max_force_N_per_m=5"}, 10},
      {"shear", sz(6), {"load_steps=" + std::string(q ? "3" : "8")}, 6},
      {"bend", sz(5), {"load_steps=" + std::string(q ? "3" : "6")}, 4},
      {"release", sz(6),
       {"load_steps=" + std::string(q ? "4" : "10"), "release_strain=0.3", "hold_s=0.01",
        "recovery_s=" + std::string(q ? "0.02" : "0.1")},
       10},
  };
  for (EffectsCase& c : cases)
    if (c.protocol == "bend" && c.size > 5) c.sets.push_back("max_curvature_per_m=150");

  // Plan every run first so that the progress estimate knows the total.
  std::vector<std::vector<Variant>> plans;
  double total = 0;
  for (const EffectsCase& c : cases) {
    ProtocolOptions o;
    set_protocol_option(o, "protocol=" + c.protocol);
    for (const std::string& s : c.sets) set_protocol_option(o, s);
    const Effects declared = protocol_effects(o);
    std::vector<Variant> plan;
    plan.push_back({"declared", declared, true, ""});
    for (const std::string& extra : {std::string("gravity"), std::string("inertia+damping"), std::string("friction")}) {
      Variant v{"+" + extra, declared, true, ""};
      const std::string name = extra == "inertia+damping" ? "inertia" : extra;
      if (declared.get(name)) {
        v.run = false;
        v.note = "already declared";
      } else {
        v.effects.apply(extra == "inertia+damping" ? "+inertia,+damping" : "+" + extra);
        if (extra == "inertia+damping" && !o.rate)
          v.note = "quasi-static: the static solve ignores the mass matrix and damping";
        if (v.effects.to_string() == Effects::all().to_string()) v.note += (v.note.empty() ? "" : "; ") + std::string("= all on");
      }
      plan.push_back(v);
    }
    // All on, unless declared or one single addition already is everything
    // (release declares all but gravity): then that row stands for it.
    Variant all{"all on", Effects::all(), true, ""};
    for (const Variant& v : plan)
      if (v.run && v.effects.to_string() == all.effects.to_string()) {
        all.run = false;
        all.note = "same as " + v.name;
        break;
      }
    plan.push_back(all);
    for (const Variant& v : plan) total += v.run ? c.weight * c.size * c.size / 36.0 : 0;
    plans.push_back(plan);
  }

  StudyProgress progress("effects", total, options.progress);
  double done = 0;
  const Material material = preset("sweater").material;
  std::ostringstream csv, md;
  StudyResult result;
  csv << "protocol,swatch,variant,effects,complete,time_s,time_ratio,curve_change_rms,curve_change_max,"
         "paired_samples,load_steps,newton_iterations,note\n";
  md << "# Effects beyond what each protocol declares\n\n"
     << "Garter swatches with the sweater preset. Each row switches one effect on beyond the protocol's declared "
        "effects (protocol_effects), or all of them. Curve change: RMS (max) of the difference from the declared "
        "run's curve at its abscissae, per branch and leg, relative to the declared curve's max |y|. Time ratio: "
        "the row's wall time over the declared run's.\n\n"
     << "| protocol | swatch | variant | effects | time, s | time ratio | curve change RMS (max) | note |\n"
     << "|---|---|---|---|---|---|---|---|\n";
  for (size_t ci = 0; ci < cases.size(); ++ci) {
    const EffectsCase& c = cases[ci];
    ProtocolOptions o;
    set_protocol_option(o, "protocol=" + c.protocol);
    for (const std::string& s : c.sets) set_protocol_option(o, s);
    const SwatchSpec spec = preset_swatch("sweater", "garter", c.size, c.size);
    ProtocolResult declared_result;
    std::vector<std::pair<Variant, ProtocolResult>> results;
    for (const Variant& v : plans[ci]) {
      ProtocolResult r;
      if (v.run) {
        const double w = c.weight * c.size * c.size / 36.0;
        const std::string label = c.protocol + " " + v.name;
        r = run_protocol(spec, material, v.effects, o, [&](double fraction, const std::string&) {
          progress.update(done + w * fraction, label);
        });
        done += w;
        progress.update(done, label + " done", true);
      }
      if (v.name == "declared") declared_result = r;
      results.emplace_back(v, std::move(r));
    }
    for (const auto& [v, r] : results) {
      const std::string size = std::to_string(c.size) + "x" + std::to_string(c.size);
      CurveDifference d;
      double ratio = NAN;
      std::string note = v.note;
      if (v.run) {
        d = v.name == "declared" ? CurveDifference{0, 0, static_cast<int>(r.curve.size())}
                                 : curve_difference(r.curve, declared_result.curve);
        ratio = r.wall_s / declared_result.wall_s;
        if (!r.complete) note += (note.empty() ? "" : "; ") + ("incomplete: " + r.stop_reason);
        if (r.release && declared_result.release && v.name != "declared") {
          char buf[160];
          std::snprintf(buf, sizeof buf, "residual strain after recovery %.4f vs %.4f declared",
                        r.release->residual_strain_after_recovery,
                        declared_result.release->residual_strain_after_recovery);
          note += (note.empty() ? "" : "; ") + std::string(buf);
        }
      }
      const std::string fx = v.run ? v.effects.to_string() : "";
      csv << c.protocol << "," << size << "," << csv_cell(v.name) << "," << csv_cell(fx) << ","
          << (v.run ? (r.complete ? "1" : "0") : "") << "," << (v.run ? json_number(r.wall_s) : "") << ","
          << (v.run ? json_number(ratio) : "") << "," << (v.run ? json_number(d.rms) : "") << ","
          << (v.run ? json_number(d.max) : "") << "," << (v.run ? std::to_string(d.paired) : "") << ","
          << (v.run ? std::to_string(r.load_steps) : "") << "," << (v.run ? std::to_string(r.newton_iterations) : "")
          << "," << csv_cell(note) << "\n";
      md << "| " << c.protocol << " | " << size << " | " << v.name << " | " << (v.run ? fx : "—") << " | "
         << (v.run ? study_number(r.wall_s, "%.2f") : "—") << " | " << (v.run ? study_number(ratio, "%.2f") : "—")
         << " | "
         << (v.run ? study_number(100 * d.rms, "%.3g") + " % (" + study_number(100 * d.max, "%.3g") + " %)"
                   : std::string("—"))
         << " | " << note << " |\n";
      std::ostringstream j;
      j << "{\"study\": \"effects\", \"protocol\": " << json_string(c.protocol) << ", \"swatch\": "
        << json_string(size) << ", \"variant\": " << json_string(v.name) << ", \"ran\": "
        << (v.run ? "true" : "false") << ", \"effects\": " << json_string(fx)
        << ", \"complete\": " << (v.run && r.complete ? "true" : "false")
        << ", \"time_s\": " << json_number(v.run ? r.wall_s : NAN) << ", \"time_ratio\": " << json_number(ratio)
        << ", \"curve_change_rms\": " << json_number(d.rms) << ", \"curve_change_max\": " << json_number(d.max)
        << ", \"paired_samples\": " << d.paired << ", \"note\": " << json_string(note) << "}";
      result.json_rows.push_back(j.str());
    }
  }
  md << "\nTotal " << study_number(progress.elapsed_s(), "%.0f") << " s.\n";
  out.write("effects.csv", csv.str());
  out.write("effects.md", md.str());
  result.markdown = md.str();
  result.files = out.commit();
  result.wall_s = progress.elapsed_s();
  return result;
}

}  // namespace knitcal
