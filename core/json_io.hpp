#pragma once
// JSON files: reading with errors that name the file and line, atomic writing, and field access
// that says which field is missing or of the wrong type.
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <limits>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include <Eigen/Core>

#include <nlohmann/json.hpp>

#include "core/error.hpp"

namespace btfkit {

// The deepest nesting of arrays and objects any reader accepts; btfkit's own files use under 10.
constexpr int kMaxJsonDepth = 256;

// Parses text, refusing nesting deeper than kMaxJsonDepth with Error; syntax errors are
// nlohmann::json::parse_error.
nlohmann::json parse_json_limited(std::string_view text);

// nlohmann's message without its "[json.exception.type_error.302] " prefix, for people.
std::string json_error_text(const nlohmann::json::exception& e);

// Parses a whole file (at most kMaxJsonDepth deep); a syntax error becomes FileError "path:line: invalid JSON: ...".
nlohmann::json read_json_file(const std::filesystem::path& path);
// Reads a whole file and converts it to T (via its from_json); any error, syntax or content,
// becomes a FileError naming the file.
template <typename T>
T read_json_file_as(const std::filesystem::path& path) {
  const nlohmann::json j = read_json_file(path);
  try {
    return j.get<T>();
  } catch (const nlohmann::json::exception& e) {
    throw FileError(path, json_error_text(e));
  } catch (const std::exception& e) {
    throw FileError(path, e.what());
  }
}

// Throws Error "<context>: unknown field 'x'" for a key of object `j` not in `known` (usually a
// typo), or if `j` is not an object.
void check_known_fields(const nlohmann::json& j, const std::vector<std::string>& known, const std::string& context);

// Parses one line of text (a journal record); throws Error with the parser's message.
nlohmann::json parse_json_text(const std::string& text);
// Pretty-printed, written atomically (core/atomic_file.hpp).
void write_json_file(const std::filesystem::path& path, const nlohmann::json& j);

// JSON Lines (one record per line, every line ended by '\n'): calls record(line_no, json) for each
// line. A last line without its newline is reported as truncated; any error thrown by `record` (or
// a syntax error) becomes FileError "path:line: ...".
void for_each_jsonl_record(const std::filesystem::path& path,
                           const std::function<void(long line_no, const nlohmann::json&)>& record);

nlohmann::json json_vec3(const Eigen::Vector3d& v);
nlohmann::json json_mat3(const Eigen::Matrix3d& m);

// An integer of type T from a JSON number: a whole value within T's range (1e300, -1 for an
// unsigned type and 2.5 are refused; nlohmann would wrap, truncate or overflow them). Throws Error
// "must be a whole number from <min> to <max>, not <value>".
template <typename T>
T json_integer(const nlohmann::json& v) {
  using L = std::numeric_limits<T>;
  bool ok = false;
  if (v.is_number_unsigned()) {
    ok = v.get<std::uint64_t>() <= static_cast<std::uint64_t>(L::max());
  } else if (v.is_number_integer()) {
    const std::int64_t x = v.get<std::int64_t>();
    ok = L::is_signed ? x >= static_cast<std::int64_t>(L::min()) && (x < 0 || static_cast<std::uint64_t>(x) <= static_cast<std::uint64_t>(L::max()))
                      : x >= 0 && static_cast<std::uint64_t>(x) <= static_cast<std::uint64_t>(L::max());
  } else if (v.is_number_float()) {
    // T's range is [min, 2^digits): both ends are exact in double, max itself (2^63 - 1) is not.
    const double x = v.get<double>();
    ok = std::isfinite(x) && x == std::floor(x) && x >= static_cast<double>(L::min()) && x < std::ldexp(1.0, L::digits);
    if (ok) return static_cast<T>(x);
  } else {
    throw Error("must be a whole number, not " + v.dump().substr(0, 40));
  }
  if (!ok)
    throw Error("must be a whole number from " + std::to_string(L::min()) + " to " + std::to_string(L::max()) +
                ", not " + v.dump().substr(0, 40));
  return v.get<T>();
}

// j[key] converted to T (an integer type through json_integer); throws Error "<context>: missing field 'key'" or
// "<context>: field 'key': <type error>".
template <typename T>
T json_field(const nlohmann::json& j, const char* key, const std::string& context) {
  if (!j.is_object()) throw Error(context + ": expected an object");
  auto it = j.find(key);
  if (it == j.end()) throw Error(context + ": missing field '" + key + "'");
  try {
    if constexpr (std::is_integral_v<T> && !std::is_same_v<T, bool>) {
      return json_integer<T>(*it);
    } else {
      return it->get<T>();
    }
  } catch (const nlohmann::json::exception& e) {
    throw Error(context + ": field '" + key + "': " + json_error_text(e));
  } catch (const Error& e) {
    throw Error(context + ": field '" + key + "': " + e.what());
  }
}

// As json_field, but `fallback` when the key is absent.
template <typename T>
T json_field_or(const nlohmann::json& j, const char* key, const T& fallback,
                const std::string& context) {
  if (!j.is_object() || !j.contains(key)) return fallback;
  return json_field<T>(j, key, context);
}

// A whole number 0 .. max, strictly: 2.5, -1, true and "3" are refused (nlohmann would convert
// them), so an index or a count cannot wrap. Throws Error "<context>: field 'key' must be a whole
// number from 0 to max".
std::uint64_t json_whole_number(const nlohmann::json& value, std::uint64_t max, const std::string& what);
std::uint64_t json_whole_field(const nlohmann::json& j, const char* key, std::uint64_t max, const std::string& context);

// A 3-vector field; throws Error if missing, not three numbers, or not finite.
Eigen::Vector3d json_vec3_field(const nlohmann::json& j, const char* key, const std::string& context);

}  // namespace btfkit
