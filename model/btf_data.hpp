#pragma once
// The data tensor of a measured BTF: texels x illuminations x views, texels = rows x cols x
// channels in image order (channel fastest, then column, then row), so each image is copied in
// as it is stored. Assembled from a list of images on a grid (the CLI makes it from a rectified
// set or a Bonn folder: model/ knows no file format but images), decoded in parallel.
//
// Missing data: a texel whose mask is 0 in an image (outside the photo, or saturated), and every
// texel of an image that was rejected or absent from the grid, is filled with that texel's mean
// over the images where it is valid (0 if it never is). `filled_values` counts them, so a model
// built from many holes says so.
#include <filesystem>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "core/image.hpp"
#include "model/tensor.hpp"

namespace btfkit::model {

struct BtfData {
  Tensor D;                                  // texels x lights x views
  int width = 0, height = 0, channels = 0;   // of each texture
  std::vector<Eigen::Vector3d> light_dirs;   // per light index (unit, sample frame)
  std::vector<Eigen::Vector3d> view_dirs;    // per view index
  long filled_values = 0;                    // tensor entries filled as described above
  long missing_images = 0;                   // (light, view) cells with no accepted image
  std::vector<char> present;                 // per cell (light + lights * view): had an image
  // The entries filled in cells that had an image (masked texels), as (cell, texel), sorted:
  // with `present`, which values were measured (model/measured_values.hpp). Set by assemble_btf;
  // empty where nothing was masked (and for out-of-core data, which are not evaluated).
  std::vector<std::pair<size_t, Index>> masked;
  // What a value is: "value" (linear, 1 = full scale), "value_per_us" (merged brackets) or
  // "reflectance" (1 = a perfect white diffuser); set by the reader of the files.
  std::string units = "value";
  // Lights at more than one turntable angle: the (light, view) grid is then sampled only where
  // light and view share an angle (the rest of it is missing, to be completed or refused).
  bool turntable = false;
  // Images of a (light, view) cell already taken, left out: the same light and view directions at
  // another turntable angle (an LED and a camera both on the axis).
  long repeated_images = 0;
  // Images of the source that were never rectified (a rectify stopped early), when the input was
  // read with that allowed; their cells are among the missing ones.
  long unrectified_images = 0;
  // Per light, its position (sample frame, mm) when the input knows it (rectified sessions): a
  // near LED's direction and fall-off differ per texel (rectify/near_field.hpp). Else empty.
  std::vector<Eigen::Vector3d> light_positions_mm;
};

struct BtfImage {
  int light = 0, view = 0;                   // grid position
  Eigen::Vector3d light_dir, view_dir;       // unit, sample frame
  std::filesystem::path texture, mask;       // mask may be empty (all valid)
  TransferCurve transfer = Transfer::Auto;   // how to decode the texture (Bonn's JPEGs are sRGB)
  // If set, called (from a worker thread) to decode the texture instead of reading `texture` from
  // disk: an entry of a zip archive, say. `texture` still names the image in errors.
  std::function<Image()> decode;
};

// An image of the grid, decoded as assemble_btf decodes it.
Image load_btf_image(const BtfImage& image);

// Assembles the tensor from images on a (lights x views) grid. Throws btfkit::Error / FileError
// for images of different sizes or unreadable files, and for images of one light (or view) whose
// directions differ by more than 0.05 degrees: a light is one direction (a turntable session's
// LED at two angles is two lights).
BtfData assemble_btf(const std::vector<BtfImage>& images, int lights, int views, int threads = 0);

// What assemble_btf checks and records of the images, without making the tensor: each image is
// loaded once (in parallel) and checked (its size against the first's, finite values, its mask,
// its cell not taken before), then handed to `sink` from a worker thread, with cell = light +
// lights * view and its mask (empty: all valid). `start` is called once, after the first image
// is loaded (sizes known), before any sink. Returns the sizes, directions, `present` and
// `missing_images`; the tensor, and the filling of holes, are the sink's (assemble_btf keeps the
// images in memory, model/btf_scratch.hpp writes them to a file).
using ImageSink = std::function<void(size_t cell, const Image& texture, const Image& mask)>;
BtfData scan_btf_images(const std::vector<BtfImage>& images, int lights, int views, int threads,
                        const std::function<void(const BtfData& sizes)>& start, const ImageSink& sink);

}  // namespace btfkit::model
