#pragma once
// The apriltag library's detector run on a simulated photo, for tests that hold renders to an
// independent measurement: corners in btfkit's pixel-centre convention.
#include <apriltag.h>
#include <tag36h11.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "core/image.hpp"
#include "core/statistics.hpp"

namespace btfkit::test {

struct DetectedTag {
  int id = 0;
  std::array<Eigen::Vector2d, 4> corners;  // detection.p[0..3], pixel-centre convention
};

// tag36h11 tags in a linear photo (scaled to 8 bits by its peak: no tone curve, so blurred edges
// keep their linear midpoint), full resolution, edges refined.
inline std::vector<DetectedTag> detect_tag36h11(const Image& img) {
  image_u8_t* grey = image_u8_create(uint32_t(img.width), uint32_t(img.height));
  float peak = 1e-6f;
  for (float v : img.pixels) peak = std::max(peak, v);
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) {
      float lum = 0;
      for (int c = 0; c < img.channels; ++c) lum += img.at(x, y, c) / float(img.channels);
      grey->buf[y * grey->stride + x] = uint8_t(std::lround(std::clamp(lum / peak, 0.0f, 1.0f) * 255));
    }
  apriltag_family_t* family = tag36h11_create();
  apriltag_detector_t* detector = apriltag_detector_create();
  apriltag_detector_add_family(detector, family);
  detector->quad_decimate = 1;
  detector->refine_edges = 1;
  detector->nthreads = 2;
  zarray_t* found = apriltag_detector_detect(detector, grey);
  std::vector<DetectedTag> tags;
  for (int i = 0; i < zarray_size(found); ++i) {
    apriltag_detection_t* d;
    zarray_get(found, i, &d);
    DetectedTag t;
    t.id = d->id;
    // apriltag puts the origin at the corner of pixel (0,0); btfkit at its centre.
    for (int k = 0; k < 4; ++k) t.corners[size_t(k)] = {d->p[k][0] - 0.5, d->p[k][1] - 0.5};
    tags.push_back(t);
  }
  apriltag_detections_destroy(found);
  apriltag_detector_destroy(detector);
  tag36h11_destroy(family);
  image_u8_destroy(grey);
  return tags;
}

inline double median_of(std::vector<double> v) { return upper_median(std::move(v), 0.0); }

}  // namespace btfkit::test
