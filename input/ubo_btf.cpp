#include "input/ubo_btf.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>

#include <Eigen/Core>  // Eigen::half

#include "core/direction.hpp"
#include "core/error.hpp"
#include "core/image.hpp"

namespace btfkit::input {
namespace fs = std::filesystem;

std::string ubo_color_model_name(UboColorModel m) {
  switch (m) {
    case UboColorModel::Rgb: return "RGB (0)";
    case UboColorModel::Yuv: return "YUV (1)";
    case UboColorModel::Pca: return "PCA (3)";
    case UboColorModel::YCoCg: return "YCoCg (4)";
    case UboColorModel::YlogUV: return "Ylog_UV (9)";
    case UboColorModel::YlogUlogVlog: return "Ylog_Ulog_Vlog (10)";
    case UboColorModel::YlogUdivYVdivY: return "Ylog_UdivY_VdivY (11)";
    case UboColorModel::RgbLog: return "SIMPLE_LOG (12)";
  }
  return "colour model " + std::to_string(int(m));
}

namespace {

constexpr char kSignature[] = "!DFMF08FCR";  // 10 bytes
constexpr std::uint32_t kMaxDirections = 65535;  // per list, as btfkit's capture plans
constexpr std::uint32_t kMaxChannels = 16;       // as images
constexpr std::uint32_t kMaxNameBytes = 4096;

// Little-endian fields read in order, each checked against what the file has left.
class Reader {
 public:
  explicit Reader(const fs::path& file) : file_(file), in_(file, std::ios::binary) {
    std::error_code ec;
    if (!fs::is_regular_file(file, ec)) throw FileError(file, "is not a regular file");
    size_ = fs::file_size(file, ec);
    if (ec || !in_) throw FileError(file, "cannot open: " + std::string(std::strerror(errno)));
  }
  std::uint64_t pos() const { return pos_; }
  std::uint64_t left() const { return size_ - pos_; }
  [[noreturn]] void fail(const std::string& message) const { throw FileError(file_, message); }
  // Checks that `bytes` more are there for `what`; the message says where the file ends.
  void need(std::uint64_t bytes, const std::string& what) const {
    if (bytes > left())
      fail("truncated: the file ends inside " + what + " (at byte " + std::to_string(pos_) + ", " +
           std::to_string(bytes) + " bytes needed, " + std::to_string(left()) + " left)");
  }
  void bytes(void* out, std::uint64_t n, const std::string& what) {
    need(n, what);
    if (!in_.read(static_cast<char*>(out), std::streamsize(n))) fail("cannot read " + what + " at byte " + std::to_string(pos_));
    pos_ += n;
  }
  std::uint32_t u32(const std::string& what) {
    unsigned char b[4];
    bytes(b, 4, what);
    return std::uint32_t(b[0]) | std::uint32_t(b[1]) << 8 | std::uint32_t(b[2]) << 16 | std::uint32_t(b[3]) << 24;
  }
  std::int32_t i32(const std::string& what) {
    const std::uint32_t u = u32(what);
    std::int32_t v;
    std::memcpy(&v, &u, 4);
    return v;
  }
  float f32(const std::string& what) {
    const std::uint32_t u = u32(what);
    float v;
    std::memcpy(&v, &u, 4);
    return v;
  }
  std::string text(std::uint64_t n, const std::string& what) {
    need(n, what);
    std::string s(size_t(n), '\0');
    bytes(s.data(), n, what);
    return s;
  }
  // A count of things of `each` bytes that must all be in the file, at most `most`.
  std::uint32_t count(const std::string& what, std::uint32_t least, std::uint32_t most, std::uint64_t each) {
    const std::uint32_t n = u32(what);
    if (n < least || n > most)
      fail(what + " is " + std::to_string(n) + ": it must be from " + std::to_string(least) + " to " + std::to_string(most));
    need(std::uint64_t(n) * each, std::to_string(n) + " " + what);
    return n;
  }
  // n scalars of `size` bytes (2: half, 4: float, 8: double) as float, each finite.
  void scalars(int size, std::uint64_t n, float* out, const std::string& what) {
    need(n * std::uint64_t(size), what);
    std::vector<unsigned char> chunk(size_t(std::min<std::uint64_t>(n, 1 << 16)) * size_t(size));
    for (std::uint64_t done = 0; done < n;) {
      const std::uint64_t k = std::min<std::uint64_t>(n - done, 1 << 16);
      const std::uint64_t at = pos_;
      bytes(chunk.data(), k * std::uint64_t(size), what);
      for (std::uint64_t i = 0; i < k; ++i) {
        const unsigned char* b = chunk.data() + i * std::uint64_t(size);
        float v;
        if (size == 2) {
          std::uint16_t h;
          std::memcpy(&h, b, 2);
          v = float(Eigen::half(Eigen::half_impl::raw_uint16_to_half(h)));
        } else if (size == 4) {
          std::memcpy(&v, b, 4);
        } else {
          double d;
          std::memcpy(&d, b, 8);
          v = float(d);
        }
        if (!std::isfinite(v))
          fail(what + " holds a value that is not finite (" + std::to_string(v) + ", at byte " +
               std::to_string(at + i * std::uint64_t(size)) + ")");
        out[done + i] = v;
      }
      done += k;
    }
  }

