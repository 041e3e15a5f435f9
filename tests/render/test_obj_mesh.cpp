// Wavefront OBJ meshes (render/obj_mesh.hpp) and their tangent frames (render/mesh_frame.hpp):
// known small meshes, every refusal with its file, line and cause, and the frame against closed
// forms.
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <random>
#include <string>

#include <Eigen/Geometry>
#include <catch2/catch.hpp>

#include "core/error.hpp"
#include "render/mesh_frame.hpp"
#include "render/obj_mesh.hpp"
#include "support/temp_dir.hpp"

using namespace btfkit;
using namespace btfkit::render;
using Catch::Matchers::Contains;
using Catch::Matchers::StartsWith;
namespace fs = std::filesystem;

namespace {

const fs::path kMeshes = fs::path(BTFKIT_SOURCE_DIR) / "examples" / "meshes";

// The message of the FileError parsing `text` as MESH.obj throws ("" and a failure when none).
std::string error_of(const std::string& text) {
  try {
    parse_obj(text, "MESH.obj");
  } catch (const FileError& e) {
    CHECK(e.file() == fs::path("MESH.obj"));
    return e.what();
  }
  FAIL_CHECK("no error for:\n" << text);
  return "";
}

// Three vertices with texture coordinates and a normal (lines 1 to 7), then `more`: a face at line 8.
// (A reference to one string: GCC 12 warns, falsely, on appending to a returned literal.)
const std::string& triangle_prefix() {
  static const std::string prefix = "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nvn 0 0 1\n";
  return prefix;
}

void check_vector(const Eigen::Vector3d& got, const Eigen::Vector3d& want, double tol = 1e-12) {
  INFO("got " << got.transpose() << ", want " << want.transpose());
  CHECK((got - want).norm() <= tol);
}

}  // namespace

TEST_CASE("obj: the example square has 4 positions, 4 uvs, 1 normal and 2 triangles on lines 13 and 14",
          "[render][obj]") {
  const Mesh m = load_obj(kMeshes / "square.obj");
  REQUIRE(m.positions.size() == 4);
  REQUIRE(m.uvs.size() == 4);
  REQUIRE(m.normals.size() == 1);
  REQUIRE(m.triangles.size() == 2);
  REQUIRE(m.triangle_line == std::vector<int>{13, 14});
  const int want[2][3] = {{0, 1, 2}, {0, 2, 3}};
  for (int t = 0; t < 2; ++t)
    for (int k = 0; k < 3; ++k) {
      const Mesh::Corner& c = m.triangles[std::size_t(t)][std::size_t(k)];
      CHECK(c.position == want[t][k]);
      CHECK(c.uv == want[t][k]);
      CHECK(c.normal == 0);
      // uv = (x + 1/2, y + 1/2), z = 0
      const Eigen::Vector3d& p = m.positions[std::size_t(c.position)];
      CHECK(p.z() == 0);
      CHECK(m.uvs[std::size_t(c.uv)].x() == p.x() + 0.5);
      CHECK(m.uvs[std::size_t(c.uv)].y() == p.y() + 0.5);
    }
  CHECK(m.normals[0] == Eigen::Vector3d::UnitZ());
}

TEST_CASE("obj: the example torus has 1536 quads split in 3072 triangles with unit normals", "[render][obj]") {
  const fs::path path = kMeshes / "torus.obj";
  CHECK(fs::file_size(path) < 300 * 1024);
  const Mesh m = load_obj(path);
  CHECK(m.positions.size() == 64 * 24);
  CHECK(m.normals.size() == 64 * 24);
  CHECK(m.uvs.size() == 65 * 25);
  REQUIRE(m.triangles.size() == 3072);
  REQUIRE(m.triangle_line.size() == 3072);
  for (const auto& n : m.normals) CHECK(std::abs(n.norm() - 1) < 1e-12);
  // The two triangles of a quad come from one line, quads on consecutive lines.
  for (std::size_t t = 0; t + 1 < m.triangles.size(); t += 2) {
    CHECK(m.triangle_line[t] == m.triangle_line[t + 1]);
    if (t >= 2) CHECK(m.triangle_line[t] == m.triangle_line[t - 2] + 1);
  }
  // Every triangle: the outward normal (from the torus's centre circle) agrees with its winding,
  // and no triangle's mapping is mirrored.
  for (std::size_t t = 0; t < m.triangles.size(); ++t) {
    const TriangleTangents tt = triangle_tangents(m, int(t));
    const Eigen::Vector3d p = interpolate_position(m, int(t), 1.0 / 3, 1.0 / 3);
    const Eigen::Vector3d ring = 0.35 * Eigen::Vector3d(p.x(), p.y(), 0).normalized();
    const Eigen::Vector3d outward = (p - ring).normalized();
    const auto& tri = m.triangles[t];
    const Eigen::Vector3d winding = (m.positions[std::size_t(tri[1].position)] - m.positions[std::size_t(tri[0].position)])
                                        .cross(m.positions[std::size_t(tri[2].position)] -
                                               m.positions[std::size_t(tri[0].position)]);
    CHECK(winding.dot(outward) > 0);
    CHECK_FALSE(tt.mirrored);
  }
}

