#pragma once
// Knit patterns as a per-stitch knit/purl map (MODEL.md §2).
#include <string>

namespace knitcal {

enum class Stitch : int { Knit = 1, Purl = -1 };

enum class PatternKind { Stockinette, Garter, Rib, Seed };

struct Pattern {
  PatternKind kind = PatternKind::Garter;
  int rib_k = 1;  // k for a k×k rib

  // The stitch that pulls loop (course, wale) through loop (course − 1, wale).
  Stitch stitch(int course, int wale) const;
  // "stockinette", "garter", "seed", "rib1x1", "rib2x2", ... ("ribKxK").
  std::string name() const;
};

// Parses a pattern name; throws ConfigError(source, key, name, ...) when unknown.
Pattern parse_pattern(const std::string& name, const std::string& source = "pattern",
                      const std::string& key = "pattern");

}  // namespace knitcal
