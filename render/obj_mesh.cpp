// Wavefront OBJ meshes (render/obj_mesh.hpp): a counting pass that checks the sizes before
// anything is allocated, then the parse, one statement per line.
#include "render/obj_mesh.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <system_error>

#include <Eigen/Geometry>

#include "core/error.hpp"
#include "core/memory.hpp"

namespace btfkit::render {
namespace {

// A triangle is degenerate when twice its area is at most this times its longest edge squared
// (the sine of its largest angle, near enough): in position and in texture space alike.
constexpr double kDegenerate = 1e-12;

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

std::string_view next_token(std::string_view& s) {
  std::size_t i = 0;
  while (i < s.size() && is_space(s[i])) ++i;
  std::size_t j = i;
  while (j < s.size() && !is_space(s[j])) ++j;
  const std::string_view token = s.substr(i, j - i);
  s.remove_prefix(j);
  return token;
}

// A token as it may be quoted in a message: at most 24 characters, unprintable ones as '?'.
std::string quoted(std::string_view s) {
  std::string out = "'";
  for (std::size_t i = 0; i < s.size() && i < 24; ++i) {
    const auto c = static_cast<unsigned char>(s[i]);
    out += (c >= 0x20 && c < 0x7f) ? char(c) : '?';
  }
  if (s.size() > 24) out += "...";
  out += "'";
  return out;
}

// Calls f(line, keyword, rest) for every line with a statement: comments cut, blank lines skipped.
template <class F>
void for_each_statement(std::string_view text, F&& f) {
  if (text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);  // a UTF-8 byte order mark
  long line = 0;
  std::size_t pos = 0;
  while (pos < text.size()) {
    std::size_t end = text.find('\n', pos);
    if (end == std::string_view::npos) end = text.size();
    std::string_view s = text.substr(pos, end - pos);
    pos = end + 1;
    ++line;
    if (const std::size_t hash = s.find('#'); hash != std::string_view::npos) s = s.substr(0, hash);
    std::string_view rest = s;
    const std::string_view keyword = next_token(rest);
    if (!keyword.empty()) f(line, keyword, rest);
  }
}

bool is_ignored(std::string_view k) {
  for (const char* name : {"o", "g", "s", "usemtl", "mtllib", "mg", "lod", "usemap", "maplib", "shadow_obj",
                           "trace_obj", "bevel", "c_interp", "d_interp", "l", "p"})
    if (k == name) return true;
  return false;
}

bool is_free_form(std::string_view k) {
  for (const char* name : {"vp", "cstype", "deg", "bmat", "step", "curv", "curv2", "surf", "parm", "trim", "hole",
                           "scrv", "sp", "end", "con"})
    if (k == name) return true;
  return false;
}

std::size_t count_tokens(std::string_view rest) {
  std::size_t n = 0;
  while (!next_token(rest).empty()) ++n;
  return n;
}

struct Counts {
  std::size_t positions = 0, uvs = 0, normals = 0, triangles = 0;
};

Counts count_elements(std::string_view text) {
  Counts c;
  for_each_statement(text, [&](long, std::string_view keyword, std::string_view rest) {
    if (keyword == "v") {
      ++c.positions;
    } else if (keyword == "vt") {
      ++c.uvs;
    } else if (keyword == "vn") {
      ++c.normals;
    } else if (keyword == "f") {
      const std::size_t corners = count_tokens(rest);
      if (corners >= 3) c.triangles += corners - 2;
    }
  });
  return c;
}

struct Kind {
  const char* one;
  const char* many;
};
constexpr Kind kPosition{"position", "positions"};
constexpr Kind kUv{"texture coordinate", "texture coordinates"};
constexpr Kind kNormal{"normal", "normals"};

double cross2(const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); }

class Parser {
 public:
  Parser(std::string_view text, const std::string& name) : text_(text), name_(name) {}