TEST_CASE("obj: make_torus.py writes the example torus byte for byte", "[render][obj]") {
  test::TempDir dir("obj");
  const std::string command = "python3 '" + (kMeshes / "make_torus.py").string() + "' '" + (dir / "t.obj").string() + "'";
  REQUIRE(std::system(command.c_str()) == 0);
  CHECK(test::slurp(dir / "t.obj") == test::slurp(kMeshes / "torus.obj"));
}

TEST_CASE("obj: comments, groups, smoothing, materials, blank lines, tabs and CRLF are ignored", "[render][obj]") {
  const std::string text =
      "\xEF\xBB\xBF# exported by something\r\n"
      "mtllib square.mtl\r\n"
      "o thing\r\n"
      "\r\n"
      "v 0 0 0   # a comment after data\r\n"
      "v\t1 0 0\r\n"
      "v 0 1 0 1\r\n"            // with w
      "v 1 1 0 0.5 0.25 0.125\r\n"  // with a colour
      "vt 0 0\r\n"
      "vt 1 0 0\r\n"  // with w
      "vt 0 1\r\n"
      "vn 0 0 1\r\n"
      "g group\r\n"
      "usemtl stuff\r\n"
      "s off\r\n"
      "l 1 2\r\n"
      "f 1/1/1 2/2/1 3/3/1\r\n"
      "   \t \r\n"
      "f 2/2/1 +4/2/1 3/3/1";
  // OBJ indices take no '+' (numbers may): the last face is refused, the rest parses.
  CHECK_THAT(error_of(text), StartsWith("MESH.obj:19: ") && Contains("malformed position index '+4'"));
  const Mesh m = parse_obj(text.substr(0, text.rfind("f 2/2/1")), "MESH.obj");
  CHECK(m.positions.size() == 4);
  CHECK(m.uvs.size() == 3);
  CHECK(m.triangles.size() == 1);
  CHECK(m.triangle_line == std::vector<int>{17});
  CHECK(m.positions[1] == Eigen::Vector3d(1, 0, 0));
  CHECK(m.positions[3] == Eigen::Vector3d(1, 1, 0));
}

TEST_CASE("obj: negative indices count back from the last element read so far", "[render][obj]") {
  const Mesh m = parse_obj(
      "v 5 5 5\nvt 0.5 0.5\nvn 1 0 0\n"  // not used
      "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nvn 0 0 1\n"
      "f -3/-3/-1 -2/-2/-1 -1/-1/-1\n"
      "v 0 0 1\nvt 0 0.5\n"
      "f -4/-4/2 -3/-3/2 -1/-1/2\n",
      "MESH.obj");
  REQUIRE(m.triangles.size() == 2);
  CHECK(m.triangles[0][0].position == 1);
  CHECK(m.triangles[0][1].position == 2);
  CHECK(m.triangles[0][2].position == 3);
  CHECK(m.triangles[0][2].uv == 3);
  CHECK(m.triangles[0][0].normal == 1);
  CHECK(m.triangles[1][0].position == 1);
  CHECK(m.triangles[1][2].position == 4);
  CHECK(m.triangles[1][2].uv == 4);
  CHECK(m.triangles[1][2].normal == 1);
}

TEST_CASE("obj: normals are normalised on load, tiny ones too", "[render][obj]") {
  const Mesh m = parse_obj(triangle_prefix() + "vn 0 0 5\nvn 3 -4 0\nvn 1e-200 0 0\nf 1/1/2 2/2/3 3/3/4\n", "MESH.obj");
  REQUIRE(m.normals.size() == 4);
  check_vector(m.normals[1], {0, 0, 1});
  check_vector(m.normals[2], {0.6, -0.8, 0});
  check_vector(m.normals[3], {1, 0, 0});
}

TEST_CASE("obj: a quad splits along its 1-3 diagonal, a concave one along 2-4", "[render][obj]") {
  const std::string uvs = "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvn 0 0 1\n";
  const Mesh square = parse_obj("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n" + uvs + "f 1/1/1 2/2/1 3/3/1 4/4/1\n", "MESH.obj");
  REQUIRE(square.triangles.size() == 2);
  CHECK(square.triangles[0][0].position == 0);
  CHECK(square.triangles[0][1].position == 1);
  CHECK(square.triangles[0][2].position == 2);
  CHECK(square.triangles[1][0].position == 0);
  CHECK(square.triangles[1][1].position == 2);
  CHECK(square.triangles[1][2].position == 3);
  CHECK(square.triangle_line == std::vector<int>{10, 10});

  // A dart, counter-clockwise, its reflex corner at corner 2: only the 2-4 diagonal lies inside.
  const Mesh dart = parse_obj("v 0 0 0\nv 1 0.8 0\nv 2 0 0\nv 1 2 0\n" + uvs + "f 1/1/1 2/2/1 3/3/1 4/4/1\n", "MESH.obj");
  REQUIRE(dart.triangles.size() == 2);
  const int want[2][3] = {{1, 2, 3}, {1, 3, 0}};
  for (int t = 0; t < 2; ++t)
    for (int k = 0; k < 3; ++k) CHECK(dart.triangles[std::size_t(t)][std::size_t(k)].position == want[t][k]);

  // A triangle written as a quad with three collinear corners: the 2-4 split avoids the zero-area one.
  const Mesh flat = parse_obj("v 0 0 0\nv 1 0 0\nv 2 0 0\nv 1 1 0\n" + uvs + "f 1/1/1 2/2/1 3/3/1 4/4/1\n", "MESH.obj");
  REQUIRE(flat.triangles.size() == 2);
  CHECK(flat.triangles[0][0].position == 1);
}

