#pragma once
// A calibration target of AprilTags: a grid of tags filling a rectangle, like Kalibr's aprilgrid
// (without its small squares between the tags). Every tag corner is a measurement, so a photo of
// the grid gives points over the whole area the grid covers in the image.
#include <string>

#include "core/board.hpp"

namespace btfkit::sim {

// A grid of upright AprilTags filling a rectangle, origin at its centre. Tag ids run row by row
// from the lower left: id first_id + r * columns + c is the tag in column c (along +x) of row r
// (along +y). Board::validate needs a sample rectangle: the grid's is the square gap between the
// four tags nearest its centre, and nothing is seen through it (the sheet has no window).
struct TagGridOptions {
  int columns = 7, rows = 5;  // tags per row and per column (each >= 2)
  double tag_size_mm = 30;    // side of a tag's black border
  double gap_mm = 9;          // between neighbouring tags' black borders (Kalibr's tagSpacing 0.3);
                              // at least the tags' two white borders
  std::string family = "tag36h11";
  int first_id = 0;
};
// Throws btfkit::Error for a grid that cannot be printed (too few tags, a gap narrower than the
// tags' white borders, ids the family does not have).
Board make_tag_grid_board(const TagGridOptions& options);

}  // namespace btfkit::sim
