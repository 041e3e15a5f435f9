#include "sim/tag_family.hpp"

#include <apriltag.h>
#include <tag16h5.h>
#include <tag25h9.h>
#include <tag36h10.h>
#include <tag36h11.h>
#include <tagCircle21h7.h>
#include <tagCircle49h12.h>
#include <tagCustom48h12.h>
#include <tagStandard41h12.h>
#include <tagStandard52h13.h>

#include <memory>

#include "core/error.hpp"

namespace btfkit::sim {
namespace {

struct FamilyEntry {
  const char* name;
  apriltag_family_t* (*create)();
  void (*destroy)(apriltag_family_t*);
};

constexpr FamilyEntry kFamilies[] = {
    {"tag36h11", tag36h11_create, tag36h11_destroy},
    {"tag36h10", tag36h10_create, tag36h10_destroy},
    {"tag25h9", tag25h9_create, tag25h9_destroy},
    {"tag16h5", tag16h5_create, tag16h5_destroy},
    {"tagCircle21h7", tagCircle21h7_create, tagCircle21h7_destroy},
    {"tagCircle49h12", tagCircle49h12_create, tagCircle49h12_destroy},
    {"tagCustom48h12", tagCustom48h12_create, tagCustom48h12_destroy},
    {"tagStandard41h12", tagStandard41h12_create, tagStandard41h12_destroy},
    {"tagStandard52h13", tagStandard52h13_create, tagStandard52h13_destroy},
};

}  // namespace

TagBitmap render_tag(const std::string& family, int id) {
  for (const auto& f : kFamilies) {
    if (family != f.name) continue;
    std::unique_ptr<apriltag_family_t, void (*)(apriltag_family_t*)> fam(f.create(), f.destroy);
    if (id < 0 || uint32_t(id) >= fam->ncodes)
      throw Error("tag family " + family + " has ids 0.." + std::to_string(fam->ncodes - 1) +
                  "; id " + std::to_string(id) + " does not exist");
    std::unique_ptr<image_u8_t, void (*)(image_u8_t*)> img(apriltag_to_image(fam.get(), id),
                                                           image_u8_destroy);
    TagBitmap b;
    b.total_width = fam->total_width;
    b.width_at_border = fam->width_at_border;
    b.cells.resize(size_t(b.total_width) * b.total_width);
    for (int r = 0; r < img->height; ++r)
      for (int c = 0; c < img->width; ++c)
        b.cells[size_t(r) * b.total_width + c] = img->buf[size_t(r) * img->stride + c] < 128 ? 0 : 255;
    return b;
  }
  std::string known;
  for (const auto& f : kFamilies) known += std::string(known.empty() ? "" : ", ") + f.name;
  throw Error("unknown tag family '" + family + "' (known: " + known + ")");
}

}  // namespace btfkit::sim
