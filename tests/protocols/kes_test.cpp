// KES figures against curves whose figures are known in closed form:
// linear and quadratic tensile loading, lossy unloading, shear and bending
// loops of known slope and hysteresis width; plus the unit conversions and
// the text and JSON output.
#include "protocols/kes.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <map>

#include "sim/errors.hpp"

namespace knitcal {
namespace {

const KesFigure& get(const std::vector<KesFigure>& figures, const std::string& name) {
  for (const auto& f : figures)
    if (f.name == name) return f;
  static const KesFigure none;
  ADD_FAILURE() << "no figure " << name;
  return none;
}

bool contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

// F = k ε from 0 to ε_top on loading, then (optionally) an unloading F(ε)
// from ε_top back to 0, both sampled every ε_top / n.
template <class Load, class Unload>
Curve tensile_curve(double eps_top, int n, Load load, Unload unload, bool with_unload = true) {
  Curve c;
  for (int i = 0; i <= n; ++i) {
    const double e = eps_top * i / n;
    c.add(e, load(e), Branch::Load);
  }
  if (with_unload)
    for (int i = n - 1; i >= 0; --i) {
      const double e = eps_top * i / n;
      c.add(e, unload(e), Branch::Unload);
    }
  return c;
}

TEST(KesTensile, LinearElasticLoopGivesLinearityOneAndFullResilience) {
  const double k = 200.0, fm = 49.0;
  auto line = [&](double e) { return k * e; };
  // Loading goes past F_m (as a protocol run's last step does), unloading
  // retraces the same line.
  const Curve c = tensile_curve(0.3, 30, line, line);
  KesOptions o;
  o.max_force_N_per_m = fm;
  const auto f = tensile_figures(c, o);
  ASSERT_EQ(f.size(), 4u);
  EXPECT_EQ(f[0].name, "EMT");
  EXPECT_EQ(f[1].name, "LT");
  EXPECT_EQ(f[2].name, "WT");
  EXPECT_EQ(f[3].name, "RT");
  const double em = fm / k;
  EXPECT_NEAR(get(f, "EMT").value, em, 1e-12);
  EXPECT_NEAR(get(f, "EMT").kes_value, 100 * em, 1e-10);
  EXPECT_EQ(get(f, "EMT").kes_units, "%");
  EXPECT_NEAR(get(f, "WT").value, 0.5 * fm * em, 1e-10);
  EXPECT_NEAR(get(f, "WT").kes_value, 0.5 * fm * em / 0.980665, 1e-10);
  EXPECT_EQ(get(f, "WT").units, "N/m");
  EXPECT_EQ(get(f, "WT").kes_units, "gf·cm/cm²");
  EXPECT_NEAR(get(f, "LT").value, 1.0, 1e-9);
  EXPECT_NEAR(get(f, "RT").value, 100.0, 1e-9);
  for (const auto& fig : f) EXPECT_EQ(fig.note, "") << fig.name;
}

TEST(KesTensile, LossyUnloadingGivesItsResilience) {
  // Loading F = kε exactly to F_m; unloading F = k ε²/ε_m through the same
  // end points: WT′ = k ε_m²/3, WT = k ε_m²/2, RT = 200/3 %.
  const double k = 100.0, fm = 20.0, em = fm / k;
  const Curve c = tensile_curve(
      em, 4000, [&](double e) { return k * e; }, [&](double e) { return k * e * e / em; });
  KesOptions o;
  o.max_force_N_per_m = fm;
  const auto f = tensile_figures(c, o);
  EXPECT_NEAR(get(f, "EMT").value, em, 1e-12);
  EXPECT_NEAR(get(f, "LT").value, 1.0, 1e-9);
  EXPECT_NEAR(get(f, "RT").value, 200.0 / 3.0, 1e-4);
  EXPECT_EQ(get(f, "RT").note, "");
}

TEST(KesTensile, UnloadingStartsAtTheTurningPoint) {
  // The protocol writes the turning point once, as loading; WT′ must still
  // include the first unloading step. A coarse linear loop shows it: 4
  // steps, each a quarter of the area.
  Curve c;
  for (int i = 0; i <= 4; ++i) c.add(0.05 * i, 100 * 0.05 * i, Branch::Load);
  for (int i = 3; i >= 0; --i) c.add(0.05 * i, 100 * 0.05 * i, Branch::Unload);
  KesOptions o;
  o.max_force_N_per_m = 20;  // reached exactly at the last loading sample
  EXPECT_NEAR(get(tensile_figures(c, o), "RT").value, 100.0, 1e-9);
}

// A lossless curve that starts in compression (a slack or compressed
// specimen at zero extension): the tester reads zero below F = 0 on both
// branches, so WT counts only the tensile part and RT is 100 %.
TEST(KesTensile, CompressedStartLosslessGivesFullResilience) {
  Curve c;
  const double xs[] = {0.0, 0.1, 0.2, 0.3}, ys[] = {-2.0, 0.0, 24.5, 49.0};
  for (int i = 0; i < 4; ++i) c.add(xs[i], ys[i], Branch::Load);
  for (int i = 2; i >= 0; --i) c.add(xs[i], ys[i], Branch::Unload);
  KesOptions o;
  o.max_force_N_per_m = 49.0;
  const auto f = tensile_figures(c, o);
  EXPECT_NEAR(get(f, "EMT").value, 0.3, 1e-12);
  EXPECT_NEAR(get(f, "WT").value, 0.5 * 0.1 * 24.5 + 0.5 * 0.1 * (24.5 + 49.0), 1e-9);
  EXPECT_NEAR(get(f, "RT").value, 100.0, 1e-9);
}

TEST(KesTensile, QuadraticLoadingGivesTwoThirdsLinearity) {
  const double a = 1000.0, fm = 49.0, em = std::sqrt(fm / a);
  auto quad = [&](double e) { return a * e * e; };
  const Curve c = tensile_curve(0.3, 6000, quad, quad, false);
  KesOptions o;
  o.max_force_N_per_m = fm;
  const auto f = tensile_figures(c, o);
  EXPECT_NEAR(get(f, "EMT").value, em, 1e-6);
  EXPECT_NEAR(get(f, "WT").value, a * em * em * em / 3, 1e-4 * a * em * em * em / 3);
  EXPECT_NEAR(get(f, "LT").value, 2.0 / 3.0, 1e-3);
  EXPECT_EQ(get(f, "LT").note, "");
}

TEST(KesTensile, CurveThatNeverReachesFmIsFlagged) {
  const double k = 100.0;
  auto line = [&](double e) { return k * e; };
  const Curve c = tensile_curve(0.3, 30, line, line);  // at most 30 N/m < 49
  const auto f = tensile_figures(c);
  // The figures are those at the curve's maximum force, and say so.
  EXPECT_NEAR(get(f, "EMT").value, 0.3, 1e-12);
  EXPECT_NEAR(get(f, "WT").value, 0.5 * 30 * 0.3, 1e-10);
  EXPECT_NEAR(get(f, "LT").value, 1.0, 1e-9);
  EXPECT_NEAR(get(f, "RT").value, 100.0, 1e-9);
  EXPECT_TRUE(contains(get(f, "EMT").note, "not reached")) << get(f, "EMT").note;
  EXPECT_TRUE(contains(get(f, "EMT").note, "49")) << get(f, "EMT").note;
  for (const auto& fig : f) EXPECT_NE(fig.note, "") << fig.name;

  // F_m ≤ 0 asks for the maximum: the same values, no flag.
  KesOptions o;
  o.max_force_N_per_m = 0;
  const auto g = tensile_figures(c, o);
  EXPECT_NEAR(get(g, "EMT").value, 0.3, 1e-12);
  for (const auto& fig : g) EXPECT_EQ(fig.note, "") << fig.name;
}

TEST(KesTensile, NoUnloadingBranchGivesNaNResilience) {
  auto line = [](double e) { return 200 * e; };
  const auto f = tensile_figures(tensile_curve(0.3, 30, line, line, false));
  EXPECT_NEAR(get(f, "EMT").value, 0.245, 1e-12);
  EXPECT_NEAR(get(f, "LT").value, 1.0, 1e-9);
  EXPECT_TRUE(std::isnan(get(f, "RT").value));
  EXPECT_TRUE(std::isnan(get(f, "RT").kes_value));
  EXPECT_TRUE(contains(get(f, "RT").note, "no unloading")) << get(f, "RT").note;
}

TEST(KesTensile, NoLoadingGivesNaNEverywhere) {
  Curve c;
  c.add(0.0, 1.0);
  for (const auto& fig : tensile_figures(c)) {
    EXPECT_TRUE(std::isnan(fig.value)) << fig.name;
    EXPECT_NE(fig.note, "") << fig.name;
  }
}

TEST(KesTensile, MeasuredMeanCurve) {
  // Stockinette along the courses: 35 N/m at ε = 0.1, 65 at 0.2 (README), so
  // F_m = 49 N/m is reached between; no unloading was recorded.
  const char* env = std::getenv("KNITCAL_REAL_DATA_DIR");
  const std::filesystem::path path =
      std::filesystem::path(env ? env : "/work/shared/data/real") / "acrylic_stockinette_x_mean.csv";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "no measured curve at " << path;
  CsvReadOptions ro;
  ro.require_monotone = true;
  const auto f = tensile_figures(read_curve_csv(path.string(), ro));
  EXPECT_GT(get(f, "EMT").value, 0.1);
  EXPECT_LT(get(f, "EMT").value, 0.2);
  EXPECT_EQ(get(f, "EMT").note, "");
  EXPECT_GT(get(f, "LT").value, 0.3);
  EXPECT_LT(get(f, "LT").value, 1.5);
  EXPECT_TRUE(std::isnan(get(f, "RT").value));
}

// A loop 0 → +top → 0 → −top → 0 sampled every `step`: loading
// F = slope·x ± w/2 (away from zero: + on the positive side, − on the
// negative side), unloading F = slope·x ∓ w/2; at x = 0 the force is 0 on
// the way out. Every sample is labelled Load: the legs come from x alone.
Curve loop(double top, double step, double slope_pos, double w_pos, double slope_neg, double w_neg,
           bool negative_half = true) {
  const int n = static_cast<int>(std::lround(top / step));
  Curve c;
  c.x_name = "x";
  c.y_name = "y";
  for (int i = 0; i <= n; ++i) c.add(i * step, i == 0 ? 0.0 : slope_pos * i * step + 0.5 * w_pos);
  for (int i = n; i >= 0; --i) c.add(i * step, slope_pos * i * step - 0.5 * w_pos);
  if (!negative_half) return c;
  for (int i = 1; i <= n; ++i) c.add(-i * step, -slope_neg * i * step - 0.5 * w_neg);
  for (int i = n; i >= 0; --i) c.add(-i * step, -slope_neg * i * step + 0.5 * w_neg);
  return c;
}

TEST(KesShear, LoopOfKnownSlopeAndHysteresis) {
  const double g = 0.8, h = 0.3;  // N/m/deg, N/m
  Curve c = loop(8.0, 0.25, g, h, g, h);
  c.x_name = "shear_angle_deg";
  c.y_name = "shear_force_N_per_m";
  const auto f = shear_figures(c);
  ASSERT_EQ(f.size(), 3u);
  EXPECT_NEAR(get(f, "G").value, g, 1e-12);
  EXPECT_NEAR(get(f, "2HG").value, h, 1e-12);
  EXPECT_NEAR(get(f, "2HG5").value, h, 1e-12);
  EXPECT_NEAR(get(f, "G").kes_value, g / 0.980665, 1e-12);
  EXPECT_NEAR(get(f, "2HG").kes_value, h / 0.980665, 1e-12);
  EXPECT_EQ(get(f, "G").units, "N/m/deg");
  EXPECT_EQ(get(f, "G").kes_units, "gf/cm·deg");
  EXPECT_EQ(get(f, "2HG5").kes_units, "gf/cm");
  for (const auto& fig : f) EXPECT_EQ(fig.note, "") << fig.name;
}

TEST(KesShear, AveragesThePositiveAndNegativeSides) {
  const auto f = shear_figures(loop(8.0, 0.25, 0.8, 0.3, 1.2, 0.5));
  EXPECT_NEAR(get(f, "G").value, 1.0, 1e-12);
  EXPECT_NEAR(get(f, "2HG").value, 0.4, 1e-12);
  EXPECT_NEAR(get(f, "2HG5").value, 0.4, 1e-12);
}

TEST(KesShear, PositiveHalfCycleAloneIsUsedAndNoted) {
  const auto f = shear_figures(loop(8.0, 0.25, 0.8, 0.3, 0, 0, false));
  EXPECT_NEAR(get(f, "G").value, 0.8, 1e-12);
  EXPECT_NEAR(get(f, "2HG").value, 0.3, 1e-12);
  EXPECT_NEAR(get(f, "2HG5").value, 0.3, 1e-12);
  for (const auto& fig : f) EXPECT_TRUE(contains(fig.note, "positive side only")) << fig.note;
}

TEST(KesShear, RangeNotCoveredIsNaN) {
  // ±3° does not reach the 5° of G and 2HG5; 2HG at 0.5° is fine.
  const auto f = shear_figures(loop(3.0, 0.25, 0.8, 0.3, 0.8, 0.3));
  EXPECT_TRUE(std::isnan(get(f, "G").value));
  EXPECT_TRUE(contains(get(f, "G").note, "not 5")) << get(f, "G").note;
  EXPECT_NEAR(get(f, "2HG").value, 0.3, 1e-12);
  EXPECT_TRUE(std::isnan(get(f, "2HG5").value));
  EXPECT_TRUE(std::isnan(get(f, "2HG5").kes_value));
}

TEST(KesShear, ZeroCrossingBetweenSamplesSplitsTheLegs) {
  // A lossless F = G φ loop whose return sweep +8.4 → −8.1 steps by 1.5°,
  // so no sample falls on 0: the step 0.9 → −0.6 lies mostly on the positive
  // side, and only its split at 0 lets the negative loading leg cover −0.5°.
  const double g = 0.6;
  Curve c;
  for (int i = 0; i <= 28; ++i) c.add(0.3 * i, g * 0.3 * i);
  for (int k = 1; k <= 11; ++k) c.add(8.4 - 1.5 * k, g * (8.4 - 1.5 * k));
  for (int i = 27; i >= 0; --i) c.add(-0.3 * i, -g * 0.3 * i);
  const auto f = shear_figures(c);
  EXPECT_NEAR(get(f, "G").value, g, 1e-12);
  EXPECT_NEAR(get(f, "2HG").value, 0.0, 1e-12);
  EXPECT_NEAR(get(f, "2HG5").value, 0.0, 1e-12);
  for (const auto& fig : f) EXPECT_EQ(fig.note, "") << fig.name;
}

// An odd-symmetric loop 0 → +top → 0 → −top → 0 sampled every `step`,
// loading along F = load(|x|) and unloading along F = unload(|x|) (both
// with the sign of x).
template <class Load, class Unload>
Curve branch_loop(double top, double step, Load load, Unload unload) {
  const int n = static_cast<int>(std::lround(top / step));
  Curve c;
  for (int i = 0; i <= n; ++i) c.add(i * step, load(i * step));
  for (int i = n; i >= 0; --i) c.add(i * step, unload(i * step));
  for (int i = 1; i <= n; ++i) c.add(-i * step, -load(i * step));
  for (int i = n; i >= 0; --i) c.add(-i * step, -unload(i * step));
  return c;
}

// A nonlinear loop whose unloading is half as steep as its loading: G is
// the loading secant over 0.5–5° (a wrong branch or range would not give
// it), 2HG and 2HG5 the gaps at 0.5° and 5°. Samples every 0.5°, so both
// ends of the range fall on samples.
TEST(KesShear, SlopeFromTheLoadingLegOverItsRange) {
  const double a = 0.6, c3 = 0.01, w = 0.3;
  auto load = [&](double x) { return x == 0 ? 0.0 : a * x + c3 * x * x * x + 0.5 * w; };
  auto unload = [&](double x) { return 0.5 * (a * x + c3 * x * x * x) - 0.5 * w; };
  const auto f = shear_figures(branch_loop(8.0, 0.5, load, unload));
  EXPECT_NEAR(get(f, "G").value, (load(5.0) - load(0.5)) / 4.5, 1e-12);
  EXPECT_NEAR(get(f, "2HG").value, load(0.5) - unload(0.5), 1e-12);
  EXPECT_NEAR(get(f, "2HG5").value, load(5.0) - unload(5.0), 1e-12);
}

// A repeated sample inside a leg (a measured curve's encoder resolution)
// neither splits the leg nor changes the figures; nor does a duplicated
// turning point.
TEST(KesShear, RepeatedSampleInsideALegIsSkipped) {
  const double g = 0.8, h = 0.3;
  const Curve clean = loop(8.0, 0.25, g, h, g, h);
  Curve c;
  for (size_t i = 0; i < clean.size(); ++i) {
    c.add(clean.x[i], clean.y[i]);
    if (std::abs(std::abs(clean.x[i]) - 2.0) < 1e-12 || std::abs(std::abs(clean.x[i]) - 8.0) < 1e-12)
      c.add(clean.x[i], clean.y[i]);
  }
  ASSERT_GT(c.size(), clean.size() + 4);
  const auto f = shear_figures(c);
  EXPECT_NEAR(get(f, "G").value, g, 1e-12);
  EXPECT_NEAR(get(f, "2HG").value, h, 1e-12);
  EXPECT_NEAR(get(f, "2HG5").value, h, 1e-12);
  for (const auto& fig : f) EXPECT_EQ(fig.note, "") << fig.name << ": " << fig.note;
}

// The bending range is 50–150 1/m (0.5–1.5 cm⁻¹) and 2HB is read at
// 100 1/m: on a nonlinear loop a range off by a factor of ten, or the
// unloading branch, gives another B.
TEST(KesBending, RigidityFromTheLoadingLegOver50To150PerMetre) {
  const double b = 5e-6, c3 = 1e-10, w = 2e-4;
  auto load = [&](double x) { return x == 0 ? 0.0 : b * x + c3 * x * x * x + 0.5 * w; };
  auto unload = [&](double x) { return 0.6 * (b * x + c3 * x * x * x) - 0.5 * w; };
  const auto f = bending_figures(branch_loop(250.0, 5.0, load, unload));
  const double expected = (load(150.0) - load(50.0)) / 100.0;
  EXPECT_NEAR(get(f, "B").value, expected, 1e-12 * expected);
  EXPECT_GT(expected, 1.5 * b);  // the cubic term matters over this range
  EXPECT_NEAR(get(f, "2HB").value, load(100.0) - unload(100.0), 1e-12);
}

TEST(KesBending, LoopOfKnownRigidityAndHysteresis) {
  const double b = 5e-6, h = 2e-4;  // N·m²/m, N·m/m
  Curve c = loop(250.0, 5.0, b, h, b, h);
  c.x_name = "curvature_per_m";
  c.y_name = "moment_N_m_per_m";
  const auto f = bending_figures(c);
  ASSERT_EQ(f.size(), 2u);
  EXPECT_NEAR(get(f, "B").value, b, 1e-12 * b);
  EXPECT_NEAR(get(f, "2HB").value, h, 1e-12 * h);
  EXPECT_NEAR(get(f, "B").kes_value, b / 9.80665e-5, 1e-9);
  EXPECT_NEAR(get(f, "2HB").kes_value, h / 9.80665e-3, 1e-9);
  EXPECT_EQ(get(f, "B").units, "N·m²/m");
  EXPECT_EQ(get(f, "B").kes_units, "gf·cm²/cm");
  EXPECT_EQ(get(f, "2HB").units, "N·m/m");
  EXPECT_EQ(get(f, "2HB").kes_units, "gf·cm/cm");
  for (const auto& fig : f) EXPECT_EQ(fig.note, "") << fig.name;
}

TEST(KesUnits, ConversionsMatchTheProtocolConstantsAndRoundTrip) {
  EXPECT_EQ(kGfPerCm_in_N_per_m, 0.980665);
  EXPECT_EQ(kGfCm2PerCm_in_N_m2_per_m, 9.80665e-5);
  EXPECT_EQ(kGfCmPerCm_in_N_m_per_m, 9.80665e-3);
  // One KES unit of each figure, in SI.
  const std::map<std::string, double> one_kes_unit = {
      {"EMT", 0.01},      {"LT", 1.0},        {"WT", 0.980665},      {"RT", 1.0},
      {"G", 0.980665},    {"2HG", 0.980665},  {"2HG5", 0.980665},    {"B", 9.80665e-5},
      {"2HB", 9.80665e-3},
  };
  for (const auto& [name, si] : one_kes_unit) {
    EXPECT_NEAR(to_kes_units(name, si), 1.0, 1e-15) << name;
    EXPECT_NEAR(from_kes_units(name, 1.0), si, 1e-15 * si) << name;
    for (double v : {0.0, 1.0, -2.5, 3.7e-6, 1234.5}) {
      EXPECT_DOUBLE_EQ(from_kes_units(name, to_kes_units(name, v)), v) << name;
      EXPECT_DOUBLE_EQ(to_kes_units(name, from_kes_units(name, v)), v) << name;
    }
    EXPECT_TRUE(std::isnan(to_kes_units(name, std::nan(""))));
  }
  EXPECT_THROW(to_kes_units("MIU", 1.0), InputError);
  EXPECT_THROW(from_kes_units("", 1.0), InputError);
}

TEST(KesOutput, JsonWritesNaNAsNull) {
  auto line = [](double e) { return 200 * e; };
  const auto f = tensile_figures(tensile_curve(0.3, 30, line, line, false));
  const std::string json = kes_json(f);
  EXPECT_EQ(json.front(), '{');
  EXPECT_EQ(json.back(), '}');
  EXPECT_TRUE(contains(json, "\"EMT\": {\"value\": 0.245")) << json;
  EXPECT_TRUE(contains(json, "\"kes_units\": \"gf·cm/cm²\"")) << json;
  EXPECT_TRUE(contains(json, "\"RT\": {\"value\": null, \"units\": \"%\", \"kes_value\": null")) << json;
  EXPECT_TRUE(contains(json, "\"note\": \"no unloading branch\"")) << json;
  EXPECT_FALSE(contains(json, "nan")) << json;
  EXPECT_FALSE(contains(json, "NaN")) << json;
}

// Display width of UTF-8 text (code points).
size_t width(const std::string& s) {
  size_t n = 0;
  for (unsigned char c : s) n += (c & 0xC0) != 0x80;
  return n;
}

TEST(KesOutput, TableColumnsAreAligned) {
  std::vector<KesFigure> f = {
      {"EMT", 0.245, "1", 24.5, "%", ""},
      {"WT", 6.0025, "N/m", 6.0025 / 0.980665, "gf·cm/cm²", ""},
      {"RT", std::nan(""), "%", std::nan(""), "%", "no unloading branch"},
  };
  const std::string text = kes_table_text(f);
  std::vector<std::string> lines;
  for (size_t start = 0, end; (end = text.find('\n', start)) != std::string::npos; start = end + 1)
    lines.push_back(text.substr(start, end - start));
  ASSERT_EQ(lines.size(), 4u) << text;
  EXPECT_TRUE(lines[0].starts_with("figure")) << text;
  // The value column (right-aligned) ends, and the units column starts, at
  // the same display column on every line.
  const std::vector<std::pair<std::string, std::string>> cells = {
      {"value", "units"}, {"0.245", "1"}, {"6.0025", "N/m"}, {"NaN", "%"}};
  size_t value_end = 0, units_start = 0;
  for (size_t i = 0; i < lines.size(); ++i) {
    const size_t name_end = lines[i].find(' ');
    const size_t v = lines[i].find(cells[i].first, name_end);
    ASSERT_NE(v, std::string::npos) << lines[i];
    const size_t u = lines[i].find(cells[i].second, v + cells[i].first.size());
    ASSERT_NE(u, std::string::npos) << lines[i];
    const size_t ve = width(lines[i].substr(0, v + cells[i].first.size()));
    const size_t us = width(lines[i].substr(0, u));
    if (i == 0) {
      value_end = ve;
      units_start = us;
    }
    EXPECT_EQ(ve, value_end) << text;
    EXPECT_EQ(us, units_start) << text;
  }
  EXPECT_TRUE(contains(lines[3], "no unloading branch")) << text;
}

TEST(KesOptions, ValidateNamesTheField) {
  EXPECT_EQ(KesOptions{}.validate(), "");
  KesOptions o;
  o.g_to_deg = 0.2;
  EXPECT_TRUE(contains(o.validate(), "g_to_deg")) << o.validate();
  o = {};
  o.hb_at_per_m = std::nan("");
  EXPECT_TRUE(contains(o.validate(), "hb_at_per_m: must be finite")) << o.validate();
  Curve c;
  for (int i = 0; i < 4; ++i) c.add(i, i);
  EXPECT_THROW(shear_figures(c, o), InputError);
  c.y.pop_back();  // inconsistent curve
  EXPECT_THROW(tensile_figures(c), InputError);
}

}  // namespace
}  // namespace knitcal