TEST_CASE("obj: polygons are fanned from their first corner, or their second, when convex enough", "[render][obj]") {
  std::string text;
  for (int k = 0; k < 5; ++k) {
    const double a = 2 * M_PI * k / 5;
    text += "v " + std::to_string(std::cos(a)) + " " + std::to_string(std::sin(a)) + " 0\n";
    text += "vt " + std::to_string(0.5 + 0.5 * std::cos(a)) + " " + std::to_string(0.5 + 0.5 * std::sin(a)) + "\n";
  }
  text += "vn 0 0 1\nf 1/1/1 2/2/1 3/3/1 4/4/1 5/5/1\n";
  const Mesh pentagon = parse_obj(text, "MESH.obj");
  REQUIRE(pentagon.triangles.size() == 3);
  for (int t = 0; t < 3; ++t) {
    CHECK(pentagon.triangles[std::size_t(t)][0].position == 0);
    CHECK(pentagon.triangles[std::size_t(t)][1].position == t + 1);
    CHECK(pentagon.triangles[std::size_t(t)][2].position == t + 2);
  }

  // An L whose first corner sees all of it: fanned from there.
  const std::string l_shape_uvs = "vt 0 0\nvt 1 0\nvt 1 0.5\nvt 0.5 0.5\nvt 0.5 1\nvt 0 1\nvn 0 0 1\n";
  const Mesh l_shape =
      parse_obj("v 0 0 0\nv 2 0 0\nv 2 1 0\nv 1 1 0\nv 1 2 0\nv 0 2 0\n" + l_shape_uvs + "f 1/1/1 2/2/1 3/3/1 4/4/1 5/5/1 6/6/1\n",
                "MESH.obj");
  REQUIRE(l_shape.triangles.size() == 4);
  for (const auto& tri : l_shape.triangles) CHECK(tri[0].position == 0);

  // The same L from a corner that does not see all of it, nor does the next: refused.
  CHECK_THAT(error_of("v 2 0 0\nv 2 1 0\nv 1 1 0\nv 1 2 0\nv 0 2 0\nv 0 0 0\n" + l_shape_uvs +
                      "f 1/1/1 2/2/1 3/3/1 4/4/1 5/5/1 6/6/1\n"),
             StartsWith("MESH.obj:14: ") && Contains("polygon of 6 corners") && Contains("concave") &&
                 Contains("triangulate it when exporting"));
}

TEST_CASE("obj: a face without vt or vn is refused with its line", "[render][obj]") {
  for (const char* face : {"f 1 2 3", "f 1//1 2//1 3//1", "f 1/1/1 2//1 3/3/1"})
    CHECK_THAT(error_of(triangle_prefix() + face + "\n"),
               StartsWith("MESH.obj:8: ") && Contains("face without texture coordinates (vt): the renderer needs UVs"));
  for (const char* face : {"f 1/1 2/2 3/3", "f 1/1/ 2/2/ 3/3/", "f 1/1/1 2/2/1 3/3"})
    CHECK_THAT(error_of(triangle_prefix() + face + "\n"),
               StartsWith("MESH.obj:8: ") && Contains("face without normals (vn)"));
}

