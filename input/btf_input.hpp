#pragma once
// What `btfkit build` and `btfkit eval` read: a rectified set (btfkit rectify's output), a
// folder in the Bonn BTF layout, a downloaded Bonn .zip (read in place) or a Bonn UBO2014 .btf
// file, as a data tensor. Its own module (input/): it reads rectified sets (rectify/) into the
// model's tensor (model/), and model/ may not depend on rectify/ (docs/architecture.md).
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>

#include "input/ubo_btf.hpp"
#include "model/btf_data.hpp"
#include "model/texel_block_source.hpp"
#include "rectify/view_directions.hpp"

namespace btfkit::input {

struct BtfInputOptions {
  TransferCurve transfer = Transfer::Auto;  // Bonn images: sRGB for 8-bit files (their JPEGs are)
  int threads = 0;
  // Rectified sets: each view's direction from the measured poses (the mean over its images) or
  // the session's nominal one (rectify/view_directions.hpp). Bonn data has only its file names'.
  rectify::DirectionSource directions = rectify::DirectionSource::Measured;
  // Rectified sets: only the images taken at this turntable angle (degrees).
  std::optional<double> turntable_angle;
  // Rectified sets: model a set whose rectification stopped before every image of its source was
  // done (otherwise refused, naming the views and lights missing).
  bool allow_incomplete = false;
};

// A Bonn UBO2014 file: a regular file named *.btf (any case), read by input/ubo_btf.hpp.
bool is_ubo_btf_file(const std::filesystem::path& input);

// What an input is made of, before its tensor is made: the images on their grid (or a .btf
// file's factors), and what the tensor's BtfData needs besides (rectified sets). load_btf_input
// makes the tensor in memory; an out-of-core build streams it (stream_btf_input, as
// `btfkit build` does in cli/cmd_build.cpp).
struct BtfInputPlan {
  std::string kind;  // "rectified set", "Bonn folder", "Bonn zip" or "Bonn .btf"
  std::vector<model::BtfImage> images;
  int lights = 0, views = 0;
  std::optional<UboBtf> btf;  // a .btf file: its factors instead of images
  rectify::ModelViewDirections view_directions;  // rectified sets: how the view directions were found
  // Rectified sets: the direction of each view, for a view whose every image was rejected.
  std::vector<Eigen::Vector3d> view_dir;
  long repeated_images = 0, unrectified_images = 0;
  std::vector<Eigen::Vector3d> light_positions_mm;
  std::string units = "value";
  bool turntable = false;
  // Fills in what assembling the images (or decoding the file) cannot know.
  void complete(model::BtfData& data) const;
};
BtfInputPlan plan_btf_input(const std::filesystem::path& input, const BtfInputOptions& o);

// The tensor in memory (assemble_btf or the .btf file decoded), completed.
model::BtfData assemble_btf_input(const BtfInputPlan& plan, int threads);

// Texel rows of the tensor (texels x channels) and its channels, from the .btf header or the
// first image (decoded once), before anything else is read.
struct TensorRows {
  model::Index rows = 0;
  int channels = 0;
};
TensorRows tensor_rows(const BtfInputPlan& plan);

// The tensor streamed instead (out of core): the images decoded once into a scratch file in
// `scratch_dir` (model/btf_scratch.hpp), or the .btf file's factors decoded block by block; and
// its BtfData without D. Only the rows of `slab` (a process's share of an MPI build; its
// filled_values are the slab's). `progress` is called per image decoded. The source may refer to
// `plan`.
struct StreamedInput {
  std::unique_ptr<model::TexelBlockSource> whole;   // the .btf file's, when `source` is its slab
  std::unique_ptr<model::TexelBlockSource> source;
  model::BtfData data;
};
StreamedInput stream_btf_input(const BtfInputPlan& plan, const std::filesystem::path& scratch_dir,
                               model::Index block_rows, int threads, const std::function<void(long)>& progress,
                               model::RowRange slab = {});

// `kind` receives "rectified set", "Bonn folder" or "Bonn zip". Throws with a clear message otherwise.
// `view_directions`, if given, receives how a rectified set's view directions were found (left
// empty, with no views, for Bonn data).
model::BtfData load_btf_input(const std::filesystem::path& input, const BtfInputOptions& o, std::string& kind,
                              rectify::ModelViewDirections* view_directions = nullptr);

}  // namespace btfkit::input
