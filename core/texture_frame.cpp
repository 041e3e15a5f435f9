#include "core/texture_frame.hpp"

#include <cmath>
#include <string>

#include "core/image.hpp"
#include "core/json_io.hpp"

namespace btfkit {

void to_json(nlohmann::json& j, const TextureFrame& t) {
  j = {{"rect_mm", {t.rect.x0, t.rect.y0, t.rect.x1, t.rect.y1}},
       {"texels_per_mm", t.texels_per_mm},
       {"width", t.width()},
       {"height", t.height()}};
}

void from_json(const nlohmann::json& j, TextureFrame& t) {
  auto r = json_field<std::array<double, 4>>(j, "rect_mm", "texture frame");
  t.rect = {r[0], r[1], r[2], r[3]};
  t.texels_per_mm = json_field<double>(j, "texels_per_mm", "texture frame");
  t.validate();
}

void TextureFrame::validate() const {
  const bool finite = std::isfinite(rect.x0) && std::isfinite(rect.y0) && std::isfinite(rect.x1) &&
                      std::isfinite(rect.y1) && std::isfinite(texels_per_mm);
  if (!(finite && rect.x0 < rect.x1 && rect.y0 < rect.y1 && texels_per_mm > 0))
    throw Error("texture frame: needs finite x0 < x1, y0 < y1 and texels_per_mm > 0");
  const double w = std::round(rect.width() * texels_per_mm), h = std::round(rect.height() * texels_per_mm);
  if (w < 1 || h < 1)
    throw Error("texture frame: " + std::to_string(rect.width()) + " x " + std::to_string(rect.height()) + " mm at " +
                std::to_string(texels_per_mm) + " texels/mm is less than one texel");
  if (w * h > double(max_image_pixels()))
    throw Error("texture frame: " + std::to_string(rect.width()) + " x " + std::to_string(rect.height()) + " mm at " +
                std::to_string(texels_per_mm) + " texels/mm would be " + std::to_string(w) + " x " + std::to_string(h) +
                " texels, more than the " + std::to_string(max_image_pixels()) +
                " an image may have (BTFKIT_MAX_IMAGE_PIXELS raises the limit)");
}

}  // namespace btfkit
