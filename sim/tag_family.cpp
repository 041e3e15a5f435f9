#include "sim/tag_family.hpp"

#include <apriltag.h>

#include <memory>

#include "core/error.hpp"
#include "core/tag_families.hpp"

namespace btfkit::sim {

TagBitmap render_tag(const std::string& family, int id) {
  const TagFamilyPtr fam = create_tag_family(family);  // throws for an unknown family
  if (id < 0 || uint32_t(id) >= fam->ncodes)
    throw Error("tag family " + family + " has ids 0.." + std::to_string(fam->ncodes - 1) +
                "; id " + std::to_string(id) + " does not exist");
  std::unique_ptr<image_u8_t, void (*)(image_u8_t*)> img(apriltag_to_image(fam.get(), id), image_u8_destroy);
  TagBitmap b;
  b.total_width = fam->total_width;
  b.width_at_border = fam->width_at_border;
  b.cells.resize(size_t(b.total_width) * b.total_width);
  for (int r = 0; r < img->height; ++r)
    for (int c = 0; c < img->width; ++c)
      b.cells[size_t(r) * b.total_width + c] = img->buf[size_t(r) * img->stride + c] < 128 ? 0 : 255;
  return b;
}

}  // namespace btfkit::sim
