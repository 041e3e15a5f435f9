#include "calibration/camera_calibration.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <set>

#include "calibration/opencv_reference.hpp"
#include "core/direction.hpp"
#include "core/parallel.hpp"
#include "core/statistics.hpp"
#include "rectify/homography.hpp"
#include "rectify/pose.hpp"

namespace btfkit::calibration {
namespace fs = std::filesystem;
namespace {

std::string fixed(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

// Angle between the board's plane and the image plane.
double tilt_deg(const CameraPose& p) { return rad_to_deg(std::acos(std::min(1.0, std::abs(p.R(2, 2))))); }

struct Solve {
  IntrinsicsGuess guess;
  std::vector<CameraPose> initial_poses;
  BundleResult bundle;
};

const char* kTiltAdvice = "tilt the board by 20 to 45 degrees about different axes (the focal length cannot be told "
                          "from the distance in photos of a board facing the camera)";

// Homographies -> Zhang -> poses -> bundle adjustment, on one subset of the photos.
Solve solve(const std::vector<const CalibrationPhoto*>& used, int width, int height, const CameraCalibrationOptions& o) {
  Solve s;
  std::vector<Eigen::Matrix3d> H;
  for (const CalibrationPhoto* p : used) {
    std::vector<rectify::Correspondence> c;
    for (const auto& k : p->corners) c.push_back({k.board_mm, k.pixel, k.pixel, k.id, 1.0});
    H.push_back(rectify::fit_homography_dlt(c));
  }
  const auto guess = guess_intrinsics(H, width, height, o.fix_aspect, o.fix_principal_point);
  if (!guess)
    throw CalibrationRefused("no focal length fits the photos' homographies: the boards are all nearly fronto-parallel; " +
                             std::string(kTiltAdvice));
  s.guess = *guess;
  CameraModel initial;
  initial.width = width;
  initial.height = height;
  initial.fx = guess->fx, initial.fy = guess->fy, initial.cx = guess->cx, initial.cy = guess->cy;
  for (const auto& h : H) s.initial_poses.push_back(rectify::pose_from_homography(h, initial.K()));
  BundleOptions b;
  b.model = o.model;
  b.fix_aspect = o.fix_aspect;
  b.fix_principal_point = o.fix_principal_point;
  b.huber_px = o.huber_px;
  b.threads = resolve_thread_count(o.threads);
  s.bundle = bundle_adjust(used, initial, s.initial_poses, b);
  if (!s.bundle.camera.fx || !std::isfinite(s.bundle.rms_px))
    throw CalibrationRefused("the bundle adjustment found no usable solution (" + s.bundle.report + ")");
  return s;
}

bool dropped(const std::vector<std::string>& drop, const CalibrationPhoto& p, size_t index) {
  for (const auto& d : drop)
    if (d == p.name || d == fs::path(p.name).filename().string() || d == std::to_string(index)) return true;
  return false;
}

// Mean of tr(C) over the grid: the squared RMS projection uncertainty.
double mean_trace(const CameraModel& camera, const Eigen::Matrix<double, kIntrinsicCount, kIntrinsicCount>& C,
                  const std::vector<Eigen::Vector2d>& grid) {
  double sum = 0;
  int n = 0;
  for (const auto& q : grid) {
    const double t = projection_covariance(camera, C, q).trace();
    if (std::isfinite(t)) sum += t, ++n;
  }
  return n ? sum / n : NAN;
}

}  // namespace

void CameraCalibrationOptions::validate() const {
  if (min_photos < 3) throw Error("calibration: min_photos must be at least 3");
  if (!(huber_px > 0)) throw Error("calibration: huber_px must be positive");
  if (!(min_tilt_deg >= 0 && min_tilt_deg < 60)) throw Error("calibration: min_tilt_deg must be in [0, 60)");
  if (!(min_corner_reach >= 0 && min_corner_reach <= 1)) throw Error("calibration: min_corner_reach must be in [0, 1]");
  if (!(outlier_px > 0 && photo_outlier_factor > 1 && photo_outlier_floor_px >= 0))
    throw Error("calibration: outlier_px must be positive, photo_outlier_factor above 1, photo_outlier_floor_px >= 0");
}

CameraCalibration calibrate_camera(const std::vector<CalibrationPhoto>& photos, const CameraCalibrationOptions& o) {
  o.validate();
  CameraCalibration out;
  std::vector<const CalibrationPhoto*> used;
  std::vector<size_t> used_index;
  int width = 0, height = 0;
  std::set<std::string> drops_matched;
  for (size_t i = 0; i < photos.size(); ++i) {
    const CalibrationPhoto& p = photos[i];
    PhotoReport r;
    r.name = p.name;
    r.decoded = p.decoded;
    r.corners = int(p.corners.size());
    if (!p.usable()) {
      r.note = p.problem.empty() ? "too few corners" : p.problem;
    } else if (dropped(o.drop, p, i)) {
      r.note = "dropped (--drop)";
    } else if (width && (p.width != width || p.height != height)) {
      throw Error("calibration: " + p.name + " is " + std::to_string(p.width) + "x" + std::to_string(p.height) +
                  " but the first photo is " + std::to_string(width) + "x" + std::to_string(height) +
                  " (one camera, one image size)");
    } else {
      width = p.width, height = p.height;
      r.used = true;
      used.push_back(&p);
      used_index.push_back(i);
    }
    out.photos.push_back(r);
  }
  for (const auto& d : o.drop) {
    bool found = false;
    for (size_t i = 0; i < photos.size(); ++i) found = found || dropped({d}, photos[i], i);
    if (!found) throw Error("calibration: --drop " + d + ": no such photo");
  }
  if (int(used.size()) < o.min_photos) {
    std::string why = "only " + std::to_string(used.size()) + " usable photo" + (used.size() == 1 ? "" : "s") + " of " +
                      std::to_string(photos.size()) + " (at least " + std::to_string(o.min_photos) + " needed)";
    for (const auto& r : out.photos)
      if (!r.used) {
        why += "; " + fs::path(r.name).filename().string() + ": " + r.note;
        break;
      }
    throw CalibrationRefused(why);
  }

  // Where the corners are: distortion is measured only where corners were seen.
  {
    const int cells = 10;
    std::vector<char> hit(size_t(cells * cells), 0);
    const Eigen::Vector2d centre((width - 1) / 2.0, (height - 1) / 2.0);
    const double half_diagonal = centre.norm();
    for (const CalibrationPhoto* p : used)
      for (const auto& c : p->corners) {
        const int i = std::clamp(int(c.pixel.x() / width * cells), 0, cells - 1);
        const int j = std::clamp(int(c.pixel.y() / height * cells), 0, cells - 1);
        hit[size_t(j * cells + i)] = 1;
        out.corner_reach = std::max(out.corner_reach, (c.pixel - centre).norm() / half_diagonal);
      }
    out.coverage = double(std::count(hit.begin(), hit.end(), 1)) / double(hit.size());
    if (out.corner_reach < o.min_corner_reach && !o.allow_small_coverage)
      throw CalibrationRefused(
          "the corners cover only the image centre (" + fixed(100 * out.coverage, 0) + "% of the image's cells; the farthest corner is " +
          fixed(100 * out.corner_reach, 0) + "% of the way to the image corners, at least " + fixed(100 * o.min_corner_reach, 0) +
          "% needed): the distortion at the edges cannot be measured; take photos with the board near the edges and "
          "corners of the image (or --allow-small-coverage)");
  }

  Solve s = solve(used, width, height, o);
  double initial_tilt = 0, final_tilt = 0;
  for (const auto& p : s.initial_poses) initial_tilt = std::max(initial_tilt, tilt_deg(p));
  for (const auto& p : s.bundle.poses) final_tilt = std::max(final_tilt, tilt_deg(p));
  if (std::max(initial_tilt, final_tilt) < o.min_tilt_deg)
    throw CalibrationRefused("all " + std::to_string(used.size()) + " photos are nearly fronto-parallel (largest tilt " +
                             fixed(std::max(initial_tilt, final_tilt), 1) + " degrees, at least " +
                             fixed(o.min_tilt_deg, 0) + " needed): " + kTiltAdvice);
  out.initial = s.guess;
  out.bundle = s.bundle;
  out.camera = s.bundle.camera;
  const BundleResult& b = out.bundle;

  // Per photo, and the corners that do not fit.
  std::vector<double> photo_rms;
  const double outlier_limit = std::max(o.outlier_px, 5 * b.sigma0_px);
  for (size_t k = 0; k < used.size(); ++k) {
    PhotoReport& r = out.photos[used_index[k]];
    double sq = 0;
    for (size_t c = 0; c < b.residuals[k].size(); ++c) {
      const double e = b.residuals[k][c].norm();
      sq += e * e;
      if (e > r.worst_px) r.worst_px = e, r.worst_id = used[k]->corners[c].id;
      if (e > outlier_limit) out.outliers.push_back({r.name, used[k]->corners[c].id, used[k]->corners[c].pixel, e});
    }
    r.rms_px = std::sqrt(sq / double(b.residuals[k].size()));
    for (const auto& c : used[k]->corners) r.pixels.push_back(c.pixel);
    r.residuals = b.residuals[k];
    r.pose = b.poses[k];
    r.tilt_deg = tilt_deg(b.poses[k]);
    photo_rms.push_back(r.rms_px);
  }
  const double median_rms = upper_median(photo_rms, 0.0);
  for (size_t k = 0; k < used.size(); ++k) {
    PhotoReport& r = out.photos[used_index[k]];
    if (r.rms_px > o.photo_outlier_factor * median_rms && r.rms_px > o.photo_outlier_floor_px)
      r.note = "does not fit (RMS " + fixed(r.rms_px, 3) + " px against a median of " + fixed(median_rms, 3) +
               " px): check it, or leave it out with --drop " + fs::path(r.name).filename().string();
  }

  // Parameters with their 1-sigma.
  const auto v = intrinsic_vector(out.camera);
  for (int k = 0; k < kIntrinsicCount; ++k) {
    if (k >= 9 && o.model == LensModel::OpenCV5) continue;  // not part of the model
    const bool is_fixed = (k == 1 && o.fix_aspect) || ((k == 2 || k == 3) && o.fix_principal_point);
    out.parameters.push_back({k, intrinsic_name(k), v(k),
                              b.covariance_ok ? std::sqrt(std::max(0.0, b.covariance(k, k))) : NAN, is_fixed});
  }
  for (const auto& [where, px] : coarse_image_points(width, height)) {
    const double t = b.covariance_ok ? projection_covariance(out.camera, b.covariance, px).trace() : NAN;
    out.uncertainty.push_back({where, px, std::sqrt(t)});
  }
  const auto grid = image_grid(width, height);
  if (b.covariance_ok)
    for (const auto& q : grid) {
      const double t = projection_covariance(out.camera, b.covariance, q).trace();
      if (std::isfinite(t)) out.uncertainty_max_px = std::max(out.uncertainty_max_px, std::sqrt(t));
    }

  // Cross-validation: every other photo in each half, so both see the whole range of poses.
  CrossValidationReport& cv = out.cross_validation;
  if (!o.cross_validate) {
    cv.why_not = "not asked for";
  } else if (used.size() < 6) {
    cv.why_not = "needs at least 6 photos (3 per half)";
  } else {
    std::vector<const CalibrationPhoto*> half[2];
    for (size_t k = 0; k < used.size(); ++k) half[k % 2].push_back(used[k]);
    try {
      const Solve a = solve(half[0], width, height, o), c = solve(half[1], width, height, o);
      cv.camera_a = a.bundle.camera;
      cv.camera_b = c.bundle.camera;
      cv.photos_a = int(half[0].size());
      cv.photos_b = int(half[1].size());
      double sq = 0;
      int n = 0;
      for (const auto& q : grid) {
        const double d = projection_difference(cv.camera_a, cv.camera_b, q);
        if (!std::isfinite(d)) continue;
        cv.max_difference_px = std::max(cv.max_difference_px, d);
        sq += d * d, ++n;
      }
      cv.rms_difference_px = n ? std::sqrt(sq / n) : NAN;
      cv.predicted_rms_px = a.bundle.covariance_ok && c.bundle.covariance_ok
                                ? std::sqrt(mean_trace(cv.camera_a, a.bundle.covariance, grid) +
                                            mean_trace(cv.camera_b, c.bundle.covariance, grid))
                                : NAN;
      cv.done = true;
    } catch (const CalibrationRefused& e) {
      cv.why_not = std::string("a half cannot be calibrated alone: ") + e.what();
    }
  }
  if (o.opencv_reference) out.opencv = opencv_calibrate(used, width, height, o);
  return out;
}

CameraCalibration calibrate_camera_from_files(const std::vector<fs::path>& files, const Board& board,
                                              const CornerDetectionOptions& detection,
                                              const CameraCalibrationOptions& options) {
  options.validate();
  std::vector<CalibrationPhoto> photos = detect_calibration_corners(files, board, detection);
  CameraCalibration first = calibrate_camera(photos, options);
  // Edges are straight lines only in the undistorted image: measure them again through the lens
  // just found, and solve again.
  photos = detect_calibration_corners(files, board, detection, &first.camera, &photos);
  CameraCalibration second = calibrate_camera(photos, options);
  second.rounds = 2;
  return second;
}

}  // namespace btfkit::calibration
