#pragma once
// JSON text helpers shared by the writers of `--json` output (protocols,
// KES figures, fits, studies): a quoted, escaped string and a number that
// is `null` when not finite (JSON has no NaN or infinity).
#include <cmath>
#include <cstdio>
#include <string>

namespace knitcal::json {

inline std::string string(const std::string& s) {
  std::string out = "\"";
  for (char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    if (ch == '"') out += "\\\"";
    else if (ch == '\\') out += "\\\\";
    else if (ch == '\n') out += "\\n";
    else if (ch == '\t') out += "\\t";
    else if (c < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\u%04x", c);
      out += buf;
    } else {
      out += ch;  // UTF-8 passes through
    }
  }
  return out + "\"";
}

// `digits` significant digits (%g).
inline std::string number(double x, int digits = 10) {
  if (!std::isfinite(x)) return "null";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*g", digits, x);
  return buf;
}

}  // namespace knitcal::json
