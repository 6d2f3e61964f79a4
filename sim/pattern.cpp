// Knit patterns as a per-stitch knit/purl map (MODEL.md §2).
#include "sim/pattern.hpp"

#include <cctype>
#include <optional>
#include <string_view>

#include "sim/errors.hpp"

namespace knitcal {
namespace {

// Floor-based parity and division, so that the maps extend consistently to
// negative indices (a ghost row below the cast-on, say).
bool is_even(int n) { return n % 2 == 0; }
int floor_div(int a, int b) { return a >= 0 ? a / b : -((-a + b - 1) / b); }

// A positive decimal without sign or leading zero, small enough for an int.
std::optional<int> parse_count(std::string_view s) {
  if (s.empty() || s.size() > 6 || s[0] == '0') return std::nullopt;
  int n = 0;
  for (char c : s) {
    if (!std::isdigit(static_cast<unsigned char>(c))) return std::nullopt;
    n = 10 * n + (c - '0');
  }
  return n;
}

}  // namespace

Stitch Pattern::stitch(int course, int wale) const {
  switch (kind) {
    case PatternKind::Stockinette: return Stitch::Knit;
    case PatternKind::Garter: return is_even(course) ? Stitch::Knit : Stitch::Purl;
    case PatternKind::Rib:
      return is_even(floor_div(wale, rib_k > 0 ? rib_k : 1)) ? Stitch::Knit : Stitch::Purl;
    case PatternKind::Seed: return is_even(course + wale) ? Stitch::Knit : Stitch::Purl;
  }
  return Stitch::Knit;
}

std::string Pattern::name() const {
  switch (kind) {
    case PatternKind::Stockinette: return "stockinette";
    case PatternKind::Garter: return "garter";
    case PatternKind::Seed: return "seed";
    case PatternKind::Rib: return "rib" + std::to_string(rib_k) + "x" + std::to_string(rib_k);
  }
  return "unknown";
}

Pattern parse_pattern(const std::string& name, const std::string& source, const std::string& key) {
  if (name == "stockinette") return {PatternKind::Stockinette, 1};
  if (name == "garter") return {PatternKind::Garter, 1};
  if (name == "seed") return {PatternKind::Seed, 1};
  if (name == "rib") return {PatternKind::Rib, 1};
  const std::string_view s(name);
  if (s.substr(0, 3) == "rib") {
    const auto x = s.find('x', 3);
    if (x != std::string_view::npos) {
      const auto k1 = parse_count(s.substr(3, x - 3));
      const auto k2 = parse_count(s.substr(x + 1));
      if (k1 && k2 && *k1 == *k2) return {PatternKind::Rib, *k1};
      if (k1 && k2)
        throw ConfigError(source, key, name,
                          "only k×k ribs are supported (the same k on both sides, e.g. rib2x2)");
    }
  }
  throw ConfigError(source, key, name,
                    "unknown pattern; accepted: stockinette, garter, seed, rib (= rib1x1), "
                    "ribKxK for K ≥ 1 (rib1x1, rib2x2, ...)");
}

}  // namespace knitcal
