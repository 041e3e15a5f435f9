#pragma once
// A picture of a TagReport over its photo, for a person: the photo in grey (scaled so its
// brightest 0.5 % saturate), each detector quad in red, the refined corners as green circles, ids
// in yellow (orange for a tag that was not used), and, with a board and a homography, where the
// missing board tags should be, in magenta.
#include "core/camera_model.hpp"
#include "core/image.hpp"
#include "rectify/tag_report.hpp"

namespace btfkit::rectify {

// Linear RGB, for save_image (8-bit sRGB on disk). `camera`: the report's (may be null).
Image draw_tag_report(const Image& photo, const TagReport& report, const Board* board, const CameraModel* camera);

}  // namespace btfkit::rectify
