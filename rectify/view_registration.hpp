#pragma once
// One registration per view: every LED frame of a view is the same picture of the same board, so
// one homography, fitted to the corners of all its frames together, warps them all. Texels then
// line up exactly between the frames of a view, and a frame too dark to find its tags is
// rectified like the others instead of being lost.
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/camera_model.hpp"
#include "rectify/rectify_image.hpp"

namespace btfkit::rectify {

struct ViewRegistration {
  bool ok = false;
  std::string reason;  // when not ok
  Eigen::Matrix3d homography = Eigen::Matrix3d::Identity();  // board mm -> undistorted px
  int frames = 0, corners = 0;  // measured frames it was fitted to, and their corners
  double rms_px = 0;            // of those corners about it (distorted px)
  std::string refinement;       // as ImageQuality::refinement: "ceres", "dlt", "dlt (ceres failed: …)"
  std::optional<CameraPose> pose;  // with a camera model
  double pose_rms_px = 0;
};

// `frames`: the measurements (Rectifier::measure) of the view's frames; those whose geometry was
// accepted contribute their corners. The fit: normalised DLT over all of them, then the Ceres
// refinement (each frame's corners are already its own consensus's inliers).
ViewRegistration register_view(const std::vector<const RectifiedImage*>& frames, const CameraModel* camera,
                               const RectifyOptions& options);

}  // namespace btfkit::rectify
