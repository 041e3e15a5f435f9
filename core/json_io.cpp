#include "core/json_io.hpp"

#include <algorithm>

#include "core/atomic_file.hpp"

namespace btfkit {

// nlohmann's parser keeps its own stack, but copying or comparing a value recurses once per
// level: a file nested a million deep would overflow the stack later. Refuse it while parsing.
nlohmann::json parse_json_limited(std::string_view text) {
  const nlohmann::json::parser_callback_t limit = [](int depth, nlohmann::json::parse_event_t, nlohmann::json&) {
    if (depth > kMaxJsonDepth)
      throw Error("JSON nested deeper than " + std::to_string(kMaxJsonDepth) + " levels");
    return true;
  };
  try {
    return nlohmann::json::parse(text, limit);
  } catch (const nlohmann::json::parse_error&) {
    throw;  // the readers add the line
  } catch (const nlohmann::json::exception& e) {
    // A number beyond a double (1e400): nlohmann's out_of_range, which no reader expected (found
    // by fuzzing, docs/fuzzing.md).
    throw Error(std::string("invalid JSON: ") + json_error_text(e));
  }
}

nlohmann::json read_json_file(const std::filesystem::path& path) {
  std::string text = read_file(path);
  try {
    return parse_json_limited(text);
  } catch (const Error& e) {
    throw FileError(path, e.what());
  } catch (const nlohmann::json::parse_error& e) {
    size_t upto = std::min(e.byte, text.size());
    long line = 1 + long(std::count(text.begin(), text.begin() + long(upto), '\n'));
    throw FileError(path, std::string("invalid JSON: ") + json_error_text(e), line);
  }
}

nlohmann::json parse_json_text(const std::string& text) {
  try {
    return parse_json_limited(text);
  } catch (const nlohmann::json::parse_error& e) {
    throw Error(std::string("invalid JSON: ") + json_error_text(e));
  }
}

void for_each_jsonl_record(const std::filesystem::path& path,
                           const std::function<void(long, const nlohmann::json&)>& record) {
  const std::string text = read_file(path);
  long line_no = 0;
  size_t pos = 0;
  while (pos < text.size()) {
    ++line_no;
    size_t end = text.find('\n', pos);
    if (end == std::string::npos)
      throw FileError(path, "truncated record (no end of line; was the writer interrupted?)",
                      line_no);
    try {
      record(line_no, parse_json_text(text.substr(pos, end - pos)));
    } catch (const FileError&) {
      throw;
    } catch (const std::exception& e) {
      throw FileError(path, e.what(), line_no);
    }
    pos = end + 1;
  }
}

void check_known_fields(const nlohmann::json& j, const std::vector<std::string>& known, const std::string& context) {
  if (!j.is_object()) throw Error(context + ": must be a JSON object");
  for (auto it = j.begin(); it != j.end(); ++it)
    if (std::find(known.begin(), known.end(), it.key()) == known.end())
      throw Error(context + ": unknown field '" + it.key() + "'");
}

nlohmann::json json_vec3(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

nlohmann::json json_mat3(const Eigen::Matrix3d& m) {
  return {{m(0, 0), m(0, 1), m(0, 2)}, {m(1, 0), m(1, 1), m(1, 2)}, {m(2, 0), m(2, 1), m(2, 2)}};
}

std::string json_error_text(const nlohmann::json::exception& e) {
  const std::string text = e.what();
  const size_t end = text.starts_with("[json.exception.") ? text.find("] ") : std::string::npos;
  return end == std::string::npos ? text : text.substr(end + 2);
}

std::uint64_t json_whole_number(const nlohmann::json& value, std::uint64_t max, const std::string& what) {
  if (!value.is_number_unsigned() || value.get<std::uint64_t>() > max)
    throw Error(what + " must be a whole number from 0 to " + std::to_string(max) + ", not " +
                value.dump().substr(0, 40));
  return value.get<std::uint64_t>();
}

std::uint64_t json_whole_field(const nlohmann::json& j, const char* key, std::uint64_t max, const std::string& ctx) {
  if (!j.is_object()) throw Error(ctx + ": expected an object");
  auto it = j.find(key);
  if (it == j.end()) throw Error(ctx + ": missing field '" + key + "'");
  return json_whole_number(*it, max, ctx + ": field '" + key + "'");
}

Eigen::Vector3d json_vec3_field(const nlohmann::json& j, const char* key, const std::string& ctx) {
  auto a = json_field<std::array<double, 3>>(j, key, ctx);
  Eigen::Vector3d v(a[0], a[1], a[2]);
  if (!v.allFinite()) throw Error(ctx + ": field '" + key + "' is not finite");
  return v;
}

void write_json_file(const std::filesystem::path& path, const nlohmann::json& j) {
  write_file_atomically(path, j.dump(2) + "\n");
}

}  // namespace btfkit