 private:
  fs::path file_;
  std::ifstream in_;
  std::uint64_t size_ = 0, pos_ = 0;
};

std::string trimmed_at_nul(const std::string& s) { return s.substr(0, s.find('\0')); }

Eigen::Vector3d read_direction(Reader& r, const std::string& what) {
  const float theta = r.f32(what + " theta"), phi = r.f32(what + " phi");
  if (!std::isfinite(theta) || !std::isfinite(phi)) r.fail(what + " is not finite");
  // Bonn's (theta, phi): theta from the normal, phi from +x towards +y, radians (docs/formats.md).
  const Eigen::Vector3d d = direction_from_spherical({double(theta), double(phi)});
  if (d.z() < -1e-6)
    r.fail(what + " points below the surface (theta = " + std::to_string(rad_to_deg(theta)) + " degrees)");
  return d;
}

}  // namespace

UboBtf read_ubo_btf(const fs::path& file) {
  Reader r(file);
  UboBtf b;
  b.file = file;
  char signature[11] = {};
  r.bytes(signature, 10, "the signature");
  if (std::memcmp(signature, kSignature, 10) != 0) {
    std::string s;
    for (char c : std::string(signature, 10)) s += std::isprint(static_cast<unsigned char>(c)) ? c : '?';
    const std::string format = s.rfind("!FMF", 0) == 0   ? " (Bonn's full matrix factorisation, FMF)"
                               : s.rfind("!PVF", 0) == 0 ? " (Bonn's per-view factorisation, PVF)"
                                                         : "";
    r.fail("has the signature '" + s + "'" + format + ": btfkit reads only Bonn's UBO2014 format '" + kSignature + "'");
  }
  // The header block: its size counts itself, from the size field to the last channel name.
  const std::uint64_t header_start = r.pos();
  const std::uint32_t header_size = r.u32("the header size");
  b.version = int(r.u32("the version"));
  if (b.version < 1 || b.version > 4)
    r.fail("has header version " + std::to_string(b.version) + ": btfkit reads versions 1 to 4");
  b.measurement_setup = trimmed_at_nul(r.text(80, "the measurement setup"));
  b.image_sensor = trimmed_at_nul(r.text(80, "the image sensor"));
  b.light_source = trimmed_at_nul(r.text(80, "the light source"));
  b.texels_per_mm = r.f32("the texels per mm");
  for (int c = 0; c < 3; ++c) r.f32("the RGB scale factors");  // read by Bonn's readers, applied by none
  if (b.version > 1) b.cosine_in_data = r.u32("the cosine flag") != 0;
  if (b.version > 2) {
    const std::uint32_t n = r.count("XML bytes", 0, UINT32_MAX, 1);
    b.xml = r.text(n, "the XML");
  }
  std::uint32_t channels = 3;
  if (b.version > 3) {
    channels = r.count("channels", 1, kMaxChannels, 4);
    for (std::uint32_t c = 0; c < channels; ++c) {
      const std::uint32_t n = r.count("bytes of channel " + std::to_string(c) + "'s name", 0, kMaxNameBytes, 1);
      b.channel_names.push_back(r.text(n, "channel " + std::to_string(c) + "'s name"));
    }
  } else {
    b.channel_names = {"R", "G", "B"};
  }
  if (r.pos() - header_start != header_size)
    r.fail("its header says it is " + std::to_string(header_size) + " bytes, but its fields take " +
           std::to_string(r.pos() - header_start));

  // Directions: per view its own, then its list of lights; btfkit's grid needs one list for all.
  const std::uint32_t views = r.count("views", 1, kMaxDirections, 12);
  const double same = std::cos(deg_to_rad(0.05));
  for (std::uint32_t v = 0; v < views; ++v) {
    const std::string view = "view " + std::to_string(v);
    b.view_dirs.push_back(read_direction(r, view + "'s direction"));
    const std::uint32_t lights = r.count(view + "'s lights", 1, kMaxDirections, 8);
    if (v > 0 && lights != b.light_dirs.size())
      r.fail(view + " has " + std::to_string(lights) + " lights, view 0 has " + std::to_string(b.light_dirs.size()) +
             ": btfkit needs the same lights for every view");
    for (std::uint32_t l = 0; l < lights; ++l) {
      const Eigen::Vector3d d = read_direction(r, view + "'s light " + std::to_string(l));
      if (v == 0) {
        b.light_dirs.push_back(d);
      } else if (d.dot(b.light_dirs[l]) < same) {
        r.fail(view + "'s light " + std::to_string(l) + " is " + std::to_string(rad_to_deg(angle_between(d, b.light_dirs[l]))) +
               " degrees from view 0's: btfkit needs the same light directions for every view (lights that turn "
               "with the sample are not read)");
      }
    }
  }
  const std::uint32_t width = r.u32("the width"), height = r.u32("the height");
  if (width < 1 || height < 1 || std::uint64_t(width) * height > max_image_pixels())
    r.fail("has a texture of " + std::to_string(width) + "x" + std::to_string(height) + " texels: it must be at least 1x1 and at most " +
           std::to_string(max_image_pixels()) + " texels (docs/limits.md)");
  b.width = int(width);
  b.height = int(height);
  if (signature[9] == 'R') {  // the "R" of the signature: a list of rotations, not used in decoding
    const std::uint32_t n = r.count("rotations", 0, UINT32_MAX, 36);
    std::vector<float> skip(size_t(n) * 9);
    r.scalars(4, skip.size(), skip.data(), "the rotations");
  }
  r.u32("the number of components");  // the largest of the channels' (each channel has its own)
  const std::int32_t model = r.i32("the colour model");
  b.color_model = UboColorModel(model);
  const bool three = model == 1 || model == 3 || model == 4 || model == 9 || model == 10 || model == 11;
  if (!three && model != 0 && model != 12)
    r.fail("uses colour model " + std::to_string(model) +
           (model == 2   ? " (CIELAB, which Bonn's code decodes to sRGB-encoded values)"
            : model == 5 || model == 6 ? " (spectral)"
                                     : "") +
           ": btfkit decodes the colour models 0, 1, 3, 4, 9, 10, 11 and 12");
  if (three && channels != 3)
    r.fail("has " + std::to_string(channels) + " channels, but its colour model " + ubo_color_model_name(b.color_model) +
           " is of 3");
  for (int c = 0; c < 3; ++c) b.color_mean[c] = r.f32("the colour mean");
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) b.color_transform(i, j) = r.f32("the colour transformation");
  if (!b.color_mean.allFinite() || !b.color_transform.allFinite()) r.fail("has a colour transformation that is not finite");