  Mesh run() {
    if (text_.size() > kMaxObjFileBytes)
      throw FileError(name_, "the mesh is " + std::to_string(text_.size() >> 20) + " MiB, more than the " +
                                 std::to_string(kMaxObjFileBytes >> 20) + " MiB an OBJ file may have");
    const Counts c = count_elements(text_);
    check_count(c.positions, "positions (v)");
    check_count(c.uvs, "texture coordinates (vt)");
    check_count(c.normals, "normals (vn)");
    check_count(c.triangles, "triangles (after splitting the faces)");
    check_fits_in_memory(double(c.positions) * sizeof(Eigen::Vector3d) + double(c.uvs) * sizeof(Eigen::Vector2d) +
                             double(c.normals) * sizeof(Eigen::Vector3d) +
                             double(c.triangles) * (sizeof(std::array<Mesh::Corner, 3>) + sizeof(int)),
                         "the mesh " + name_);
    mesh_.positions.reserve(c.positions);
    mesh_.uvs.reserve(c.uvs);
    mesh_.normals.reserve(c.normals);
    mesh_.triangles.reserve(c.triangles);
    mesh_.triangle_line.reserve(c.triangles);

    for_each_statement(text_, [&](long line, std::string_view keyword, std::string_view rest) {
      line_ = line;
      statement(keyword, rest);
    });
    if (mesh_.triangles.empty()) throw FileError(name_, "no faces (f): there is nothing to render");
    return std::move(mesh_);
  }

 private:
  [[noreturn]] void fail(const std::string& message) const { throw FileError(name_, message, line_); }

  void check_count(std::size_t n, const char* what) const {
    if (n > kMaxObjElements)
      throw FileError(name_, std::to_string(n) + " " + what + ", more than the " + std::to_string(kMaxObjElements) +
                                 " a mesh may have");
  }

  void statement(std::string_view keyword, std::string_view rest) {
    std::string_view trimmed = rest;
    while (!trimmed.empty() && is_space(trimmed.back())) trimmed.remove_suffix(1);
    if (!trimmed.empty() && trimmed.back() == '\\') fail("line continuations ('\\' at the end of a line) are not supported");
    if (keyword == "v") {
      vertex(rest);
    } else if (keyword == "vt") {
      texture_coordinate(rest);
    } else if (keyword == "vn") {
      normal(rest);
    } else if (keyword == "f") {
      face(rest);
    } else if (is_ignored(keyword)) {
      return;
    } else if (is_free_form(keyword)) {
      fail("free-form geometry (" + std::string(keyword) + ") is not supported: export the mesh as triangles");
    } else {
      fail("unknown statement " + quoted(keyword));
    }
  }

