#pragma once
// Camera calibration from photos of a board: intrinsics and distortion with their uncertainty,
// judged the way mrcal judges one (reprojection RMS alone cannot tell a good calibration from a
// badly constrained one): per-parameter 1-sigma, the projection uncertainty over the image,
// cross-validation of two halves of the photos, and OpenCV's calibrateCamera on the same corners
// beside it. What cannot be calibrated is refused with the reason (CalibrationRefused).
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "calibration/bundle_adjustment.hpp"
#include "calibration/calibration_photo.hpp"
#include "calibration/corner_detection.hpp"
#include "calibration/intrinsics_init.hpp"
#include "calibration/projection_uncertainty.hpp"
#include "core/error.hpp"

namespace btfkit::calibration {

// The photos cannot give a calibration; the message says why and what to do.
class CalibrationRefused : public Error {
 public:
  using Error::Error;
};

struct CameraCalibrationOptions {
  LensModel model = LensModel::OpenCV5;
  bool fix_aspect = false;           // fx = fy (square pixels)
  bool fix_principal_point = false;  // cx, cy at the image centre
  double huber_px = 1.0;             // robust loss scale (px); larger residuals count linearly
  int min_photos = 3;                // fewer usable photos: refused
  double min_tilt_deg = 10;          // no photo tilted this much: focal length unobservable, refused
  double min_corner_reach = 0.6;     // corners must reach this fraction of the half-diagonal from
                                     // the centre, else distortion is unobservable at the edges
  bool allow_small_coverage = false; // calibrate anyway (the report still says so)
  double outlier_px = 0.5;           // corners with a residual beyond max(this, 5 sigma0) are listed
  double photo_outlier_factor = 3;   // photos with an RMS beyond this x the median, and beyond
  double photo_outlier_floor_px = 0.1;  // this, are named as not fitting
  bool cross_validate = true;        // calibrate two halves of the photos apart (needs 6 photos)
  bool opencv_reference = true;      // also run OpenCV's calibrateCamera on the same corners
  std::vector<std::string> drop;     // photos to leave out: file names, paths or 0-based indices
  int threads = 0;                   // 0: all cores
  void validate() const;             // throws Error naming the bad option
};

struct PhotoReport {
  std::string name;
  bool used = false;
  std::string note;      // why not used (no board, dropped), or "does not fit" for an outlier photo
  std::string decoded;   // how the photo was decoded (CalibrationPhoto::decoded)
  int corners = 0;
  double rms_px = 0, worst_px = 0;
  int worst_id = -1;     // tag id / corner index of the worst residual
  double tilt_deg = 0;   // of the board against the image plane
  CameraPose pose;       // board -> camera, when used
  std::vector<Eigen::Vector2d> pixels, residuals;  // per corner, when used: measured, projected - measured
};

struct ParameterReport {
  int index = 0;  // in bundle_adjustment.hpp's order (intrinsic_vector, the covariance)
  std::string name;
  double value = 0, sigma = 0;
  bool fixed = false;
};

struct UncertaintyAt {
  std::string where;
  Eigen::Vector2d pixel;
  double sigma_px = 0;  // RMS displacement of the projection at 1 sigma; NaN if not computable
};

struct CornerOutlier {
  std::string photo;
  int id = 0;
  Eigen::Vector2d pixel;
  double residual_px = 0;
};

struct CrossValidationReport {
  bool done = false;
  std::string why_not;
  int photos_a = 0, photos_b = 0;
  double max_difference_px = 0, rms_difference_px = 0;  // over the image grid
  double predicted_rms_px = 0;  // from the two halves' own uncertainties: sqrt(mean tr(Ca + Cb))
  CameraModel camera_a, camera_b;
};

struct OpenCvReport {
  bool done = false;
  std::string error;
  CameraModel camera;
  double rms_px = 0;
  std::vector<double> sigma;  // in bundle_adjustment.hpp's order (0 where fixed)
};

struct CameraCalibration {
  CameraModel camera;
  IntrinsicsGuess initial;
  BundleResult bundle;
  std::vector<PhotoReport> photos;  // every photo given, in order
  std::vector<ParameterReport> parameters;
  std::vector<UncertaintyAt> uncertainty;  // the coarse map
  double uncertainty_max_px = 0;           // over a 16 x 12 grid
  double coverage = 0;                     // fraction of a 10 x 10 grid of image cells with corners
  double corner_reach = 0;                 // farthest corner from the centre / half-diagonal
  std::vector<CornerOutlier> outliers;
  CrossValidationReport cross_validation;
  OpenCvReport opencv;
  int rounds = 1;                          // corner measurements (2: re-measured with the lens)
};

// Calibrates from corners already measured (photos without a board are reported, not used).
// Throws CalibrationRefused for degenerate sets, Error for bad options.
CameraCalibration calibrate_camera(const std::vector<CalibrationPhoto>& photos, const CameraCalibrationOptions& options);

// From photo files: detects the corners, calibrates, and for tag boards measures the corners
// again with the calibrated lens (edges are straight only once undistorted) and calibrates again.
CameraCalibration calibrate_camera_from_files(const std::vector<std::filesystem::path>& photos, const Board& board,
                                              const CornerDetectionOptions& detection,
                                              const CameraCalibrationOptions& options);

}  // namespace btfkit::calibration
