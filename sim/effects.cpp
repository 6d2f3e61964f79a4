#include "sim/effects.hpp"

#include <map>
#include <sstream>

#include "sim/errors.hpp"

namespace knitcal {

Effects Effects::none() {
  Effects e;
  for (const auto& n : names()) e.set(n, false);
  return e;
}

const std::vector<std::string>& Effects::names() {
  static const std::vector<std::string> n = {"stretch", "bending", "jamming", "wrapping", "sliding",
                                             "friction", "gravity", "inertia", "damping"};
  return n;
}

namespace {
bool* field(Effects& e, const std::string& name) {
  if (name == "stretch") return &e.stretch;
  if (name == "bending") return &e.bending;
  if (name == "jamming") return &e.jamming;
  if (name == "wrapping") return &e.wrapping;
  if (name == "sliding") return &e.sliding;
  if (name == "friction") return &e.friction;
  if (name == "gravity") return &e.gravity;
  if (name == "inertia") return &e.inertia;
  if (name == "damping") return &e.damping;
  return nullptr;
}
}  // namespace

bool Effects::get(const std::string& name) const {
  bool* f = field(const_cast<Effects&>(*this), name);
  if (!f) throw ConfigError("effects", "effects", name, "unknown effect");
  return *f;
}

void Effects::set(const std::string& name, bool on) {
  bool* f = field(*this, name);
  if (!f) throw ConfigError("effects", "effects", name, "unknown effect");
  *f = on;
  if (name == "sliding" && !on) friction = false;
  if (name == "friction" && on) sliding = true;
  if (name == "inertia" && !on) damping = false;
  if (name == "damping" && on) inertia = true;
}

std::string Effects::to_string() const {
  std::string out;
  for (const auto& n : names())
    if (get(n)) out += (out.empty() ? "" : ",") + n;
  return out;
}

void Effects::apply(const std::string& spec, const std::string& source, const std::string& key) {
  std::vector<std::string> items;
  std::stringstream ss(spec);
  for (std::string item; std::getline(ss, item, ',');) {
    const auto b = item.find_first_not_of(" \t");
    const auto e = item.find_last_not_of(" \t");
    if (b == std::string::npos) continue;
    items.push_back(item.substr(b, e - b + 1));
  }
  if (items.empty()) throw ConfigError(source, key, spec, "empty effect list");
  bool absolute = false;
  for (const auto& it : items)
    if (it[0] != '+' && it[0] != '-') absolute = true;
  if (absolute) {
    for (const auto& it : items)
      if (it[0] == '+' || it[0] == '-')
        throw ConfigError(source, key, spec,
                          "mix of a plain list and +/- changes; use one or the other");
    *this = none();
  }
  std::string known;
  for (const auto& n : names()) known += (known.empty() ? "" : ", ") + n;
  std::map<std::string, bool> given;  // each named effect's sign, to refuse "+x,-x"
  for (const auto& it : items) {
    const bool on = it[0] != '-';
    const std::string name = (it[0] == '+' || it[0] == '-') ? it.substr(1) : it;
    if (const auto g = given.find(name); g != given.end() && g->second != on)
      throw ConfigError(source, key, spec, "'" + name + "' is both switched on and off; give it once");
    given[name] = on;
    if (name == "all" || name == "none") {
      const bool value = (name == "all") == on;
      for (const auto& n : names()) set(n, value);
      continue;
    }
    if (!field(*this, name))
      throw ConfigError(source, key, name, "unknown effect; known: " + known + ", all, none");
    set(name, on);
  }
}

}  // namespace knitcal