TEST_CASE("obj: indices out of range, zero or malformed are refused with what they point past", "[render][obj]") {
  const std::string seven_normals = "vn 0 0 1\nvn 0 0 1\nvn 0 0 1\nvn 0 0 1\nvn 0 0 1\nvn 0 0 1\n";  // 7 with the prefix's
  CHECK_THAT(error_of(triangle_prefix() + seven_normals + "f 1/1/1 2/2/9 3/3/1\n"),
             StartsWith("MESH.obj:14: ") && Contains("normal index 9 out of range (7 normals so far)"));
  CHECK_THAT(error_of(triangle_prefix() + "f 1/1/1 2/2/1 4/3/1\n"),
             StartsWith("MESH.obj:8: ") && Contains("position index 4 out of range (3 positions so far)"));
  CHECK_THAT(error_of(triangle_prefix() + "f -4/1/1 2/2/1 3/3/1\n"),
             StartsWith("MESH.obj:8: ") && Contains("position index -4 out of range (3 positions so far)"));
  CHECK_THAT(error_of(triangle_prefix() + "f 1/1/1 2/5/1 3/3/1\n"),
             StartsWith("MESH.obj:8: ") && Contains("texture coordinate index 5 out of range (3 texture coordinates so far)"));
  // Indices count only what was read before the face.
  CHECK_THAT(error_of(triangle_prefix() + "f 1/1/1 2/2/1 4/3/1\nv 1 1 0\n"),
             StartsWith("MESH.obj:8: ") && Contains("position index 4 out of range (3 positions so far)"));
  CHECK_THAT(error_of(triangle_prefix() + "f 0/1/1 2/2/1 3/3/1\n"),
             StartsWith("MESH.obj:8: ") && Contains("position index 0: OBJ indices start at 1"));
  CHECK_THAT(error_of(triangle_prefix() + "f 1/1/0 2/2/1 3/3/1\n"),
             StartsWith("MESH.obj:8: ") && Contains("normal index 0"));
  CHECK_THAT(error_of(triangle_prefix() + "f 1/x/1 2/2/1 3/3/1\n"),
             StartsWith("MESH.obj:8: ") && Contains("malformed texture coordinate index 'x'"));
  CHECK_THAT(error_of(triangle_prefix() + "f 1/1/1 2/2/1 3/3/1.5\n"),
             StartsWith("MESH.obj:8: ") && Contains("malformed normal index '1.5'"));
  CHECK_THAT(error_of(triangle_prefix() + "f 1/1/1 2/2/1 99999999999999999999/3/1\n"),
             StartsWith("MESH.obj:8: ") && Contains("malformed position index"));
  CHECK_THAT(error_of(triangle_prefix() + "f 1/1/1/1 2/2/1 3/3/1\n"),
             StartsWith("MESH.obj:8: ") && Contains("malformed face corner '1/1/1/1'"));
  CHECK_THAT(error_of(triangle_prefix() + "f /1/1 2/2/1 3/3/1\n"),
             StartsWith("MESH.obj:8: ") && Contains("no position index"));
  CHECK_THAT(error_of(triangle_prefix() + "f 1/1/1 2/2/1\n"),
             StartsWith("MESH.obj:8: ") && Contains("face with 2 corners: a face needs at least 3"));
}

TEST_CASE("obj: malformed, non-finite and huge numbers are refused with their line", "[render][obj]") {
  struct Case {
    const char* line;
    const char* cause;
  };
  for (const Case& c : {Case{"v 1 2 abc", "malformed number 'abc' in a vertex (v)"},
                        Case{"v 1 2 1.5.3", "malformed number '1.5.3' in a vertex (v)"},
                        Case{"v 1 2 3,5", "malformed number '3,5'"},
                        Case{"v 1 2", "a vertex (v) needs x, y and z"},
                        Case{"v 1 2 3 4 5 6 7 8", "too many numbers in a vertex (v)"},
                        Case{"v nan 0 0", "number 'nan' in a vertex (v) is not finite"},
                        Case{"v 0 -inf 0", "number '-inf' in a vertex (v) is not finite"},
                        Case{"v 0 0 1e400", "number '1e400' out of range in a vertex (v)"},
                        Case{"v 0 0 2e12", "number '2e12' in a vertex (v) is beyond +-1e12"},
                        Case{"vt 0.5", "a texture coordinate (vt) needs u and v"},
                        Case{"vt 0.5 NaN", "is not finite"},
                        Case{"vt 0.5 0.5 0 0", "too many numbers in a texture coordinate (vt)"},
                        Case{"vn 0 1", "a normal (vn) needs x, y and z"},
                        Case{"vn 0 1 0 0", "too many numbers in a normal (vn)"},
                        Case{"vn 0 0x1 0", "malformed number '0x1' in a normal (vn)"},
                        Case{"vn 0 0 0", "zero normal"},
                        Case{"vn 0 -0 0.0", "zero normal"}}) {
    INFO(c.line);
    CHECK_THAT(error_of(triangle_prefix() + c.line + "\nf 1/1/1 2/2/1 3/3/1\n"),
               StartsWith("MESH.obj:8: ") && Contains(c.cause));
  }
}

