#pragma once
// A first estimate of the intrinsics from the board-to-image homographies of the photos, before
// any distortion is known (Zhang 2000, zero skew): the start of the bundle adjustment.
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace btfkit::calibration {

struct IntrinsicsGuess {
  double fx = 0, fy = 0, cx = 0, cy = 0;
  std::string method;  // "zhang" (all four from the data) or "centred" (principal point assumed central)
};

// `homographies`: board mm (z = 0) -> pixels, one per photo. Zhang's closed form needs three
// photos at different tilts; when it fails or puts the principal point outside the image, the
// principal point is taken at the image centre and only the focal lengths are solved for (as
// OpenCV's initialisation does). `equal_focal`: fx = fy. Empty when no positive focal length fits
// (all boards nearly fronto-parallel).
std::optional<IntrinsicsGuess> guess_intrinsics(const std::vector<Eigen::Matrix3d>& homographies, int width,
                                                int height, bool equal_focal, bool centred_principal_point);

}  // namespace btfkit::calibration
