#pragma once
// Finding mirror spheres and their highlights in photos of one fixed camera, one photo per LED
// (docs/calibration.md, light calibration):
//   1. the median over the photos (a pixel's luminance): the spheres' bodies reflect the dim room
//      in most photos while each LED's highlight moves, so the median shows each sphere as a
//      dark disc on the bright board, without highlights (and without most shadows);
//   2. each sphere's centre found on the plane z = radius (resting on the board) by the darkest
//      projected disc against its surrounding ring, then refined in 3-D from its silhouette:
//      sub-pixel edge points on radial profiles, and the centre whose tangent rays they are;
//   3. in each photo, each sphere's highlight: the bright blob inside its disc, its centroid.
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "calibration/mirror_sphere.hpp"
#include "core/board.hpp"
#include "core/camera_model.hpp"
#include "core/image.hpp"

namespace btfkit::calibration {

struct SphereSearchOptions {
  double radius_mm = 12.7;
  int count = 2;
  std::vector<Eigen::Vector3d> centres_mm;  // given: the search is skipped (the refinement is not)
  double search_step_mm = 1.0;              // grid of the coarse search over the board
  int profiles = 90;                        // radial profiles for the silhouette
  int median_photos = 15;                   // at most this many photos make the median
  void validate() const;
};

struct SphereFit {
  Sphere sphere;
  double silhouette_rms_px = 0;  // of the edge points against the fitted outline
  int edge_points = 0;
};

struct HighlightOptions {
  double min_contrast = 8;     // the blob's peak over the disc's median luminance, at least
  double level = 0.5;          // pixels at or above this fraction of the peak form the blob
  int min_pixels = 1;
  bool refine = true;          // the centroid over a window around the blob; false: the blob's own
};

struct Highlight {
  bool found = false;
  Eigen::Vector2d pixel{0, 0};  // centroid (distorted pixels, pixel-centre convention)
  int pixels = 0;
  int blobs = 0;                // bright blobs in the disc (2 or more: reported, the largest used)
  std::string note;             // why not found, or what was odd
};

// The per-pixel median luminance of (at most options.median_photos of) the photos.
Image median_luminance(const std::vector<const Image*>& photos, int median_photos);

// Spheres in the median image, seen by `camera` at `pose` (sample frame -> camera) over `board`.
// What fails is named: fewer spheres found than `count`, a silhouette that does not fit the radius
// (the residual says by how much), a sphere partly outside the image. Without `left_out` that is
// an Error; with it, each sphere that cannot be measured is described there and left out, and
// the others are returned (possibly none).
std::vector<SphereFit> find_spheres(const Image& median, const CameraModel& camera, const CameraPose& pose,
                                    const Board& board, const SphereSearchOptions& options,
                                    std::vector<std::string>* left_out = nullptr);

// The 90th percentile of the luminance in the sphere's disc (within 0.6 of its radius) over that
// of a ring around it (1.3 to 1.6 radii): well below 1 where the dark sphere is, however the board
// is lit, and about 1 where it was moved or taken away and the board shows through. NaN when the
// disc or the ring leaves the image.
double disc_contrast(const Image& image, const CameraModel& camera, const CameraPose& pose, const Sphere& sphere);

// The 90th percentile of a photo's luminance (every 4th pixel of every 4th row): the lit board's
// level, where the median might be the background around it. A dark frame's is its black level.
double lit_level(const Image& photo);

// The highlight of one sphere in one photo.
Highlight find_highlight(const Image& photo, const CameraModel& camera, const CameraPose& pose, const Sphere& sphere,
                         const HighlightOptions& options = {});

}  // namespace btfkit::calibration