TEST_CASE("obj: triangles of zero area in position or in texture space are refused with their line", "[render][obj]") {
  // Collinear positions.
  CHECK_THAT(error_of("v 0 0 0\nv 1 0 0\nv 2 0 0\nvt 0 0\nvt 1 0\nvt 0 1\nvn 0 0 1\nf 1/1/1 2/2/1 3/3/1\n"),
             StartsWith("MESH.obj:8: ") && Contains("degenerate triangle: its positions have zero area"));
  // A repeated position.
  CHECK_THAT(error_of(triangle_prefix() + "f 1/1/1 1/2/1 3/3/1\n"),
             StartsWith("MESH.obj:8: ") && Contains("degenerate triangle: its positions have zero area"));
  // Nearly collinear within rounding: still degenerate.
  CHECK_THAT(error_of("v 0 0 0\nv 1 1e-14 0\nv 2 0 0\nvt 0 0\nvt 1 0\nvt 0 1\nvn 0 0 1\nf 1/1/1 2/2/1 3/3/1\n"),
             StartsWith("MESH.obj:8: ") && Contains("positions have zero area"));
  // Collinear texture coordinates: no tangent frame.
  CHECK_THAT(error_of("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 0.5 0.5\nvt 1 1\nvn 0 0 1\nf 1/1/1 2/2/1 3/3/1\n"),
             StartsWith("MESH.obj:8: ") &&
                 Contains("degenerate triangle in texture space: its texture coordinates (vt) have zero area") &&
                 Contains("tangent frame"));
  CHECK_THAT(error_of(triangle_prefix() + "f 1/1/1 2/1/1 3/3/1\n"),
             StartsWith("MESH.obj:8: ") && Contains("texture coordinates (vt) have zero area"));
  // A quad whose every split has a zero-area triangle: the corners are named.
  CHECK_THAT(error_of("v 0 0 0\nv 1 0 0\nv 2 0 0\nv 3 0 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvn 0 0 1\n"
                      "f 1/1/1 2/2/1 3/3/1 4/4/1\n"),
             StartsWith("MESH.obj:10: ") && Contains("degenerate triangle (face corners 1, 2, 3") &&
                 Contains("positions have zero area"));
  // A large but thin triangle is fine.
  CHECK(parse_obj("v 0 0 0\nv 1000 0 0\nv 0 1e-6 0\nvt 0 0\nvt 1 0\nvt 0 1\nvn 0 0 1\nf 1/1/1 2/2/1 3/3/1\n", "MESH.obj")
            .triangles.size() == 1);
}

TEST_CASE("obj: a file without faces, unknown statements, free-form geometry and continuations are refused",
          "[render][obj]") {
  const std::string no_faces = error_of(triangle_prefix());
  CHECK_THAT(no_faces, StartsWith("MESH.obj: ") && Contains("no faces (f)"));
  CHECK_THAT(error_of(""), StartsWith("MESH.obj: ") && Contains("no faces (f)"));
  CHECK_THAT(error_of("# only a comment\n\n"), Contains("no faces (f)"));
  CHECK_THAT(error_of(triangle_prefix() + "vx 1 2 3\nf 1/1/1 2/2/1 3/3/1\n"),
             StartsWith("MESH.obj:8: ") && Contains("unknown statement 'vx'"));
  CHECK_THAT(error_of(triangle_prefix() + "curv 0 1 1 2\n"),
             StartsWith("MESH.obj:8: ") && Contains("free-form geometry (curv) is not supported"));
  CHECK_THAT(error_of(triangle_prefix() + "f 1/1/1 2/2/1 \\\n 3/3/1\n"),
             StartsWith("MESH.obj:8: ") && Contains("line continuations"));
  // Binary junk: named, unprintable bytes shown as '?'.
  CHECK_THAT(error_of(std::string("v 0 0 0\n\x7f\x45LF\x02\x01\x01", 15)),
             StartsWith("MESH.obj:2: ") && Contains("unknown statement '?ELF?"));
  CHECK_THAT(error_of(std::string("v 0 0 0\n\0\0\0\0", 12)), StartsWith("MESH.obj:2: ") && Contains("statement '" + std::string(4, '?') + "'"));
}

TEST_CASE("obj: load_obj names the file, refuses missing ones, directories and files over 512 MiB", "[render][obj]") {
  test::TempDir dir("obj");
  {
    std::ofstream(dir / "bad.obj") << "# a comment\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nvn 0 0 1\n"
                                      "f 1/1/1 2/2/1 3/3/1\nf 1/1/1 2/2/1 3/3/9\n";
  }
  const std::string bad = (dir / "bad.obj").string();
  CHECK_THROWS_WITH(load_obj(dir / "bad.obj"),
                    StartsWith(bad + ":10: ") && Contains("normal index 9 out of range (1 normal so far)"));
  CHECK_THROWS_AS(load_obj(dir / "missing.obj"), FileError);
  CHECK_THROWS_WITH(load_obj(dir / "missing.obj"), Contains("missing.obj") && Contains("no such file"));
  CHECK_THROWS_WITH(load_obj(dir.path), Contains("not a regular file"));
  // A sparse file just over the limit: refused from its size, before anything is read.
  const fs::path big = dir / "big.obj";
  { std::ofstream(big) << "v 0 0 0\n"; }
  fs::resize_file(big, kMaxObjFileBytes + 1);
  CHECK_THROWS_WITH(load_obj(big), StartsWith(big.string() + ": ") && Contains("more than the 512 MiB"));
}

TEST_CASE("obj: more elements than a mesh may have are refused before they are allocated", "[render][obj]") {
  std::string text;
  text.reserve(2 * (kMaxObjElements + 1));
  for (std::size_t i = 0; i <= kMaxObjElements; ++i) text += "v\n";
  CHECK_THAT(error_of(text), StartsWith("MESH.obj: ") && Contains("16777217 positions (v), more than the 16777216"));
  text = "f";
  text.reserve(2 * kMaxObjElements + 8);
  for (std::size_t i = 0; i < kMaxObjElements + 3; ++i) text += " 1";
  CHECK_THAT(error_of(text), StartsWith("MESH.obj: ") && Contains("16777217 triangles"));
}

