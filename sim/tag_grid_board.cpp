#include "sim/tag_grid_board.hpp"

#include <cmath>
#include <cstdio>
#include <string>

#include "core/error.hpp"
#include "sim/tag_family.hpp"

namespace btfkit::sim {

Board make_tag_grid_board(const TagGridOptions& o) {
  if (o.columns < 2 || o.rows < 2) throw Error("tag grid: needs at least 2 x 2 tags");
  if (!(std::isfinite(o.tag_size_mm) && o.tag_size_mm > 0 && std::isfinite(o.gap_mm) && o.gap_mm > 0))
    throw Error("tag grid: tag_size_mm and gap_mm must be positive");
  if (o.first_id < 0) throw Error("tag grid: first_id must be >= 0");
  const int last_id = o.first_id + o.columns * o.rows - 1;
  render_tag(o.family, last_id);  // throws if the family has fewer ids
  // Each tag's bitmap extends beyond its black border by its white border: neighbours' bitmaps
  // must not overlap, or one tag's white border would cover the other's black one.
  const TagBitmap bitmap = render_tag(o.family, o.first_id);
  const double white_mm = o.tag_size_mm * (bitmap.total_width - bitmap.width_at_border) / 2.0 / bitmap.width_at_border;
  if (o.gap_mm < 2 * white_mm - 1e-9) {
    char what[200];
    std::snprintf(what, sizeof what, "tag grid: gap_mm must be at least the tags' two white borders (%g mm for %s tags of %g mm)",
                  2 * white_mm, o.family.c_str(), o.tag_size_mm);
    throw Error(what);
  }
  Board b;
  b.family = o.family;
  const double pitch = o.tag_size_mm + o.gap_mm, half = o.tag_size_mm / 2;
  auto centre_x = [&](int c) { return (c - (o.columns - 1) / 2.0) * pitch; };
  auto centre_y = [&](int r) { return (r - (o.rows - 1) / 2.0) * pitch; };
  for (int r = 0; r < o.rows; ++r)
    for (int c = 0; c < o.columns; ++c) {
      const double x = centre_x(c), y = centre_y(r);
      // apriltag's corner order for an upright tag: (xmin,ymin), (xmax,ymin), (xmax,ymax), (xmin,ymax).
      b.tags.push_back({o.first_id + r * o.columns + c,
                        {Eigen::Vector2d(x - half, y - half), Eigen::Vector2d(x + half, y - half),
                         Eigen::Vector2d(x + half, y + half), Eigen::Vector2d(x - half, y + half)}});
    }
  // The gap between the four tags nearest the centre: a sample rectangle that overlaps no tag.
  const int ci = (o.columns - 2) / 2, ri = (o.rows - 2) / 2;
  b.sample = {centre_x(ci) + half, centre_y(ri) + half, centre_x(ci + 1) - half, centre_y(ri + 1) - half};
  b.validate();
  return b;
}

}  // namespace btfkit::sim
