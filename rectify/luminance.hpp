#pragma once
// Linear luminance of a photo's pixel: the one conversion rectify/ measures with (the detector's
// input, the edge profiles, `btfkit detect`'s picture).
#include <cstddef>

#include "core/image.hpp"

namespace btfkit::rectify {

// Linear luminance (Rec. 709 weights) of pixel k of an RGB (or grey: its first channel) image.
inline float luminance_at(const Image& photo, std::size_t pixel) {
  const float* p = &photo.pixels[pixel * std::size_t(photo.channels)];
  return photo.channels >= 3 ? 0.2126f * p[0] + 0.7152f * p[1] + 0.0722f * p[2] : p[0];
}

}  // namespace btfkit::rectify