  double number(std::string_view token, const char* what) const {
    std::string_view digits = token;
    if (!digits.empty() && digits.front() == '+') digits.remove_prefix(1);
    double value = 0;
    const auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), value);
    if (ec == std::errc::result_out_of_range) fail("number " + quoted(token) + " out of range in " + what);
    if (ec != std::errc() || end != digits.data() + digits.size() || digits.empty())
      fail("malformed number " + quoted(token) + " in " + what);
    if (!std::isfinite(value)) fail("number " + quoted(token) + " in " + what + " is not finite");
    if (std::abs(value) > kMaxObjCoordinate) fail("number " + quoted(token) + " in " + what + " is beyond +-1e12");
    return value;
  }

  // Reads up to `max` numbers into out; returns how many there were.
  int numbers(std::string_view rest, double* out, int max, const char* what) const {
    int n = 0;
    for (std::string_view token = next_token(rest); !token.empty(); token = next_token(rest)) {
      if (n == max) fail(std::string("too many numbers in ") + what);
      out[n++] = number(token, what);
    }
    return n;
  }

  void vertex(std::string_view rest) {
    double v[7];
    if (numbers(rest, v, 7, "a vertex (v)") < 3) fail("a vertex (v) needs x, y and z");
    mesh_.positions.emplace_back(v[0], v[1], v[2]);
  }

  void texture_coordinate(std::string_view rest) {
    double v[3];
    if (numbers(rest, v, 3, "a texture coordinate (vt)") < 2)
      fail("a texture coordinate (vt) needs u and v: the renderer needs 2-D UVs");
    mesh_.uvs.emplace_back(v[0], v[1]);
  }

  void normal(std::string_view rest) {
    double v[3];
    if (numbers(rest, v, 3, "a normal (vn)") != 3) fail("a normal (vn) needs x, y and z");
    Eigen::Vector3d n(v[0], v[1], v[2]);
    const double scale = n.cwiseAbs().maxCoeff();  // first, so that tiny normals do not underflow
    if (scale == 0) fail("zero normal (vn 0 0 0): a normal needs a direction");
    mesh_.normals.push_back((n / scale).normalized());
  }

  // A 1-based or negative (relative) OBJ index into `count` elements read so far, as 0-based.
  int index(std::string_view token, std::size_t count, const Kind& kind) const {
    long long v = 0;
    const auto [end, ec] = std::from_chars(token.data(), token.data() + token.size(), v);
    if (ec != std::errc() || end != token.data() + token.size() || token.empty())
      fail(std::string("malformed ") + kind.one + " index " + quoted(token));
    const auto n = static_cast<long long>(count);  // count <= kMaxObjElements
    if (v == 0) fail(std::string(kind.one) + " index 0: OBJ indices start at 1 (negative ones count back from the last)");
    const long long i = v > 0 ? v - 1 : n + v;
    if (i < 0 || i >= n)
      fail(std::string(kind.one) + " index " + std::to_string(v) + " out of range (" + std::to_string(n) + " " +
           (n == 1 ? kind.one : kind.many) + " so far)");
    return static_cast<int>(i);
  }

  Mesh::Corner corner(std::string_view token) const {
    std::string_view parts[3];
    int n = 0;
    std::string_view rest = token;
    while (true) {
      const std::size_t slash = rest.find('/');
      if (n == 3) fail("malformed face corner " + quoted(token) + ": at most v/vt/vn");
      parts[n++] = rest.substr(0, slash);
      if (slash == std::string_view::npos) break;
      rest.remove_prefix(slash + 1);
    }
    if (parts[0].empty()) fail("malformed face corner " + quoted(token) + ": no position index");
    Mesh::Corner c{};
    c.position = index(parts[0], mesh_.positions.size(), kPosition);
    if (n < 2 || parts[1].empty()) fail("face without texture coordinates (vt): the renderer needs UVs");
    c.uv = index(parts[1], mesh_.uvs.size(), kUv);
    if (n < 3 || parts[2].empty()) fail("face without normals (vn): the renderer needs vertex normals");
    c.normal = index(parts[2], mesh_.normals.size(), kNormal);
    return c;
  }

  enum class Problem { none, position_area, uv_area, folds };

  struct FanCheck {
    Problem problem = Problem::none;
    std::size_t k = 0;  // the fan triangle with the problem
  };

  std::array<std::size_t, 3> fan_corners(std::size_t start, std::size_t k, std::size_t n) const {
    return {start, (start + k) % n, (start + k + 1) % n};
  }

  // The fan of triangles from corner `start`: every triangle of non-zero area in position and in
  // texture space, and (polygons) turning the same way as the polygon's area vector.
  FanCheck check_fan(const std::vector<Mesh::Corner>& c, std::size_t start, const Eigen::Vector3d& area) const {
    const std::size_t n = c.size();
    for (std::size_t k = 1; k + 1 < n; ++k) {
      const auto [i0, i1, i2] = fan_corners(start, k, n);
      const Eigen::Vector3d& p0 = mesh_.positions[std::size_t(c[i0].position)];
      const Eigen::Vector3d e1 = mesh_.positions[std::size_t(c[i1].position)] - p0;
      const Eigen::Vector3d e2 = mesh_.positions[std::size_t(c[i2].position)] - p0;
      const Eigen::Vector3d cross = e1.cross(e2);
      const double longest = std::max({e1.squaredNorm(), e2.squaredNorm(), (e2 - e1).squaredNorm()});
      if (cross.norm() <= kDegenerate * longest) return {Problem::position_area, k};
      const Eigen::Vector2d& t0 = mesh_.uvs[std::size_t(c[i0].uv)];
      const Eigen::Vector2d d1 = mesh_.uvs[std::size_t(c[i1].uv)] - t0;
      const Eigen::Vector2d d2 = mesh_.uvs[std::size_t(c[i2].uv)] - t0;
      const double longest_uv = std::max({d1.squaredNorm(), d2.squaredNorm(), (d2 - d1).squaredNorm()});
      if (std::abs(cross2(d1, d2)) <= kDegenerate * longest_uv) return {Problem::uv_area, k};
      if (n > 3 && !(cross.dot(area) > 0)) return {Problem::folds, k};
    }
    return {};
  }

  void face(std::string_view rest) {
    std::vector<Mesh::Corner>& c = corners_;  // reused from face to face
    c.clear();
    for (std::string_view token = next_token(rest); !token.empty(); token = next_token(rest))
      c.push_back(corner(token));
    const std::size_t n = c.size();
    if (n < 3) fail("face with " + std::to_string(n) + " corner" + (n == 1 ? "" : "s") + ": a face needs at least 3");

    // The polygon's area vector (twice its area along its normal), summed over the fan from
    // corner 0: the same for every fan.
    Eigen::Vector3d area = Eigen::Vector3d::Zero();
    const Eigen::Vector3d& p0 = mesh_.positions[std::size_t(c[0].position)];
    for (std::size_t k = 1; k + 1 < n; ++k)
      area += (mesh_.positions[std::size_t(c[k].position)] - p0).cross(mesh_.positions[std::size_t(c[k + 1].position)] - p0);

    std::size_t start = 0;
    const FanCheck first = check_fan(c, 0, area);
    if (first.problem != Problem::none) {
      if (n == 3 || check_fan(c, 1, area).problem != Problem::none) report(first, n);
      start = 1;
    }
    for (std::size_t k = 1; k + 1 < n; ++k) {
      const auto [i0, i1, i2] = fan_corners(start, k, n);
      mesh_.triangles.push_back({c[i0], c[i1], c[i2]});
      mesh_.triangle_line.push_back(static_cast<int>(line_));  // line_ <= the file's size <= 512 MiB
    }
  }

  [[noreturn]] void report(const FanCheck& check, std::size_t n) const {
    std::string which = "degenerate triangle";
    if (n > 3) {
      const auto [i0, i1, i2] = fan_corners(0, check.k, n);
      which += " (face corners " + std::to_string(i0 + 1) + ", " + std::to_string(i1 + 1) + ", " +
               std::to_string(i2 + 1) + ", and no other split avoids it)";
    }
    switch (check.problem) {
      case Problem::position_area:
        fail(which + ": its positions have zero area (repeated or collinear vertices)");
      case Problem::uv_area:
        fail(which + " in texture space: its texture coordinates (vt) have zero area, so it has no tangent frame");
      case Problem::folds:
      case Problem::none:
        break;
    }
    fail("polygon of " + std::to_string(n) +
         " corners that no fan of triangles covers (concave, not planar or self-intersecting): triangulate it when "
         "exporting");
  }

  std::string_view text_;
  std::string name_;
  long line_ = 0;
  Mesh mesh_;
  std::vector<Mesh::Corner> corners_;
};

}  // namespace

Mesh parse_obj(std::string_view text, const std::string& name) { return Parser(text, name).run(); }

Mesh load_obj(const std::filesystem::path& path) {
  std::error_code ec;
  const auto status = std::filesystem::status(path, ec);
  if (ec || !std::filesystem::exists(status)) throw FileError(path, "cannot read the mesh: no such file");
  if (!std::filesystem::is_regular_file(status)) throw FileError(path, "cannot read the mesh: not a regular file");
  const std::uintmax_t size = std::filesystem::file_size(path, ec);
  if (ec) throw FileError(path, "cannot read the mesh: " + ec.message());
  if (size > kMaxObjFileBytes)
    throw FileError(path, "the mesh is " + std::to_string(size >> 20) + " MiB, more than the " +
                              std::to_string(kMaxObjFileBytes >> 20) + " MiB an OBJ file may have");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw FileError(path, "cannot open the mesh");
  std::string text(static_cast<std::size_t>(size), '\0');
  in.read(text.data(), static_cast<std::streamsize>(size));
  if (static_cast<std::uintmax_t>(in.gcount()) != size) throw FileError(path, "cannot read the mesh: it ended early");
  return parse_obj(text, path.string());
}

}  // namespace btfkit::render
