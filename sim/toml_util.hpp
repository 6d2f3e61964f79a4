#pragma once
// Private helpers of the TOML readers (material, swatch, loop shape): exact
// number formatting, message rendering of values, and typed reads that throw
// ConfigError naming the file, the full key ("material.youngs_modulus_Pa")
// and the offending value. Not part of the public interface.
#include <toml++/toml.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <optional>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include "sim/errors.hpp"
#include "sim/types.hpp"

namespace knitcal::toml_util {

// Shortest text that reads back as exactly `x` (std::to_chars round-trip
// guarantee), always a TOML float: "3.0", "0.00075", "1e+07", "nan", "inf".
inline std::string format_double(double x) {
  if (std::isnan(x)) return "nan";
  if (std::isinf(x)) return x > 0 ? "inf" : "-inf";
  char buf[64];
  auto res = std::to_chars(buf, buf + sizeof buf, x);
  std::string s(buf, res.ptr);
  if (s.find_first_of(".e") == std::string::npos) s += ".0";
  return s;
}

inline std::string format_vec3(const Vec3& v) {
  return "[" + format_double(v.x()) + ", " + format_double(v.y()) + ", " + format_double(v.z()) +
         "]";
}

// A TOML basic string literal, quoted and escaped.
inline std::string toml_string(std::string_view s) {
  std::string out = "\"";
  for (char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    switch (ch) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\b': out += "\\b"; break;
      case '\t': out += "\\t"; break;
      case '\n': out += "\\n"; break;
      case '\f': out += "\\f"; break;
      case '\r': out += "\\r"; break;
      default:
        if (c < 0x20 || c == 0x7f) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04X", static_cast<unsigned>(c));
          out += buf;
        } else {
          out += ch;
        }
    }
  }
  return out + "\"";
}

// A node as TOML-like text, for the "(got ...)" part of a message.
inline std::string render(const toml::node& node) {
  switch (node.type()) {
    case toml::node_type::string: return toml_string(node.as_string()->get());
    case toml::node_type::integer: return std::to_string(node.as_integer()->get());
    case toml::node_type::floating_point: return format_double(node.as_floating_point()->get());
    case toml::node_type::boolean: return node.as_boolean()->get() ? "true" : "false";
    case toml::node_type::array: {
      std::string out = "[";
      const auto& arr = *node.as_array();
      for (std::size_t i = 0; i < arr.size(); ++i) out += (i ? ", " : "") + render(arr[i]);
      return out + "]";
    }
    case toml::node_type::table: {
      std::string out = "{";
      bool first = true;
      for (auto&& [k, v] : *node.as_table()) {
        out += (first ? " " : ", ") + std::string(k.str()) + " = " + render(v);
        first = false;
      }
      return out + (first ? "}" : " }");
    }
    default: {
      std::ostringstream os;
      node.visit([&](auto&& n) { os << n; });
      return os.str();
    }
  }
}

inline std::string type_name(const toml::node& node) {
  switch (node.type()) {
    case toml::node_type::string: return "a string";
    case toml::node_type::integer: return "an integer";
    case toml::node_type::floating_point: return "a float";
    case toml::node_type::boolean: return "a boolean";
    case toml::node_type::array: return "an array";
    case toml::node_type::table: return "a table";
    case toml::node_type::date: return "a date";
    case toml::node_type::time: return "a time";
    case toml::node_type::date_time: return "a date-time";
    default: return "an unknown type";
  }
}

// The first invalid field of a struct, before it is formatted by validate()
// or mapped onto a file key by a reader.
struct FieldIssue {
  std::string field, problem, value;
};

inline std::string describe(const std::optional<FieldIssue>& issue) {
  if (!issue) return {};
  return issue->field + ": " + issue->problem +
         (issue->value.empty() ? std::string() : " (got " + issue->value + ")");
}

