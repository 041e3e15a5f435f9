#include "model/btf_data.hpp"

#include <algorithm>
#include <cmath>
#include <mutex>

#include "core/error.hpp"
#include "core/image.hpp"
#include "core/memory.hpp"
#include "core/parallel.hpp"
#include "core/read_ahead.hpp"

namespace btfkit::model {
Image load_btf_image(const BtfImage& im) { return im.decode ? im.decode() : load_image(im.texture, {im.transfer}); }

namespace {
// Files asked for this many images ahead of the one decoded (core/read_ahead).
constexpr size_t kReadAheadImages = 16;
void read_ahead(const BtfImage& im) {
  if (im.decode) return;  // in memory already (a zip's member)
  btfkit::read_ahead(im.texture);
  if (!im.mask.empty()) btfkit::read_ahead(im.mask);
}
}  // namespace

BtfData scan_btf_images(const std::vector<BtfImage>& images, int lights, int views, int threads,
                        const std::function<void(const BtfData&)>& start, const ImageSink& sink) {
  if (images.empty()) throw Error("BTF data: no images");
  if (lights < 1 || views < 1) throw Error("BTF data: the grid needs at least one light and one view");
  // The first image fixes the texture size.
  const Image first = load_btf_image(images[0]);
  BtfData b;
  b.width = first.width;
  b.height = first.height;
  b.channels = first.channels;
  b.light_dirs.assign(size_t(lights), Eigen::Vector3d::Zero());
  b.view_dirs.assign(size_t(views), Eigen::Vector3d::Zero());
  b.present.assign(size_t(lights) * size_t(views), 0);
  start(b);
  std::mutex mutex;
  for (size_t i = 1; i < std::min(images.size(), kReadAheadImages); ++i) read_ahead(images[i]);
  parallel_for(images.size(), threads, [&](size_t i) {
    const BtfImage& im = images[i];
    if (i + kReadAheadImages < images.size()) read_ahead(images[i + kReadAheadImages]);
    if (im.light < 0 || im.light >= lights || im.view < 0 || im.view >= views)
      throw Error("BTF data: image (light " + std::to_string(im.light) + ", view " + std::to_string(im.view) +
                  ") is outside the " + std::to_string(lights) + " x " + std::to_string(views) + " grid");
    const Image tex = i == 0 ? first : load_btf_image(im);
    auto size = [](const Image& m) {
      return std::to_string(m.width) + "x" + std::to_string(m.height) + ", " + std::to_string(m.channels) +
             (m.channels == 1 ? " channel" : " channels");
    };
    if (tex.width != b.width || tex.height != b.height || tex.channels != b.channels)
      throw FileError(im.texture, "is " + size(tex) + " but " + images[0].texture.string() + " is " + size(first) +
                                      ": all textures must be alike");
    // A value that is not finite would make every value of the model NaN.
    const auto bad = std::find_if(tex.pixels.begin(), tex.pixels.end(), [](float v) { return !std::isfinite(v); });
    if (bad != tex.pixels.end()) {
      const long p = long(bad - tex.pixels.begin()) / b.channels;
      throw FileError(im.texture, "texel (" + std::to_string(p % b.width) + ", " + std::to_string(p / b.width) +
                                      ") is not finite: a texture must hold finite values");
    }
    Image mask;
    if (!im.mask.empty()) {
      mask = load_image(im.mask);
      if (mask.width != b.width || mask.height != b.height || mask.channels != 1)
        throw FileError(im.mask, "is " + size(mask) + ", but the mask of a " + std::to_string(b.width) + "x" +
                                     std::to_string(b.height) + " texture must be " + std::to_string(b.width) + "x" +
                                     std::to_string(b.height) + ", 1 channel");
    }
    const size_t cell = size_t(im.light) + size_t(lights) * size_t(im.view);
    {
      std::lock_guard lock(mutex);
      if (b.present[cell]) throw FileError(im.texture, "a second image for the same light and view");
      b.present[cell] = 1;
    }
    sink(cell, tex, mask);
  });
  // One direction per light and per view: images that disagree are of different lights (a
  // turntable session whose LEDs were not told apart by angle) and would build a wrong model.
  const double tolerance = std::cos(0.05 * M_PI / 180);
  auto set_dir = [&](std::vector<Eigen::Vector3d>& dirs, int index, const Eigen::Vector3d& d, const BtfImage& im,
                     const char* what) {
    Eigen::Vector3d& slot = dirs[size_t(index)];
    if (slot.isZero()) {
      slot = d;
    } else if (slot.normalized().dot(d.normalized()) < tolerance) {
      throw FileError(im.texture, std::string("its ") + what + " direction differs by " +
                                      std::to_string(std::acos(std::clamp(slot.normalized().dot(d.normalized()), -1.0, 1.0)) *
                                                     180 / M_PI) +
                                      " degrees from another image's of " + what + " " + std::to_string(index) +
                                      ": one " + what + " is one direction (a turntable session needs a light per LED "
                                      "and angle)");
    }
  };
  for (const BtfImage& im : images) {
    set_dir(b.light_dirs, im.light, im.light_dir, im, "light");
    set_dir(b.view_dirs, im.view, im.view_dir, im, "view");
  }
  b.missing_images = long(std::count(b.present.begin(), b.present.end(), 0));
  return b;
}

BtfData assemble_btf(const std::vector<BtfImage>& images, int lights, int views, int threads) {
  Index T = 0;
  // Per texel: sum and count of valid values, for filling holes with the texel's mean.
  std::vector<double> sum;
  std::vector<int> count;
  // Holes are recorded sparsely (cell, texel): a dense flag per tensor entry would add a quarter
  // of the tensor's size to the peak memory.
  std::vector<std::pair<size_t, Index>> holes;
  std::mutex mutex;
  Tensor D;
  auto start = [&](const BtfData& b) {
    T = Index(b.width) * b.height * b.channels;
    check_fits_in_memory(double(T) * lights * views * sizeof(float),
                         "the data tensor (" + std::to_string(T) + " texel values x " + std::to_string(lights) +
                             " lights x " + std::to_string(views) + " views)",
                         ": model fewer images or a lower texel density (btfkit build can run out of core: --memory-limit, --out-of-core)");
    D = Tensor({T, lights, views});
    sum.assign(size_t(T), 0.0);
    count.assign(size_t(T), 0);
  };
  auto sink = [&](size_t cell, const Image& tex, const Image& mask) {
    float* dst = D.data() + Index(cell) * T;
    std::copy(tex.pixels.begin(), tex.pixels.end(), dst);
    const int channels = tex.channels;
    std::lock_guard lock(mutex);
    for (Index t = 0; t < T; ++t) {
      if (!mask.empty() && mask.pixels[size_t(t / channels)] < 0.5f) {
        holes.push_back({cell, t});
        continue;
      }
      sum[size_t(t)] += dst[t];
      ++count[size_t(t)];
    }
  };
  BtfData b = scan_btf_images(images, lights, views, threads, start, sink);
  b.D = std::move(D);
  auto mean = [&](Index t) { return count[size_t(t)] ? float(sum[size_t(t)] / count[size_t(t)]) : 0.0f; };
  for (const auto& [cell, t] : holes) b.D.data()[Index(cell) * T + t] = mean(t);
  b.filled_values = long(holes.size());
  std::sort(holes.begin(), holes.end());  // the workers appended cells in any order
  b.masked = std::move(holes);
  for (size_t cell = 0; cell < b.present.size(); ++cell) {
    if (b.present[cell]) continue;
    float* dst = b.D.data() + Index(cell) * T;
    for (Index t = 0; t < T; ++t) dst[t] = mean(t);
    b.filled_values += long(T);
  }
  return b;
}

}  // namespace btfkit::model
