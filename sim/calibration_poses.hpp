#pragma once
// Where the target is in each photo of a simulated calibration capture: poses that spread the
// target over the whole field of view, as a careful person calibrating a camera would take them.
//
// Photo k aims the target's centre at one of nine image positions, in this order: the four
// corners (alternate diagonals), the four edge midpoints, the centre; later rounds repeat them
// jittered by up to 0.3 of the half-image. The target is then moved from the image centre towards
// its aim as far as it goes with the whole sheet still inside the image (margin_px to spare):
// along the diagonal, then along each axis in turn, so a sheet that meets one edge of the image
// slides along it, and aims at the corners put the target into the image's corners. Tilt (the angle between the
// target's normal and the optical axis): photos 4, 9, 14, ... are nearly square on (below 5 deg),
// the others spread between tilt_max/3 and tilt_max by a golden-ratio sequence, about axes that
// turn by the golden angle from photo to photo; roll (about the target's normal) is uniform in
// +-roll_max. Distances are spread over [near, far] by another golden-ratio sequence. A pose whose
// sheet cannot fit, or that shows the target at more than 80 deg from its normal, is drawn again
// (distance and tilt then at random).
#include <array>
#include <vector>

#include "core/board.hpp"
#include "core/camera_model.hpp"
#include "sim/calibration_config.hpp"

namespace btfkit::sim {

// [near, far] from the camera to the target's centre: config.distance_mm, or automatic (see
// CalibrationCaptureConfig::distance_mm) for a target whose sheet is `sheet`.
std::array<double, 2> calibration_distance_range(const CameraModel& camera, const RectMm& sheet,
                                                 const CalibrationCaptureConfig& config);

// True if the rectangle `outline` (board frame, z = 0), its edges sampled finely enough to follow
// the lens distortion, projects through `camera` inside the image with `margin_px` to spare.
bool outline_in_image(const CameraModel& camera, const CameraPose& pose, const RectMm& outline, double margin_px);

// One pose (board -> camera) per photo. Deterministic in config.seed. Throws btfkit::Error if the
// sheet cannot be fitted into the image at the configured distances.
std::vector<CameraPose> plan_calibration_poses(const CameraModel& camera, const RectMm& sheet,
                                               const CalibrationCaptureConfig& config);

}  // namespace btfkit::sim
