#pragma once
// The texture frame: a texel grid over the sample rectangle. Column c grows with x, row r grows
// with -y (row 0 at the top, the sample's +y edge, as an image is stored). Integer texel
// coordinates are texel centres: texel (c, r) covers x in [x0 + c/tpm, x0 + (c+1)/tpm].
#include <cmath>

#include <Eigen/Core>
#include <nlohmann/json_fwd.hpp>

#include "core/board.hpp"

namespace btfkit {

struct TextureFrame {
  RectMm rect;               // mm, sample frame
  double texels_per_mm = 4;  // sampling density

  // Throws btfkit::Error unless the rectangle is finite and ordered, the density positive and
  // finite, and the texel grid at least 1 x 1 and at most max_image_pixels() (core/image.hpp).
  void validate() const;

  int width() const { return int(std::lround(rect.width() * texels_per_mm)); }
  int height() const { return int(std::lround(rect.height() * texels_per_mm)); }
  Eigen::Vector2d mm_from_texel(double col, double row) const {
    return {rect.x0 + (col + 0.5) / texels_per_mm, rect.y1 - (row + 0.5) / texels_per_mm};
  }
  Eigen::Vector2d texel_from_mm(double x, double y) const {
    return {(x - rect.x0) * texels_per_mm - 0.5, (rect.y1 - y) * texels_per_mm - 0.5};
  }
};

void to_json(nlohmann::json& j, const TextureFrame& t);
void from_json(const nlohmann::json& j, TextureFrame& t);

}  // namespace btfkit