inline std::size_t edit_distance(std::string_view a, std::string_view b) {
  std::vector<std::size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const char ca = static_cast<char>(std::tolower(static_cast<unsigned char>(a[i - 1])));
      const char cb = static_cast<char>(std::tolower(static_cast<unsigned char>(b[j - 1])));
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (ca == cb ? 0 : 1)});
    }
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

// The known key nearest to `key`, if it is close enough to be a likely typo
// (or `key` is a prefix of it, as with a forgotten unit suffix).
inline std::optional<std::string> nearest_key(std::string_view key,
                                              const std::vector<std::string_view>& known) {
  std::optional<std::string> best;
  std::size_t best_d = std::numeric_limits<std::size_t>::max();
  for (auto k : known) {
    std::size_t d = edit_distance(key, k);
    if (key.size() >= 4 && k.substr(0, key.size()) == key) d = std::min<std::size_t>(d, 1);
    if (d < best_d) best_d = d, best = std::string(k);
  }
  const std::size_t limit = std::max<std::size_t>(2, key.size() / 3);
  if (best && best_d <= limit) return best;
  return std::nullopt;
}

inline std::string join(const std::vector<std::string_view>& names, std::string_view sep = ", ") {
  std::string out;
  for (std::size_t i = 0; i < names.size(); ++i) out += (i ? std::string(sep) : "") + std::string(names[i]);
  return out;
}

// Whole text of a file; a missing or unreadable file is a ConfigError on
// `key` (the table the file was meant to provide) naming the path.
inline std::string read_text_file(const std::string& path, const std::string& key) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::exists(path, ec)) throw ConfigError(path, key, path, "file not found");
  if (fs::is_directory(path, ec)) throw ConfigError(path, key, path, "is a directory, not a file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError(path, key, path, "cannot open file for reading");
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw ConfigError(path, key, path, "error while reading file");
  return ss.str();
}

// Parses TOML text; a syntax error becomes a ConfigError whose source is
// "<source>:<line>:<column>" (toml++'s position) and whose value is the
// offending line.
inline toml::table parse_document(const std::string& text, const std::string& source,
                                  const std::string& key) {
  auto syntax_error = [&](std::string_view description, const toml::source_region& where) {
    std::string line_text;
    {
      std::istringstream lines(text);
      std::string line;
      for (toml::source_index i = 1; std::getline(lines, line); ++i) {
        if (i == where.begin.line) {
          line_text = line;
          break;
        }
      }
      auto b = line_text.find_first_not_of(" \t\r");
      auto e = line_text.find_last_not_of(" \t\r");
      line_text = b == std::string::npos ? std::string() : line_text.substr(b, e - b + 1);
      if (line_text.size() > 120) line_text = line_text.substr(0, 117) + "...";
    }
    return ConfigError(source + ":" + std::to_string(where.begin.line) + ":" +
                           std::to_string(where.begin.column),
                       key, line_text, "TOML syntax error: " + std::string(description));
  };
#if TOML_EXCEPTIONS
  try {
    return toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    throw syntax_error(e.description(), e.source());
  }
#else
  toml::parse_result result = toml::parse(text, source);
  if (!result) throw syntax_error(result.error().description(), result.error().source());
  return std::move(result).table();
#endif
}

// The table `name` at the top level of `doc` (other top-level keys are left
// to whoever reads them: a scene file may hold several tables).
inline const toml::table& top_table(const toml::table& doc, const std::string& source,
                                    const std::string& name) {
  const toml::node* node = doc.get(name);
  if (!node) throw ConfigError(source, name, "", "missing [" + name + "] table");
  if (!node->is_table())
    throw ConfigError(source, name, render(*node), "must be a table, not " + type_name(*node));
  return *node->as_table();
}

// Typed, checked reads from one table. Keys in messages are `prefix.key`
// (just `key` when prefix is empty).
class TableReader {
 public:
  TableReader(const toml::table& table, std::string source, std::string prefix)
      : table_(table), source_(std::move(source)), prefix_(std::move(prefix)) {}