  const std::uint64_t angles = std::uint64_t(views) * b.light_dirs.size(), texels = b.texels();
  for (std::uint32_t c = 0; c < channels; ++c) {
    const std::string channel = "channel " + std::to_string(c);
    unsigned char size = 0;
    r.bytes(&size, 1, channel + "'s scalar size");
    if (size != 2 && size != 4 && size != 8)
      r.fail(channel + " has scalars of " + std::to_string(size) + " bytes: they must be 2 (half), 4 or 8");
    const std::uint32_t components = r.u32(channel + "'s components");
    const std::uint32_t rows = r.u32(channel + "'s rows of U"), cols = r.u32(channel + "'s rows of SxV");
    if (rows == texels && cols == angles && rows != cols)
      r.fail(channel + " has its texels in U and its directions in SxV: btfkit reads only UBO2014's layout (directions in U)");
    if (rows != angles || cols != texels)
      r.fail(channel + " is a " + std::to_string(rows) + " x " + std::to_string(cols) + " factorisation, but the file's " +
             std::to_string(views) + " views x " + std::to_string(b.light_dirs.size()) + " lights and " +
             std::to_string(width) + "x" + std::to_string(height) + " texels need " + std::to_string(angles) + " x " +
             std::to_string(texels));
    if (components < 1 || components > std::min(rows, cols))
      r.fail(channel + " has " + std::to_string(components) + " components: it must have from 1 to " +
             std::to_string(std::min(rows, cols)));
    // Everything this channel claims must be in the file before anything is allocated.
    r.need((std::uint64_t(components) * (1 + std::uint64_t(rows) + cols)) * size, channel + "'s factors");
    UboBtfChannel ch;
    ch.components = int(components);
    std::vector<float> S(components);
    r.scalars(size, components, S.data(), channel + "'s singular values");  // in SxV already
    ch.U.resize(size_t(rows) * components);
    r.scalars(size, ch.U.size(), ch.U.data(), channel + "'s U");
    ch.SxV.resize(size_t(cols) * components);
    r.scalars(size, ch.SxV.size(), ch.SxV.data(), channel + "'s SxV");
    b.channels.push_back(std::move(ch));
  }
  if (r.left() != 0)
    r.fail("has " + std::to_string(r.left()) + " bytes after its last channel (at byte " + std::to_string(r.pos()) +
           "): not a file of this format, or a damaged one");
  return b;
}

