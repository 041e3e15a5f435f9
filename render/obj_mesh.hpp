#pragma once
// Triangle meshes from Wavefront OBJ files, for `btfkit render --geometry MESH.obj`.
//
// Read: `v x y z` (an optional w or r g b after it is checked as numbers and ignored), `vt u v`
// (an optional w ignored), `vn x y z`, and `f` with corners `v/vt/vn` (1-based; negative indices
// count back from the last element read so far, -1 the last). Ignored: comments (`#` to the end
// of a line), `o`, `g`, `s`, `usemtl`, `mtllib` and the other grouping and display statements,
// `l` and `p` (lines and points have no surface), blank lines, CRLF line ends. Refused with an
// error naming the line: free-form geometry (`vp`, `curv`, `surf`, ...), unknown statements, line
// continuations (`\`).
//
// Faces: a triangle is kept as it is. A quad is split into two triangles along its 1-3 diagonal
// (corners 1 2 3 and 1 3 4), or along its 2-4 diagonal (2 3 4 and 2 4 1) when the first split
// would fold it (a concave quad) or give a triangle of zero area. A polygon of more than four
// corners is fan-triangulated the same way, from its first corner (or its second); it is refused
// when neither fan is made of triangles turning the same way as the polygon (a concave or
// non-planar polygon: triangulate it when exporting).
//
// The renderer needs texture coordinates and normals at every corner: a face without vt or vn is
// an error, so is an index out of range or 0, a number that is malformed, not finite or beyond
// +-1e12, a zero normal, a triangle of zero area in position or in texture space (the tangent
// frame comes from the UVs, render/mesh_frame.hpp), and a file without faces. Normals are
// normalised on load. Every error is a btfkit::FileError "NAME:LINE: what is wrong".
//
// Hostile files: the file may be at most kMaxObjFileBytes, and each of positions, texture
// coordinates, normals and triangles at most kMaxObjElements; the counts are checked (and the
// memory they need against the machine's) before anything is allocated.
#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

namespace btfkit::render {

inline constexpr std::uintmax_t kMaxObjFileBytes = std::uintmax_t(512) << 20;  // 512 MiB
inline constexpr std::size_t kMaxObjElements = std::size_t(1) << 24;           // per kind
inline constexpr double kMaxObjCoordinate = 1e12;                             // |x| of any number

struct Mesh {
  std::vector<Eigen::Vector3d> positions, normals;  // normals: unit length
  std::vector<Eigen::Vector2d> uvs;
  // 0-based indices into positions, uvs and normals (the file's indices resolved).
  struct Corner {
    int position, uv, normal;
  };
  std::vector<std::array<Corner, 3>> triangles;
  std::vector<int> triangle_line;  // the source line (1-based) of each triangle's face
};

// Parses OBJ text; `name` is the file name errors carry.
Mesh parse_obj(std::string_view text, const std::string& name);

// Reads the file (a regular file of at most kMaxObjFileBytes) and parses it.
Mesh load_obj(const std::filesystem::path& path);

}  // namespace btfkit::render