TEST_CASE("obj: random damage to a valid file parses or throws a FileError naming a line, nothing else",
          "[render][obj]") {
  const std::string good = test::slurp(kMeshes / "square.obj") + "f 1/1/1 2/2/1 3/3/1 4/4/1\n";
  const std::string alphabet = "0123456789-+./eE vtnf#\n\r\t\\x";
  std::mt19937 rng(15);
  int parsed = 0, refused = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    std::string text = good;
    const int edits = 1 + int(rng() % 6);
    for (int e = 0; e < edits; ++e) {
      const std::size_t at = rng() % text.size();
      switch (rng() % 3) {
        case 0: text[at] = alphabet[rng() % alphabet.size()]; break;
        case 1: text.erase(at, 1 + rng() % 4); break;
        default: text.insert(at, 1, static_cast<char>(rng() % 256)); break;
      }
      if (text.empty()) text.push_back('x');
    }
    try {
      const Mesh m = parse_obj(text, "MESH.obj");
      ++parsed;
      REQUIRE(m.triangles.size() == m.triangle_line.size());
      for (const auto& tri : m.triangles)
        for (const auto& c : tri) {
          REQUIRE(std::size_t(c.position) < m.positions.size());
          REQUIRE(std::size_t(c.uv) < m.uvs.size());
          REQUIRE(std::size_t(c.normal) < m.normals.size());
        }
      for (const auto& n : m.normals) REQUIRE(std::abs(n.norm() - 1) < 1e-12);
      for (std::size_t t = 0; t < m.triangles.size(); ++t) triangle_tangents(m, int(t));  // none degenerate
    } catch (const FileError& e) {
      ++refused;
      REQUIRE_THAT(std::string(e.what()), StartsWith("MESH.obj:"));
    }
  }
  CHECK(parsed > 100);
  CHECK(refused > 100);
}

TEST_CASE("mesh frame: a triangle in a plane with a scaled UV mapping has the plane's axes as its frame",
          "[render][obj][frame]") {
  // u = 2x, v = y / 2 on z = 0: dP/du = (1/2, 0, 0), dP/dv = (0, 2, 0).
  const Mesh m = parse_obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 2 0\nvt 0 0.5\nvn 0 0 1\nf 1/1/1 2/2/1 3/3/1\n", "MESH.obj");
  const TriangleTangents t = triangle_tangents(m, 0);
  check_vector(t.dpdu, {0.5, 0, 0});
  check_vector(t.dpdv, {0, 2, 0});
  check_vector(t.geometric_normal, {0, 0, 1});
  CHECK_FALSE(t.mirrored);
  for (const auto& [b1, b2] : {std::pair{0.2, 0.3}, std::pair{0.0, 0.0}, std::pair{1.0, 0.0}, std::pair{0.0, 1.0}}) {
    const TangentFrame f = shading_frame(m, 0, b1, b2);
    check_vector(f.tangent, {1, 0, 0});
    check_vector(f.bitangent, {0, 1, 0});
    check_vector(f.normal, {0, 0, 1});
  }
  const Eigen::Vector2d uv = interpolate_uv(m, 0, 0.25, 0.5);
  CHECK(uv.x() == Approx(0.5));
  CHECK(uv.y() == Approx(0.25));
  check_vector(interpolate_position(m, 0, 0.25, 0.5), {0.25, 0.5, 0});
}

TEST_CASE("mesh frame: a rotated UV mapping on a tilted plane gives the rotated axes, right-handed",
          "[render][obj][frame]") {
  // In the plane's own coordinates (x, y): u = cos a x + sin a y, v = -sin a x + cos a y, so
  // dP/du = (cos a, sin a), dP/dv = (-sin a, cos a); then the plane is turned by Q into space.
  const double a = 0.7;
  const Eigen::Matrix3d q = (Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 2, 3).normalized()) *
                             Eigen::AngleAxisd(-1.1, Eigen::Vector3d::UnitX()))
                                .toRotationMatrix();
  std::string text;
  const Eigen::Vector2d xy[3] = {{0.1, -0.2}, {1.3, 0.1}, {0.4, 0.9}};
  for (const auto& p : xy) {
    const Eigen::Vector3d w = q * Eigen::Vector3d(p.x(), p.y(), 0) + Eigen::Vector3d(3, -1, 2);
    text += "v " + std::to_string(w.x()) + " " + std::to_string(w.y()) + " " + std::to_string(w.z()) + "\n";
  }
  // std::to_string rounds to 6 decimals: the positions written are what the frame sees.
  const Mesh written = parse_obj(text + "vt 0 0\nvt 1 0\nvt 0 1\nvn 0 0 1\nf 1/1/1 2/2/1 3/3/1\n", "MESH.obj");
  std::string uvs;
  for (int k = 0; k < 3; ++k) {
    const Eigen::Vector3d local = q.transpose() * (written.positions[std::size_t(k)] - Eigen::Vector3d(3, -1, 2));
    char line[128];
    std::snprintf(line, sizeof line, "vt %.17g %.17g\n", std::cos(a) * local.x() + std::sin(a) * local.y(),
                  -std::sin(a) * local.x() + std::cos(a) * local.y());
    uvs += line;
  }
  const Eigen::Vector3d n = q.col(2);
  char normal[128];
  std::snprintf(normal, sizeof normal, "vn %.17g %.17g %.17g\n", n.x(), n.y(), n.z());
  const Mesh m = parse_obj(text + uvs + normal + "f 1/1/1 2/2/1 3/3/1\n", "MESH.obj");
  const TangentFrame f = shading_frame(m, 0, 0.3, 0.3);
  // The local plane is not exactly z = 0 after rounding: allow 1e-5.
  check_vector(f.tangent, q * Eigen::Vector3d(std::cos(a), std::sin(a), 0), 1e-5);
  check_vector(f.bitangent, q * Eigen::Vector3d(-std::sin(a), std::cos(a), 0), 1e-5);
  check_vector(f.normal, n, 1e-12);
  CHECK(std::abs(f.tangent.dot(f.normal)) < 1e-12);
  CHECK(std::abs(f.tangent.dot(f.bitangent)) < 1e-12);
  check_vector(f.tangent.cross(f.bitangent), f.normal, 1e-12);
  CHECK_FALSE(triangle_tangents(m, 0).mirrored);
}

