#include "rectify/warp.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <vector>

#include "core/parallel.hpp"
#include "rectify/edge_refine.hpp"

namespace btfkit::rectify {

WarpResult warp_to_texture(const Image& photo, const Eigen::Matrix3d& H, const CameraModel* camera,
                           const TextureFrame& frame, const WarpOptions& o) {
  const int W = frame.width(), Ht = frame.height(), C = photo.channels;
  // Distorted pixel position of every texel corner: (W + 1) x (Ht + 1).
  std::vector<Eigen::Vector2d> corner(size_t(W + 1) * size_t(Ht + 1));
  parallel_for(size_t(Ht + 1), o.threads, [&](size_t r) {
    for (int c = 0; c <= W; ++c) {
      const Eigen::Vector2d mm = frame.mm_from_texel(c - 0.5, double(r) - 0.5);
      const Eigen::Vector3d u = H * Eigen::Vector3d(mm.x(), mm.y(), 1);
      corner[r * size_t(W + 1) + size_t(c)] = distort_pixel(camera, u.head<2>() / u.z());
    }
  });
  WarpResult out;
  out.texture = Image(W, Ht, C);
  out.mask = Image(W, Ht, 1);
  std::atomic<long> valid{0}, clipped{0};
  const double xmax = photo.width - 1, ymax = photo.height - 1;
  parallel_for(size_t(Ht), o.threads, [&](size_t r) {
    std::vector<double> acc(static_cast<size_t>(C));
    for (int c = 0; c < W; ++c) {
      const Eigen::Vector2d& p00 = corner[r * size_t(W + 1) + size_t(c)];
      const Eigen::Vector2d& p10 = corner[r * size_t(W + 1) + size_t(c) + 1];
      const Eigen::Vector2d& p01 = corner[(r + 1) * size_t(W + 1) + size_t(c)];
      const Eigen::Vector2d& p11 = corner[(r + 1) * size_t(W + 1) + size_t(c) + 1];
      // Samples per axis: the footprint's extent along that axis, in pixels.
      const double along_c = std::max((p10 - p00).norm(), (p11 - p01).norm());
      const double along_r = std::max((p01 - p00).norm(), (p11 - p10).norm());
      const int nc = std::clamp(int(std::ceil(along_c)), 1, o.max_samples_per_axis);
      const int nr = std::clamp(int(std::ceil(along_r)), 1, o.max_samples_per_axis);
      std::fill(acc.begin(), acc.end(), 0.0);
      bool inside = true, saturated = false;
      for (int j = 0; j < nr && inside; ++j) {
        const double b = (j + 0.5) / nr;
        for (int i = 0; i < nc; ++i) {
          const double a = (i + 0.5) / nc;
          const Eigen::Vector2d p = (p00 * (1 - a) + p10 * a) * (1 - b) + (p01 * (1 - a) + p11 * a) * b;
          if (!(p.x() >= 0 && p.y() >= 0 && p.x() < xmax && p.y() < ymax)) {
            inside = false;
            break;
          }
          const int x0 = int(p.x()), y0 = int(p.y());
          const double tx = p.x() - x0, ty = p.y() - y0;
          const float* q00 = &photo.pixels[(size_t(y0) * photo.width + x0) * C];
          const float* q01 = q00 + size_t(photo.width) * C;
          for (int ch = 0; ch < C; ++ch) {
            const float v00 = q00[ch], v10 = q00[C + ch], v01 = q01[ch], v11 = q01[C + ch];
            saturated |= std::max({v00, v10, v01, v11}) >= o.saturation;
            acc[size_t(ch)] += (v00 * (1 - tx) + v10 * tx) * (1 - ty) + (v01 * (1 - tx) + v11 * tx) * ty;
          }
        }
      }
      const size_t k = r * size_t(W) + size_t(c);
      if (!inside) continue;  // texture stays 0, mask 0
      for (int ch = 0; ch < C; ++ch) out.texture.pixels[k * C + size_t(ch)] = float(acc[size_t(ch)] / (nc * nr));
      if (saturated) {
        ++clipped;
        continue;
      }
      out.mask.pixels[k] = 1;
      ++valid;
    }
  });
  out.valid_fraction = double(valid) / (double(W) * Ht);
  out.inside_fraction = double(valid + clipped) / (double(W) * Ht);
  out.clipped_texels = clipped;
  return out;
}

}  // namespace btfkit::rectify
