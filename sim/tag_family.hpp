#pragma once
// AprilTag bitmaps rendered from the apriltag library's own family code words, so the simulated
// board is read by a real detector exactly as a printed one would be.
#include <string>
#include <vector>

namespace btfkit::sim {

struct TagBitmap {
  int total_width = 0;      // cells per side of the whole pattern, white border included
  int width_at_border = 0;  // cells per side inside the detected corners (the black border)
  std::vector<unsigned char> cells;  // total_width^2, row-major, row 0 at the tag's top; 0 = black

  bool black(int col, int row) const { return cells[size_t(row) * total_width + col] == 0; }
};

// The bitmap of tag `id` of `family`; throws btfkit::Error for an unknown family or an id the
// family does not have.
TagBitmap render_tag(const std::string& family, int id);

}  // namespace btfkit::sim
