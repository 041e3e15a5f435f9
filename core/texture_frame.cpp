#include "core/texture_frame.hpp"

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
  if (!(t.rect.x0 < t.rect.x1 && t.rect.y0 < t.rect.y1 && t.texels_per_mm > 0))
    throw Error("texture frame: needs x0 < x1, y0 < y1 and texels_per_mm > 0");
}

}  // namespace btfkit
