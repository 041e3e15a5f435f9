#pragma once
// AprilTag detection with the apriltag library, reporting corners in btfkit's pixel-centre
// convention (the library's origin is the corner of pixel (0,0): btfkit = apriltag - 0.5).
#include <array>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace btfkit::rectify {

struct DetectorOptions {
  float decimate = 4;        // quad_decimate: 4 is ~17x faster than 1 at 12 MP; corners are
                             // re-measured at full resolution afterwards (rectify/edge_refine)
  float blur_sigma = 0;      // quad_sigma: Gaussian blur before quad detection (0 = none)
  double sharpening = 0.25;  // decode_sharpening
  int threads = 1;           // the detector's own threads
  bool refine_edges = true;  // the library's own edge refinement (btfkit re-measures corners
                             // anyway; off saves time when it does)
  int max_hamming = 1;       // detections with more corrected bits are rejected
  float min_decision_margin = 20;  // and those less certain than this
};

struct TagDetection {
  int id = 0;
  int hamming = 0;
  float decision_margin = 0;
  // Corners in pixel-centre coordinates, in the library's order (tag coordinates (-1,1), (1,1),
  // (1,-1), (-1,-1)), as the board file lists them.
  std::array<Eigen::Vector2d, 4> corners;
};

// A grey image for the detector: 8-bit, row-major, `stride` bytes per row.
struct GreyU8 {
  int width = 0, height = 0;
  std::vector<unsigned char> pixels;
};

// The smallest image side, in pixels, the detector is run on.
constexpr int kMinDetectorSide = 16;

class TagDetector {
 public:
  // Throws btfkit::Error for an unknown family.
  TagDetector(const std::string& family, const DetectorOptions& options);
  ~TagDetector();
  TagDetector(const TagDetector&) = delete;
  TagDetector& operator=(const TagDetector&) = delete;

  // All detections the library makes, unfiltered; see accept() for the option-based filter.
  // Not thread-safe: use one detector per thread. Images narrower or lower than
  // kMinDetectorSide give none (apriltag 3.3 crashes on them); decimation is reduced so that the
  // decimated image keeps that size.
  std::vector<TagDetection> detect(const GreyU8& image);
  // The same at another quad_decimate than the options' (for a second, finer look).
  std::vector<TagDetection> detect(const GreyU8& image, float decimate);
  bool accept(const TagDetection& d) const {
    return d.hamming <= options_.max_hamming && d.decision_margin >= options_.min_decision_margin;
  }
  const DetectorOptions& options() const { return options_; }
  // Bitmap geometry of the family: cells across the detected square and the whole tag.
  int width_at_border() const;
  int total_width() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  DetectorOptions options_;
};


}  // namespace btfkit::rectify
