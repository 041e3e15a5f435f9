#include "render/thumbnail.hpp"

#include <algorithm>
#include <cmath>

#include "core/error.hpp"

namespace btfkit::render {

Image thumbnail(const Image& img, int max_side) {
  if (max_side < 1) throw Error("thumbnail: the size must be at least 1 pixel");
  if (img.empty()) throw Error("thumbnail: the image is empty");
  const double scale = std::min(1.0, double(max_side) / std::max(img.width, img.height));
  const int w = std::max(1, int(std::lround(img.width * scale))), h = std::max(1, int(std::lround(img.height * scale)));
  Image out(w, h, img.channels);
  std::vector<double> weight(size_t(w) * size_t(h), 0.0);
  std::vector<double> sum(size_t(w) * size_t(h) * size_t(img.channels), 0.0);
  // Each source pixel goes to the output pixel its centre falls in: every pixel counts once.
  for (int y = 0; y < img.height; ++y) {
    const int ty = std::min(h - 1, int((y + 0.5) * h / img.height));
    for (int x = 0; x < img.width; ++x) {
      const int tx = std::min(w - 1, int((x + 0.5) * w / img.width));
      const size_t t = size_t(ty) * size_t(w) + size_t(tx);
      weight[t] += 1;
      for (int c = 0; c < img.channels; ++c) sum[t * size_t(img.channels) + size_t(c)] += img.at(x, y, c);
    }
  }
  for (size_t t = 0; t < weight.size(); ++t)
    for (int c = 0; c < img.channels; ++c)
      out.pixels[t * size_t(img.channels) + size_t(c)] =
          weight[t] > 0 ? float(sum[t * size_t(img.channels) + size_t(c)] / weight[t]) : 0.0f;
  return out;
}

double auto_exposure(const std::vector<const Image*>& images) {
  std::vector<double> highs;
  for (const Image* img : images) {
    if (!img || img->empty()) continue;
    std::vector<float> v;
    v.reserve(img->pixels.size());
    for (float p : img->pixels)
      if (std::isfinite(p)) v.push_back(p);
    if (v.empty()) continue;
    const size_t k = std::min(v.size() - 1, size_t(0.99 * double(v.size())));
    std::nth_element(v.begin(), v.begin() + long(k), v.end());
    highs.push_back(v[k]);
  }
  if (highs.empty()) return 1;
  std::nth_element(highs.begin(), highs.begin() + long(highs.size() / 2), highs.end());
  const double high = highs[highs.size() / 2];
  return high > 0 ? 0.9 / high : 1;
}

}  // namespace btfkit::render
