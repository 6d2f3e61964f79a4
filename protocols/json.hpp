#pragma once
// Number text for messages, and JSON text helpers shared by the writers of `--json` output (protocols,
// KES figures, fits, studies): a quoted, escaped string and a number that
// is `null` when not finite (JSON has no NaN or infinity).
#include <charconv>
#include <cmath>
#include <cstdio>
#include <string>

namespace knitcal {

// Shortest text that reads back as exactly `x` ("0.25", "1e-07", "nan"),
// for messages and tables.
inline std::string format_number(double x) {
  if (std::isnan(x)) return "nan";
  if (std::isinf(x)) return x > 0 ? "inf" : "-inf";
  char buf[64];
  const auto res = std::to_chars(buf, buf + sizeof buf, x);
  return std::string(buf, res.ptr);
}

}  // namespace knitcal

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