TEST_CASE("mesh frame: mirrored UVs flip the bitangent so it still points along +v", "[render][obj][frame]") {
  const std::string positions = "v 0 0 0\nv 1 0 0\nv 0 1 0\n";
  const std::string face = "f 1/1/1 2/2/1 3/3/1\n";
  struct Case {
    const char* uvs;
    const char* normal;
    bool mirrored;
    Eigen::Vector3d tangent, bitangent, normal_want;
  };
  const Case cases[] = {
      // v = -y: mirrored, the bitangent along -y (+v), tangent x bitangent = -normal
      {"vt 0 0\nvt 1 0\nvt 0 -1\n", "vn 0 0 1\n", true, {1, 0, 0}, {0, -1, 0}, {0, 0, 1}},
      // u = -x: mirrored, the tangent along -x (+u), the bitangent along +y (+v)
      {"vt 0 0\nvt -1 0\nvt 0 1\n", "vn 0 0 1\n", true, {-1, 0, 0}, {0, 1, 0}, {0, 0, 1}},
      // u = y, v = x: swapped axes are a mirror too
      {"vt 0 0\nvt 0 1\nvt 1 0\n", "vn 0 0 1\n", true, {0, 1, 0}, {1, 0, 0}, {0, 0, 1}},
      // u = x, v = y seen from below (normals -z): mirrored from that side
      {"vt 0 0\nvt 1 0\nvt 0 1\n", "vn 0 0 -1\n", true, {1, 0, 0}, {0, 1, 0}, {0, 0, -1}},
      // u = -x, v = y seen from below: not mirrored
      {"vt 0 0\nvt -1 0\nvt 0 1\n", "vn 0 0 -1\n", false, {-1, 0, 0}, {0, 1, 0}, {0, 0, -1}},
  };
  for (const Case& c : cases) {
    INFO(c.uvs << c.normal);
    const Mesh m = parse_obj(positions + c.uvs + c.normal + face, "MESH.obj");
    CHECK(triangle_tangents(m, 0).mirrored == c.mirrored);
    const TangentFrame f = shading_frame(m, 0, 0.2, 0.1);
    check_vector(f.tangent, c.tangent);
    check_vector(f.bitangent, c.bitangent);
    check_vector(f.normal, c.normal_want);
    check_vector(f.tangent.cross(f.bitangent), c.mirrored ? Eigen::Vector3d(-f.normal) : f.normal);
  }
  // The winding does not matter: the same mapping, corners in the other order.
  const Mesh reversed = parse_obj(positions + "vt 0 0\nvt 1 0\nvt 0 1\nvn 0 0 1\nf 1/1/1 3/3/1 2/2/1\n", "MESH.obj");
  CHECK_FALSE(triangle_tangents(reversed, 0).mirrored);
  check_vector(triangle_tangents(reversed, 0).geometric_normal, {0, 0, 1});  // turned to the normals' side
  check_vector(shading_frame(reversed, 0, 0.3, 0.3).bitangent, {0, 1, 0});
}

