#pragma once
// The TensorTextures model file (.btfm, docs/formats.md): an 8-byte magic "BTFKITM1", the
// header's length (uint64, little-endian), a JSON header, then float32 little-endian arrays at
// 64-byte aligned offsets the header lists (name, shape in C order, offset, bytes). The header
// carries the SHA-256 of the array bytes; readers check it, the magic, the version and every
// array's bounds. Written atomically.
#include <filesystem>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "model/tensortextures.hpp"

namespace btfkit::model {

struct Model {
  TensorTextures tt;
  int width = 0, height = 0, channels = 0;  // texture size; texels = height x width x channels
  std::vector<Eigen::Vector3d> light_dirs, view_dirs;  // the sampled directions (rows of the U's)
  nlohmann::json metadata = nlohmann::json::object();  // source, method, timings, ...
};

void save_model(const std::filesystem::path& path, const Model& model);
// Throws FileError naming the file: not a model, unsupported version, truncated, corrupt.
Model load_model(const std::filesystem::path& path);

}  // namespace btfkit::model
