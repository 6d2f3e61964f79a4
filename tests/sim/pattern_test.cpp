// Knit/purl maps of each pattern (MODEL.md §2) and pattern-name parsing.
#include "sim/pattern.hpp"

#include <gtest/gtest.h>

#include <string>

#include "sim/errors.hpp"

namespace knitcal {
namespace {

// The map on a grid, one line per course from course 0 up: K knit, P purl.
std::string map_of(const Pattern& p, int courses, int wales) {
  std::string out;
  for (int r = 0; r < courses; ++r) {
    for (int c = 0; c < wales; ++c) out += p.stitch(r, c) == Stitch::Knit ? 'K' : 'P';
    out += '\n';
  }
  return out;
}

TEST(Pattern, StockinetteIsAllKnit) {
  EXPECT_EQ(map_of(parse_pattern("stockinette"), 3, 5), "KKKKK\nKKKKK\nKKKKK\n");
}

TEST(Pattern, GarterAlternatesCourses) {
  EXPECT_EQ(map_of(parse_pattern("garter"), 4, 5), "KKKKK\nPPPPP\nKKKKK\nPPPPP\n");
}

TEST(Pattern, SeedIsACheckerboard) {
  EXPECT_EQ(map_of(parse_pattern("seed"), 3, 5), "KPKPK\nPKPKP\nKPKPK\n");
}

TEST(Pattern, RibsAlternateColumnsInGroupsOfK) {
  EXPECT_EQ(map_of(parse_pattern("rib1x1"), 2, 6), "KPKPKP\nKPKPKP\n");
  EXPECT_EQ(map_of(parse_pattern("rib"), 2, 6), "KPKPKP\nKPKPKP\n");
  EXPECT_EQ(map_of(parse_pattern("rib2x2"), 2, 9), "KKPPKKPPK\nKKPPKKPPK\n");
  EXPECT_EQ(map_of(parse_pattern("rib3x3"), 1, 8), "KKKPPPKK\n");
}

TEST(Pattern, MapsExtendToNegativeIndices) {
  const Pattern garter = parse_pattern("garter");
  EXPECT_EQ(garter.stitch(-1, 0), Stitch::Purl);
  EXPECT_EQ(garter.stitch(-2, 0), Stitch::Knit);
  const Pattern rib = parse_pattern("rib2x2");
  EXPECT_EQ(rib.stitch(0, -1), Stitch::Purl);
  EXPECT_EQ(rib.stitch(0, -2), Stitch::Purl);
  EXPECT_EQ(rib.stitch(0, -3), Stitch::Knit);
  EXPECT_EQ(parse_pattern("seed").stitch(-1, 0), Stitch::Purl);
}

TEST(Pattern, NamesRoundTrip) {
  for (const std::string name : {"stockinette", "garter", "seed", "rib1x1", "rib2x2", "rib12x12"}) {
    const Pattern p = parse_pattern(name);
    EXPECT_EQ(p.name(), name);
    EXPECT_EQ(parse_pattern(p.name()).kind, p.kind);
    EXPECT_EQ(parse_pattern(p.name()).rib_k, p.rib_k);
  }
  EXPECT_EQ(parse_pattern("rib").name(), "rib1x1");
  EXPECT_EQ(parse_pattern("rib12x12").rib_k, 12);
}

TEST(Pattern, UnknownNamesNameSourceKeyAndValue) {
  for (const std::string bad :
       {"", "cable", "Garter", "rib0x0", "rib2x3", "rib2", "ribxx", "rib-1x-1", "rib02x02",
        "rib2x2 ", "rib9999999x9999999"}) {
    try {
      parse_pattern(bad, "scene.toml", "swatch.pattern");
      ADD_FAILURE() << "accepted '" << bad << "'";
    } catch (const ConfigError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find("scene.toml"), std::string::npos) << what;
      EXPECT_NE(what.find("swatch.pattern"), std::string::npos) << what;
      EXPECT_EQ(e.value(), bad);
      if (bad != "rib2x3") {
        EXPECT_NE(what.find("stockinette, garter, seed"), std::string::npos) << what;
      }
    }
  }
}

// A value with control bytes (binary junk read as a name) is shown
// escaped, so that a NUL does not end the printed message.
TEST(ConfigErrorMessage, EscapesControlBytesInTheValue) {
  const ConfigError e("f.csv", "header", std::string("a\0b\x01", 4), "bad");
  EXPECT_STREQ(e.what(), "f.csv: key 'header': bad (got a\\x00b\\x01)");
  EXPECT_EQ(e.value(), std::string("a\0b\x01", 4));  // kept as given
  const ConfigError longer("f", "k", std::string(1000, 'x'), "bad");
  EXPECT_LT(std::string(longer.what()).size(), 450u);
  // The cut does not split a character: 'é' is two bytes, 300 of them
  // give 600 bytes, and the shown value ends in whole ones.
  std::string accents;
  for (int i = 0; i < 300; ++i) accents += "é";
  const ConfigError cut("f", "k", "x" + accents, "bad");
  const std::string w = cut.what();
  const std::string shown = w.substr(w.find("(got x") + 6);
  EXPECT_EQ(shown.substr(0, 4), "éé");
  EXPECT_EQ(shown.substr(shown.size() - 4), "…)") << shown;
  EXPECT_EQ((shown.size() - 4) % 2, 0u) << "a split 'é'";
}

}  // namespace
}  // namespace knitcal
