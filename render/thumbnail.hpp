#pragma once
// Small pictures of large images, for the report's contact sheets: an area-averaged reduction
// (every source pixel counts once, so noise and texture average rather than alias) and an 8-bit
// sRGB PNG of it (render/frame_files.hpp save_png8) at a common exposure.
#include <vector>

#include "core/image.hpp"

namespace btfkit::render {

// The image reduced so that its longer side is at most max_side pixels (never enlarged).
Image thumbnail(const Image& image, int max_side);

// An exposure that maps the images' typical bright value (the median over the images of their
// 99th percentile) to 0.9 of full scale; 1 when there is nothing bright.
double auto_exposure(const std::vector<const Image*>& images);

}  // namespace btfkit::render
