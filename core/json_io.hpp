#pragma once
// JSON files: reading with errors that name the file and line, atomic writing, and field access
// that says which field is missing or of the wrong type.
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include <nlohmann/json.hpp>

#include "core/error.hpp"

namespace btfkit {

// Parses a whole file; a syntax error becomes FileError "path:line: invalid JSON: ...".
nlohmann::json read_json_file(const std::filesystem::path& path);
// Reads a whole file and converts it to T (via its from_json); any error, syntax or content,
// becomes a FileError naming the file.
template <typename T>
T read_json_file_as(const std::filesystem::path& path) {
  const nlohmann::json j = read_json_file(path);
  try {
    return j.get<T>();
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

// j[key] converted to T; throws Error "<context>: missing field 'key'" or
// "<context>: field 'key': <type error>".
template <typename T>
T json_field(const nlohmann::json& j, const char* key, const std::string& context) {
  if (!j.is_object()) throw Error(context + ": expected an object");
  auto it = j.find(key);
  if (it == j.end()) throw Error(context + ": missing field '" + key + "'");
  try {
    return it->get<T>();
  } catch (const nlohmann::json::exception& e) {
    throw Error(context + ": field '" + key + "': " + e.what());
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

// A 3-vector field; throws Error if missing, not three numbers, or not finite.
Eigen::Vector3d json_vec3_field(const nlohmann::json& j, const char* key, const std::string& context);

}  // namespace btfkit
