#include "rectify/view_registration.hpp"

#include "core/error.hpp"
#include "rectify/homography.hpp"
#include "rectify/pose.hpp"

namespace btfkit::rectify {

ViewRegistration register_view(const std::vector<const RectifiedImage*>& frames, const CameraModel* camera,
                               const RectifyOptions& options) {
  ViewRegistration v;
  std::vector<Correspondence> all;
  for (const RectifiedImage* f : frames)
    if (f->quality.accepted) {
      all.insert(all.end(), f->corners.begin(), f->corners.end());
      ++v.frames;
    }
  v.corners = int(all.size());
  if (v.frames == 0) {
    v.reason = "none of its " + std::to_string(frames.size()) + " frames could be registered";
    return v;
  }
  Eigen::Matrix3d H = fit_homography_dlt(all);
  v.refinement = "dlt";
  if (options.refine_homography) {
    RefineOutcome outcome;
    H = refine_homography(H, all, camera, options.refine, &outcome);  // the DLT when it fails
    v.refinement = outcome.describe();
  }
  v.homography = H;
  v.rms_px = reprojection_rms(H, camera, all);
  if (camera && options.measure_pose) {
    try {
      v.pose = refine_pose(pose_from_homography(H, camera->K()), all, *camera, options.refine);
      v.pose_rms_px = reprojection_rms(*v.pose, *camera, all);
    } catch (const Error&) {
      v.pose.reset();
    }
  }
  v.ok = true;
  return v;
}

}  // namespace btfkit::rectify