TEST_CASE("mesh frame: the tangent is dP/du made orthogonal to a tilted shading normal", "[render][obj][frame]") {
  const double a = 0.3;
  const std::string base = "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\n";
  {
    // Normal tilted towards +y: dP/du is already orthogonal to it.
    const Mesh m = parse_obj(base + "vn 0 " + std::to_string(std::sin(a)) + " " + std::to_string(std::cos(a)) +
                                 "\nf 1/1/1 2/2/1 3/3/1\n",
                             "MESH.obj");
    const TangentFrame f = shading_frame(m, 0, 0.3, 0.3);
    const Eigen::Vector3d n = m.normals[0];
    check_vector(f.normal, n);
    check_vector(f.tangent, {1, 0, 0});
    check_vector(f.bitangent, {0, n.z(), -n.y()});
  }
  {
    // Normal tilted towards +x: the tangent turns with it, (cos a, 0, -sin a); the bitangent stays +y.
    const Mesh m = parse_obj(base + "vn " + std::to_string(std::sin(a)) + " 0 " + std::to_string(std::cos(a)) +
                                 "\nf 1/1/1 2/2/1 3/3/1\n",
                             "MESH.obj");
    const TangentFrame f = shading_frame(m, 0, 0.3, 0.3);
    const Eigen::Vector3d n = m.normals[0];
    check_vector(f.tangent, {n.z(), 0, -n.x()});
    check_vector(f.bitangent, {0, 1, 0});
  }
  {
    // A normal along dP/du itself: the tangent from dP/dv instead, still an orthonormal frame with b along +v.
    const Mesh m = parse_obj(base + "vn 1 0 0\nf 1/1/1 2/2/1 3/3/1\n", "MESH.obj");
    const TangentFrame f = shading_frame(m, 0, 0.3, 0.3);
    check_vector(f.normal, {1, 0, 0});
    check_vector(f.bitangent, {0, 1, 0});
    check_vector(f.tangent.cross(f.bitangent), f.normal);
  }
}

TEST_CASE("mesh frame: vertex normals are interpolated and normalised, cancelling ones give the geometric normal",
          "[render][obj][frame]") {
  const std::string base = "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\n";
  const Mesh m = parse_obj(base + "vn 0 0 1\nvn 1 0 1\nvn 0 1 1\nf 1/1/1 2/2/2 3/3/3\n", "MESH.obj");
  const double b1 = 0.2, b2 = 0.5;
  const Eigen::Vector3d want =
      ((1 - b1 - b2) * Eigen::Vector3d(0, 0, 1) + b1 * Eigen::Vector3d(1, 0, 1).normalized() +
       b2 * Eigen::Vector3d(0, 1, 1).normalized())
          .normalized();
  const TangentFrame f = shading_frame(m, 0, b1, b2);
  check_vector(f.normal, want);
  CHECK(std::abs(f.tangent.dot(f.normal)) < 1e-12);
  CHECK(std::abs(f.tangent.norm() - 1) < 1e-12);
  check_vector(f.tangent.cross(f.bitangent), f.normal);
  CHECK(f.tangent.x() > 0.9);

  // Opposite normals at the corners of an edge, evaluated at its middle: the geometric normal,
  // on the side of the normals' sum (here +z from the third corner).
  const Mesh c = parse_obj(base + "vn 1 0 0\nvn -1 0 0\nvn 0 0 1\nf 1/1/1 2/2/2 3/3/3\n", "MESH.obj");
  check_vector(shading_frame(c, 0, 0.5, 0).normal, {0, 0, 1});
}

TEST_CASE("mesh frame: every frame on the torus is orthonormal, right-handed, near the analytic normal",
          "[render][obj][frame]") {
  const Mesh m = load_obj(kMeshes / "torus.obj");
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> uniform(0, 1);
  for (std::size_t t = 0; t < m.triangles.size(); ++t) {
    double b1 = uniform(rng), b2 = uniform(rng);
    if (b1 + b2 > 1) b1 = 1 - b1, b2 = 1 - b2;
    const TriangleTangents tt = triangle_tangents(m, int(t));
    const TangentFrame f = shading_frame(m, int(t), tt, b1, b2);
    const Eigen::Vector3d p = interpolate_position(m, int(t), b1, b2);
    const Eigen::Vector3d analytic = (p - 0.35 * Eigen::Vector3d(p.x(), p.y(), 0).normalized()).normalized();
    Eigen::Matrix3d frame;
    frame << f.tangent, f.bitangent, f.normal;
    CHECK((frame.transpose() * frame - Eigen::Matrix3d::Identity()).norm() < 1e-12);
    CHECK(frame.determinant() == Approx(1).margin(1e-12));
    CHECK(f.normal.dot(analytic) > 0.99);
    CHECK(f.tangent.dot(tt.dpdu) > 0);
    CHECK(f.bitangent.dot(tt.dpdv) > 0);
    // Tangent along phi (counter-clockwise about z), bitangent along the tube.
    CHECK(f.tangent.dot(Eigen::Vector3d(-p.y(), p.x(), 0).normalized()) > 0.99);
  }
}

TEST_CASE("mesh frame: out-of-range triangles and corners are errors, not reads past the end", "[render][obj][frame]") {
  Mesh m = parse_obj(triangle_prefix() + "f 1/1/1 2/2/1 3/3/1\n", "MESH.obj");
  CHECK_THROWS_AS(triangle_tangents(m, 1), Error);
  CHECK_THROWS_AS(triangle_tangents(m, -1), Error);
  CHECK_THROWS_AS(interpolate_uv(m, 7, 0, 0), Error);
  m.triangles[0][2].normal = 5;
  CHECK_THROWS_WITH(shading_frame(m, 0, 0.1, 0.1), Contains("corner index out of range"));
}
