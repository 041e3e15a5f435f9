#pragma once
// Bonn's UBO2014 BTF files (`.btf`, signature "!DFMF08FCR", "decorrelated full matrix
// factorisation"). The colour channels are first decorrelated by one of Bonn's colour models
// (e.g. a log luminance and two chroma ratios); then, per channel, the (view, light) x texel
// matrix is stored as its SVD factors: U (angles x components) and SxV (texels x components, the
// singular values multiplied in), usually in half floats. The layout, and how its fields were
// established from the Bonn readers (btflib, pysmtb, the Free BTF Library), is in
// docs/formats.md ("Bonn UBO2014 .btf files").
//
// read_ubo_btf checks everything before it allocates: every count against the bytes the file has
// left, the directions, the colour model, and that nothing follows the last channel. Decoding
// (input/ubo_btf_data.hpp) is done in texel blocks from the factors, which stay as read.
#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace btfkit::input {

// Bonn's colour models (btflib's undecorrelate.m), the ones btfkit decodes. Not read: 2 (CIELAB,
// which Bonn's code decodes to sRGB-encoded values) and the spectral models 5 and 6.
enum class UboColorModel : int {
  Rgb = 0,             // the channels as they are
  Yuv = 1,             // Y, U, V
  Pca = 3,             // rgb = d T + mean (T and mean from the file)
  YCoCg = 4,
  YlogUV = 9,          // log(Y + eps), U, V
  YlogUlogVlog = 10,   // log(Y + eps), sign(U) log(|U| / eps), sign(V) log(|V| / eps)
  YlogUdivYVdivY = 11, // log(Y + eps), U / (Y + eps), V / (Y + eps)
  RgbLog = 12,         // log(c + eps) per channel
};
// "YlogUdivYVdivY (11)" and so on, for messages and model metadata.
std::string ubo_color_model_name(UboColorModel m);
// Bonn's readers' eps of the log models (not stored in the files).
constexpr float kUboLogEpsilon = 1e-5f;

struct UboBtfChannel {
  int components = 0;
  std::vector<float> U;    // angles x components, row-major: an angle's components are contiguous
  std::vector<float> SxV;  // texels x components, row-major, the singular values multiplied in
};

struct UboBtf {
  std::filesystem::path file;
  int version = 0;
  std::string measurement_setup, image_sensor, light_source;  // the header's free-text fields
  float texels_per_mm = 0;
  // The stored values include the cosine of the light's angle (the file's flag; version > 1).
  // btfkit decodes the values as stored, as the Free BTF Library and pysmtb do.
  bool cosine_in_data = false;
  std::string xml;                         // the measurement's XML (version > 2), as stored
  std::vector<std::string> channel_names;  // R, G, B unless the file names them (version > 3)
  int width = 0, height = 0;               // texels; texel (x, y) is SxV row y * width + x, y = 0 the top row
  // Unit directions in the sample frame, from the file's (theta, phi) in radians. Angle a of U
  // is light a % lights of view a / lights (views outer). Every view has the same lights.
  std::vector<Eigen::Vector3d> light_dirs, view_dirs;
  UboColorModel color_model = UboColorModel::Rgb;
  Eigen::Vector3f color_mean = Eigen::Vector3f::Zero();           // model 3 only
  Eigen::Matrix3f color_transform = Eigen::Matrix3f::Identity();  // model 3 only (stored row-major)
  std::vector<UboBtfChannel> channels;

  int lights() const { return int(light_dirs.size()); }
  int views() const { return int(view_dirs.size()); }
  long angles() const { return long(lights()) * views(); }
  long texels() const { return long(width) * height; }
};

// Reads and checks a UBO2014 .btf file. Throws btfkit::FileError naming the file and what is
// wrong: another signature (named; the other Bonn formats FMF and PVF are not read), a truncation
// (which field, at which byte), a count the file cannot hold, light directions that differ
// between views, a direction below the surface, a value that is not finite, an unknown colour
// model, or bytes after the last channel.
UboBtf read_ubo_btf(const std::filesystem::path& file);

// Undoes the colour model for n texels: d[c][i] is decorrelated channel c of texel i, and
// out[i * channels + c] receives its linear value (no clamping, as Bonn's btflib).
void ubo_undecorrelate(const UboBtf& btf, const std::vector<const float*>& d, long n, float* out);

}  // namespace btfkit::input
