#include "rectify/warp.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <utility>
#include <vector>

#include "core/error.hpp"
#include "core/parallel.hpp"
#include "rectify/edge_refine.hpp"
#include "rectify/lens_fold.hpp"

namespace btfkit::rectify {
namespace {

// GCC clones the texel loop for x86-64-v3 (AVX2, FMA, BMI) and baseline x86-64, and the loader
// picks the clone for the CPU (docs/model-performance.md, "-march"). ISO C++ mode keeps
// -ffp-contract=off, so both clones round alike. Clang (the sanitizer trees) builds the baseline only.
#if defined(__GNUC__) && !defined(__clang__) && defined(__x86_64__)
#define BTFKIT_WARP_CLONES __attribute__((target_clones("default", "arch=x86-64-v3")))
#else
#define BTFKIT_WARP_CLONES
#endif

struct TexelRow {
  const Image& photo;
  const Image* photo_valid;
  const std::vector<Eigen::Vector2d>& corner;  // (W + 1) x (H + 1) distorted texel corners
  int W, C;
  const WarpOptions& o;
  Image& texture;
  Image& mask;
};

// Row r of texels: each texel's footprint sampled on a grid of bilinear taps. Returns the texels
// inside the photo and, of those, the clipped (saturated or invalid) ones.
BTFKIT_WARP_CLONES std::pair<long, long> warp_row(const TexelRow& t, size_t r) {
  const Image& photo = t.photo;
  const Image* photo_valid = t.photo_valid;
  const auto& corner = t.corner;
  const WarpOptions& o = t.o;
  const int W = t.W, C = t.C;
  const double xmax = photo.width - 1, ymax = photo.height - 1;
  long valid = 0, clipped = 0;
  float acc[4];
  for (int c = 0; c < W; ++c) {
    const Eigen::Vector2d& p00 = corner[r * size_t(W + 1) + size_t(c)];
    const Eigen::Vector2d& p10 = corner[r * size_t(W + 1) + size_t(c) + 1];
    const Eigen::Vector2d& p01 = corner[(r + 1) * size_t(W + 1) + size_t(c)];
    const Eigen::Vector2d& p11 = corner[(r + 1) * size_t(W + 1) + size_t(c) + 1];
    // The footprint is a bilinear patch inside the corners' convex hull: if the corners are
    // inside the photo, so is every sample.
    const double lo_x = std::min({p00.x(), p10.x(), p01.x(), p11.x()});
    const double hi_x = std::max({p00.x(), p10.x(), p01.x(), p11.x()});
    const double lo_y = std::min({p00.y(), p10.y(), p01.y(), p11.y()});
    const double hi_y = std::max({p00.y(), p10.y(), p01.y(), p11.y()});
    if (!(lo_x >= 0 && lo_y >= 0 && hi_x < xmax && hi_y < ymax)) continue;  // texture 0, mask 0
    // Samples per axis: the footprint's extent along that axis over the sample spacing.
    const double along_c = std::max((p10 - p00).norm(), (p11 - p01).norm());
    const double along_r = std::max((p01 - p00).norm(), (p11 - p10).norm());
    const int nc = std::clamp(int(std::ceil(along_c / o.sample_spacing_px)), 1, o.max_samples_per_axis);
    const int nr = std::clamp(int(std::ceil(along_r / o.sample_spacing_px)), 1, o.max_samples_per_axis);
    const Eigen::Vector2f e_c = (p10 - p00).cast<float>(), e_r = (p01 - p00).cast<float>();
    const Eigen::Vector2f twist = (p11 - p10 - p01 + p00).cast<float>();
    const Eigen::Vector2f origin = p00.cast<float>();
    for (int ch = 0; ch < C; ++ch) acc[ch] = 0;
    float peak = 0;
    bool invalid = false;
    for (int j = 0; j < nr; ++j) {
      const float b = (j + 0.5f) / float(nr);
      const Eigen::Vector2f row_start = origin + b * e_r, row_step = e_c + b * twist;
      for (int i = 0; i < nc; ++i) {
        const float a = (i + 0.5f) / float(nc);
        const Eigen::Vector2f p = row_start + a * row_step;
        const int x0 = int(p.x()), y0 = int(p.y());
        const float tx = p.x() - float(x0), ty = p.y() - float(y0);
        const float w00 = (1 - tx) * (1 - ty), w10 = tx * (1 - ty), w01 = (1 - tx) * ty, w11 = tx * ty;
        const float* q00 = &photo.pixels[(size_t(y0) * size_t(photo.width) + size_t(x0)) * size_t(C)];
        const float* q01 = q00 + size_t(photo.width) * size_t(C);
        if (photo_valid) {
          const float* m0 = &photo_valid->pixels[size_t(y0) * size_t(photo.width) + size_t(x0)];
          const float* m1 = m0 + photo.width;
          invalid = invalid || std::min(std::min(m0[0], m0[1]), std::min(m1[0], m1[1])) < 0.5f;
        }
        for (int ch = 0; ch < C; ++ch) {
          const float v00 = q00[ch], v10 = q00[C + ch], v01 = q01[ch], v11 = q01[C + ch];
          peak = std::max(peak, std::max(std::max(v00, v10), std::max(v01, v11)));
          acc[ch] += w00 * v00 + w10 * v10 + w01 * v01 + w11 * v11;
        }
      }
    }
    const size_t k = r * size_t(W) + size_t(c);
    for (int ch = 0; ch < C; ++ch) t.texture.pixels[k * size_t(C) + size_t(ch)] = acc[ch] / float(nc * nr);
    if (photo_valid ? invalid : peak >= o.saturation) {
      ++clipped;
      continue;
    }
    t.mask.pixels[k] = 1;
    ++valid;
  }
  return {valid, clipped};
}

}  // namespace

WarpResult warp_to_texture(const Image& photo, const Eigen::Matrix3d& H, const CameraModel* camera,
                           const TextureFrame& frame, const WarpOptions& o, const Image* photo_valid) {
  if (photo_valid && (photo_valid->width != photo.width || photo_valid->height != photo.height || photo_valid->channels != 1))
    throw Error("warp: the validity image must be 1-channel and of the photo's size");
  const int W = frame.width(), Ht = frame.height(), C = photo.channels;
  // Distorted pixel position of every texel corner: (W + 1) x (Ht + 1). A corner past the lens
  // model's fold (rectify/lens_fold.hpp) has no true image, only one folded back onto pixels that
  // show other points: it is put at -infinity, outside the photo, so its texels are masked.
  const double fold = fold_radius(camera);
  const Eigen::Vector2d nowhere = Eigen::Vector2d::Constant(-std::numeric_limits<double>::infinity());
  std::vector<Eigen::Vector2d> corner(size_t(W + 1) * size_t(Ht + 1));
  parallel_for(size_t(Ht + 1), o.threads, [&](size_t r) {
    for (int c = 0; c <= W; ++c) {
      const Eigen::Vector2d mm = frame.mm_from_texel(c - 0.5, double(r) - 0.5);
      const Eigen::Vector3d u = H * Eigen::Vector3d(mm.x(), mm.y(), 1);
      const Eigen::Vector2d undistorted = u.head<2>() / u.z();
      corner[r * size_t(W + 1) + size_t(c)] = inside_fold(camera, fold, undistorted) ? distort_pixel(camera, undistorted) : nowhere;
    }
  });
  WarpResult out;
  out.texture = Image(W, Ht, C);
  out.mask = Image(W, Ht, 1);
  std::atomic<long> valid{0}, clipped{0};
  if (C > 4) throw Error("warp: at most 4 channels");
  const TexelRow row{photo, photo_valid, corner, W, C, o, out.texture, out.mask};
  parallel_for(size_t(Ht), o.threads, [&](size_t r) {
    const auto [v, c] = warp_row(row, r);
    valid += v;
    clipped += c;
  });
  out.valid_fraction = double(valid) / (double(W) * Ht);
  out.inside_fraction = double(valid + clipped) / (double(W) * Ht);
  out.clipped_texels = clipped;
  return out;
}

}  // namespace btfkit::rectify
