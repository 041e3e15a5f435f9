#pragma once
// Reading one object of the sim config (docs/sim.md): known keys are taken, a key left over is an
// error naming it with its full path ("camera.widht"), usually a typo.
#include <exception>
#include <set>
#include <string>

#include <nlohmann/json.hpp>

#include "core/error.hpp"
#include "core/json_io.hpp"

namespace btfkit::sim {

class ConfigFields {
 public:
  // `where`: the object's path in the config ("" for the top level, "camera", "lights.rings[2]").
  ConfigFields(const nlohmann::json& j, std::string where) : j_(j), where_(std::move(where)) {
    if (!j.is_object()) throw Error("sim config: " + (where_.empty() ? std::string("the config") : where_) + " must be an object");
  }
  // Reports the first unknown key, unless the object is being left by an exception already.
  ~ConfigFields() noexcept(false) {
    if (std::uncaught_exceptions()) return;
    for (auto it = j_.begin(); it != j_.end(); ++it)
      if (!used_.count(it.key())) throw Error("sim config: unknown field '" + prefix() + it.key() + "'");
  }
  ConfigFields(const ConfigFields&) = delete;
  ConfigFields& operator=(const ConfigFields&) = delete;

  // j[key] into `out` if present (else `out` keeps its value); a wrong type names the field.
  template <typename T>
  void get(const char* key, T& out) {
    used_.insert(key);
    auto it = j_.find(key);
    if (it == j_.end()) return;
    try {
      out = it->get<T>();
    } catch (const nlohmann::json::exception& e) {
      throw Error("sim config: field '" + prefix() + key + "': " + json_error_text(e));
    }
  }
  // The value at `key`, or null if absent; marks the key as known.
  const nlohmann::json* child(const char* key) {
    used_.insert(key);
    auto it = j_.find(key);
    return it == j_.end() ? nullptr : &*it;
  }
  // The full path of a field of this object, for messages: "calibration.photos".
  std::string path(const char* key) const { return prefix() + key; }
  std::string prefix() const { return where_.empty() ? "" : where_ + "."; }

 private:
  const nlohmann::json& j_;
  std::string where_;
  std::set<std::string> used_;
};

}  // namespace btfkit::sim