void ubo_undecorrelate(const UboBtf& btf, const std::vector<const float*>& d, long n, float* out) {
  const int channels = int(btf.channels.size());
  constexpr float eps = kUboLogEpsilon;
  // Bonn's YUV (btflib undecorrelate.m): R = Y + 1.13983 V, G = Y - 0.39465 U - 0.5806 V, B = Y + 2.03211 U.
  auto yuv = [](float Y, float U, float V, float* rgb) {
    rgb[0] = Y + 1.13983f * V;
    rgb[1] = Y - 0.39465f * U - 0.5806f * V;
    rgb[2] = Y + 2.03211f * U;
  };
  switch (btf.color_model) {
    case UboColorModel::Rgb:
      for (long i = 0; i < n; ++i)
        for (int c = 0; c < channels; ++c) out[i * channels + c] = d[size_t(c)][i];
      return;
    case UboColorModel::RgbLog:
      for (long i = 0; i < n; ++i)
        for (int c = 0; c < channels; ++c) out[i * channels + c] = std::exp(d[size_t(c)][i]) - eps;
      return;
    case UboColorModel::Yuv:
      for (long i = 0; i < n; ++i) yuv(d[0][i], d[1][i], d[2][i], out + 3 * i);
      return;
    case UboColorModel::Pca:  // the row vector d times T, plus the mean
      for (long i = 0; i < n; ++i) {
        const Eigen::RowVector3f v(d[0][i], d[1][i], d[2][i]);
        Eigen::Map<Eigen::RowVector3f>(out + 3 * i) = v * btf.color_transform + btf.color_mean.transpose();
      }
      return;
    case UboColorModel::YCoCg:
      for (long i = 0; i < n; ++i) {
        const float Y = d[0][i], Co = d[1][i], Cg = d[2][i];
        out[3 * i] = Y + Co - Cg;
        out[3 * i + 1] = Y + Cg;
        out[3 * i + 2] = Y - Co - Cg;
      }
      return;
    case UboColorModel::YlogUV:
      for (long i = 0; i < n; ++i) yuv(std::exp(d[0][i]) - eps, d[1][i], d[2][i], out + 3 * i);
      return;
    case UboColorModel::YlogUlogVlog: {
      auto unlog = [&](float x) { return std::copysign(std::exp(std::abs(x) + std::log(eps)), x); };
      for (long i = 0; i < n; ++i) yuv(std::exp(d[0][i]) - eps, unlog(d[1][i]), unlog(d[2][i]), out + 3 * i);
      return;
    }
    case UboColorModel::YlogUdivYVdivY:
      for (long i = 0; i < n; ++i) {
        const float Y = std::exp(d[0][i]) - eps;
        yuv(Y, d[1][i] * (Y + eps), d[2][i] * (Y + eps), out + 3 * i);
      }
      return;
  }
  throw Error("UBO2014 BTF: colour model " + std::to_string(int(btf.color_model)) + " is not decoded");
}

}  // namespace btfkit::input
