#pragma once
// Errors that name what was wrong: the file, the key or column, the value and
// what was expected. Commands catch these, print the message and exit non-zero.
#include <stdexcept>
#include <string>

namespace knitcal {

class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// `value` as a message can show it: control bytes (a NUL would end the
// printed message) as \xNN, and at most 400 bytes of it.
inline std::string printable(const std::string& value) {
  static const char* hex = "0123456789abcdef";
  std::string out;
  for (size_t i = 0; i < value.size(); ++i) {
    if (out.size() >= 400) {
      // Cut at a character boundary: drop a UTF-8 sequence left incomplete.
      size_t lead = out.size() - 1;
      while (lead > 0 && (static_cast<unsigned char>(out[lead]) & 0xC0) == 0x80) --lead;
      const auto b = static_cast<unsigned char>(out[lead]);
      const size_t need = b >= 0xF0 ? 4 : b >= 0xE0 ? 3 : b >= 0xC0 ? 2 : 1;
      if (out.size() - lead < need) out.resize(lead);
      return out + "…";
    }
    const auto c = static_cast<unsigned char>(value[i]);
    if (c < 0x20 || c == 0x7f) {
      out += "\\x";
      out += hex[c >> 4];
      out += hex[c & 15];
    } else {
      out += static_cast<char>(c);
    }
  }
  return out;
}

// A bad value in a configuration file or command-line option.
// what() reads: "<source>: key '<key>': <problem> (got <value>)".
class ConfigError : public InputError {
 public:
  ConfigError(std::string source, std::string key, std::string value, std::string problem)
      : InputError(source + ": key '" + key + "': " + problem +
                   (value.empty() ? std::string() : " (got " + printable(value) + ")")),
        source_(std::move(source)), key_(std::move(key)), value_(std::move(value)), problem_(std::move(problem)) {}
  const std::string& source() const { return source_; }
  const std::string& key() const { return key_; }
  const std::string& value() const { return value_; }
  const std::string& problem() const { return problem_; }

 private:
  std::string source_, key_, value_, problem_;
};

// A numerical failure (NaN, a failed solve) that must be reported, not hidden.
class NumericalError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace knitcal
