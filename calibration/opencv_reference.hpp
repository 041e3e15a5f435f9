#pragma once
// OpenCV's calibrateCamera on the same corners, with the same lens model and the same fixed
// parameters: an independent answer printed beside btfkit's.
#include <vector>

#include "calibration/camera_calibration.hpp"

namespace btfkit::calibration {

OpenCvReport opencv_calibrate(const std::vector<const CalibrationPhoto*>& photos, int width, int height,
                              const CameraCalibrationOptions& options);

}  // namespace btfkit::calibration
