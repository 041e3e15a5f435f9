#include "core/json_io.hpp"

#include <algorithm>

#include "core/atomic_file.hpp"

namespace btfkit {

nlohmann::json read_json_file(const std::filesystem::path& path) {
  std::string text = read_file(path);
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    size_t upto = std::min(e.byte, text.size());
    long line = 1 + long(std::count(text.begin(), text.begin() + long(upto), '\n'));
    throw FileError(path, std::string("invalid JSON: ") + e.what(), line);
  }
}

nlohmann::json parse_json_text(const std::string& text) {
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    throw Error(std::string("invalid JSON: ") + e.what());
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