  const std::string& source() const { return source_; }
  std::string full_key(std::string_view key) const {
    return prefix_.empty() ? std::string(key) : prefix_ + "." + std::string(key);
  }

  [[noreturn]] void fail(std::string_view key, std::string value, std::string problem) const {
    throw ConfigError(source_, full_key(key), std::move(value), std::move(problem));
  }
  [[noreturn]] void missing(std::string_view key) const { fail(key, "", "required key is missing"); }

  // Every key must be one of `known` (STYLE.md: unknown keys are an error).
  void reject_unknown(const std::vector<std::string_view>& known) const {
    for (auto&& [k, v] : table_) {
      const std::string_view name = k.str();
      if (std::find(known.begin(), known.end(), name) != known.end()) continue;
      std::string problem = "unknown key";
      if (auto near = nearest_key(name, known))
        problem += "; did you mean '" + full_key(*near) + "'?";
      else
        problem += "; known keys: " + join(known);
      fail(name, render(v), problem);
    }
  }

  const toml::node* node(std::string_view key) const { return table_.get(key); }
  bool has(std::string_view key) const { return node(key) != nullptr; }

  // A finite number (integer or float) at `node`, reported as `key`.
  double number_at(const toml::node& n, std::string_view key) const {
    double x;
    if (auto i = n.as_integer())
      x = static_cast<double>(i->get());
    else if (auto f = n.as_floating_point())
      x = f->get();
    else
      fail(key, render(n), "must be a number, not " + type_name(n));
    if (!std::isfinite(x)) fail(key, render(n), "must be finite");
    return x;
  }

  std::optional<double> number(std::string_view key) const {
    const toml::node* n = node(key);
    if (!n) return std::nullopt;
    return number_at(*n, key);
  }

  std::optional<std::int64_t> integer(std::string_view key) const {
    const toml::node* n = node(key);
    if (!n) return std::nullopt;
    if (auto i = n->as_integer()) return i->get();
    fail(key, render(*n), "must be an integer, not " + type_name(*n));
  }

  std::optional<std::string> string(std::string_view key) const {
    const toml::node* n = node(key);
    if (!n) return std::nullopt;
    if (auto s = n->as_string()) return s->get();
    fail(key, render(*n), "must be a string, not " + type_name(*n));
  }

  Vec3 vec3_at(const toml::node& n, std::string_view key) const {
    const toml::array* arr = n.as_array();
    if (!arr || arr->size() != 3) {
      fail(key, render(n),
           arr ? "must be an array of 3 numbers, not of " + std::to_string(arr->size())
               : "must be an array of 3 numbers, not " + type_name(n));
    }
    Vec3 v;
    for (int i = 0; i < 3; ++i)
      v[i] = number_at((*arr)[static_cast<std::size_t>(i)],
                       std::string(key) + "[" + std::to_string(i) + "]");
    return v;
  }

  std::optional<Vec3> vec3(std::string_view key) const {
    const toml::node* n = node(key);
    if (!n) return std::nullopt;
    return vec3_at(*n, key);
  }

  std::optional<std::array<Vec3, 4>> vec3x4(std::string_view key) const {
    const toml::node* n = node(key);
    if (!n) return std::nullopt;
    const toml::array* arr = n->as_array();
    if (!arr || arr->size() != 4) {
      fail(key, render(*n),
           arr ? "must be an array of 4 arrays of 3 numbers, not of " + std::to_string(arr->size()) +
                     " entries"
               : "must be an array of 4 arrays of 3 numbers, not " + type_name(*n));
    }
    std::array<Vec3, 4> out;
    for (std::size_t i = 0; i < 4; ++i)
      out[i] = vec3_at((*arr)[i], std::string(key) + "[" + std::to_string(i) + "]");
    return out;
  }

 private:
  const toml::table& table_;
  std::string source_;
  std::string prefix_;
};

}  // namespace knitcal::toml_util
