#pragma once
// A camera calibration for people and programs: the camera model file (docs/formats.md, with the
// calibration's report as extra fields that model readers ignore), the whole report as JSON, and
// a residual plot (SVG: every corner's residual drawn as a magnified arrow over the image).
#include <string>

#include <nlohmann/json.hpp>

#include "calibration/camera_calibration.hpp"

namespace btfkit::calibration {

const char* lens_model_name(LensModel m);  // "opencv5" / "opencv8"
// The report: photos, parameters with 1-sigma, projection uncertainty, cross-validation, OpenCV.
nlohmann::json calibration_report_json(const CameraCalibration& c, const CameraCalibrationOptions& o);
// The camera model file: the model's own fields, plus "calibration": the report.
nlohmann::json camera_file_json(const CameraCalibration& c, const CameraCalibrationOptions& o);
// Residual arrows magnified `scale` times (0: chosen so the 95th percentile is 2% of the width).
std::string residual_plot_svg(const CameraCalibration& c, double scale = 0);

}  // namespace btfkit::calibration
