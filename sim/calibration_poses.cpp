#include "sim/calibration_poses.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <Eigen/Geometry>

#include "core/direction.hpp"
#include "core/error.hpp"
#include "sim/random.hpp"

namespace btfkit::sim {
using Eigen::Vector2d;
using Eigen::Vector3d;

namespace {

constexpr double kGoldenFraction = 0.6180339887498949;
constexpr double kGoldenAngleDeg = 137.50776405003785;
constexpr double kMaxViewAngleDeg = 80;  // beyond this a target is seen too obliquely to measure
constexpr int kAttempts = 200;

// Aims in half-image units ([-1, 1]^2, +y down the image).
const Vector2d kAims[9] = {{-1, -1}, {1, 1}, {1, -1}, {-1, 1}, {0, -1}, {1, 0}, {0, 1}, {-1, 0}, {0, 0}};

double max_undistorted_radius(const CameraModel& c) {
  double r = 0;
  for (double x : {-0.5, c.width - 0.5})
    for (double y : {-0.5, c.height - 0.5}) r = std::max(r, c.undistort(c.normalized_from_pixel({x, y})).norm());
  return r;
}

bool outline_inside(const CameraModel& c, const CameraPose& pose, const RectMm& o, double margin, double max_radius) {
  constexpr int kPerEdge = 16;
  const Vector2d corners[4] = {{o.x0, o.y0}, {o.x1, o.y0}, {o.x1, o.y1}, {o.x0, o.y1}};
  for (int e = 0; e < 4; ++e)
    for (int k = 0; k < kPerEdge; ++k) {
      const Vector2d q = corners[e] + (corners[(e + 1) % 4] - corners[e]) * (double(k) / kPerEdge);
      const Vector3d p = pose.R * Vector3d(q.x(), q.y(), 0) + pose.t;
      if (p.z() <= 0) return false;
      const Vector2d n(p.x() / p.z(), p.y() / p.z());
      // Beyond the image's own corners the distortion may fold back into the image.
      if (n.norm() > max_radius) return false;
      const Vector2d px = c.pixel_from_normalized(c.distort(n));
      if (px.x() < margin - 0.5 || px.y() < margin - 0.5 || px.x() > c.width - 0.5 - margin || px.y() > c.height - 0.5 - margin)
        return false;
    }
  return true;
}

}  // namespace

std::array<double, 2> calibration_distance_range(const CameraModel& camera, const RectMm& sheet,
                                                 const CalibrationCaptureConfig& config) {
  if (!config.distance_mm.empty()) return {config.distance_mm[0], config.distance_mm[1]};
  // Square on and centred, the sheet spans `fill` of the image's width or height, whichever first.
  auto at_fill = [&](double fill) {
    return std::max(camera.fx * sheet.width() / (fill * camera.width), camera.fy * sheet.height() / (fill * camera.height));
  };
  return {at_fill(0.8), at_fill(0.4)};
}

bool outline_in_image(const CameraModel& camera, const CameraPose& pose, const RectMm& outline, double margin_px) {
  return outline_inside(camera, pose, outline, margin_px, max_undistorted_radius(camera));
}

std::vector<CameraPose> plan_calibration_poses(const CameraModel& camera, const RectMm& sheet,
                                               const CalibrationCaptureConfig& config) {
  config.validate();
  const auto [near, far] = calibration_distance_range(camera, sheet, config);
  const double max_radius = max_undistorted_radius(camera);
  const Vector3d centre_mm((sheet.x0 + sheet.x1) / 2, (sheet.y0 + sheet.y1) / 2, 0);
  const Vector2d image_centre((camera.width - 1) / 2.0, (camera.height - 1) / 2.0);
  // Square on: board +x along the image's x, board +y up the image, its normal towards the camera.
  Eigen::Matrix3d square_on;
  square_on << 1, 0, 0, 0, -1, 0, 0, 0, -1;
  const double tilt_max = config.tilt_max_deg;

  std::vector<CameraPose> poses;
  for (int k = 0; k < config.photos; ++k) {
    const std::uint64_t photo_key = hash_combine(config.seed, 0xCA1B0000ull + std::uint64_t(k));
    Vector2d aim = kAims[k % 9];
    if (k >= 9)
      for (int a = 0; a < 2; ++a)
        aim[a] = std::clamp(aim[a] + 0.6 * (uniform01(hash_combine(photo_key, 100 + a)) - 0.5), -1.0, 1.0);
    const Vector2d aim_px = image_centre + aim.cwiseProduct(image_centre);
    bool placed = false;
    for (int attempt = 0; attempt < kAttempts && !placed; ++attempt) {
      const std::uint64_t key = hash_combine(photo_key, std::uint64_t(attempt));
      auto u = [&](int i) { return uniform01(hash_combine(key, std::uint64_t(i))); };
      // Distances and tilts follow golden-ratio sequences, so even a few photos span their ranges;
      // a pose drawn again takes them at random.
      const double spread = attempt == 0 ? std::fmod(0.5 + k * kGoldenFraction, 1.0) : u(1);
      const double distance = near + spread * (far - near);
      const double steep = attempt == 0 ? std::fmod(0.2 + k * kGoldenFraction, 1.0) : u(2);
      const double tilt = k % 5 == 4 ? std::min(5.0, tilt_max) * u(2) : tilt_max / 3 + steep * tilt_max * 2 / 3;
      const double axis = deg_to_rad(k * kGoldenAngleDeg + 40 * (u(3) - 0.5));
      const double roll = config.roll_max_deg * (2 * u(4) - 1);
      const Eigen::Matrix3d R =
          Eigen::AngleAxisd(deg_to_rad(tilt), Vector3d(std::cos(axis), std::sin(axis), 0)).toRotationMatrix() * square_on *
          Eigen::AngleAxisd(deg_to_rad(roll), Vector3d::UnitZ()).toRotationMatrix();
      // The sheet's centre on the ray through the image point a fraction s (per axis) of the way
      // from the image centre to the aim.
      auto pose_at = [&](const Vector2d& s) {
        const Vector2d px = image_centre + s.cwiseProduct(aim_px - image_centre);
        const Vector2d n = camera.undistort(camera.normalized_from_pixel(px));
        CameraPose p;
        p.R = R;
        p.t = distance * Vector3d(n.x(), n.y(), 1).normalized() - R * centre_mm;
        return p;
      };
      auto fits = [&](const Vector2d& s) { return outline_inside(camera, pose_at(s), sheet, config.margin_px, max_radius); };
      if (!fits({0, 0})) continue;
      // Towards the aim as far as the sheet fits: along the diagonal, then along each axis in turn,
      // so a sheet that meets one edge of the image slides along it into the corner.
      Vector2d s(0, 0);
      for (const Vector2d& direction : {Vector2d(1, 1), Vector2d(1, 0), Vector2d(0, 1), Vector2d(1, 0)}) {
        const double reach = std::min(direction.x() > 0 ? 1 - s.x() : 1e9, direction.y() > 0 ? 1 - s.y() : 1e9);
        if (fits(s + reach * direction)) {
          s += reach * direction;
          continue;
        }
        double lo = 0, hi = reach;
        for (int it = 0; it < 16; ++it) {
          const double mid = (lo + hi) / 2;
          (fits(s + mid * direction) ? lo : hi) = mid;
        }
        s += lo * direction;
      }
      const CameraPose p = pose_at(s);
      const Vector3d to_camera = -(p.R * centre_mm + p.t).normalized();
      if (p.R.col(2).dot(to_camera) < std::cos(deg_to_rad(kMaxViewAngleDeg))) continue;
      poses.push_back(p);
      placed = true;
    }
    if (!placed) {
      char what[256];
      std::snprintf(what, sizeof what,
                    "calibration: photo %d: the target's sheet (%.0f x %.0f mm) does not fit in the %d x %d image at "
                    "%.0f..%.0f mm; choose larger calibration.distance_mm or a smaller tilt_max_deg",
                    k, sheet.width(), sheet.height(), camera.width, camera.height, near, far);
      throw Error(what);
    }
  }
  return poses;
}

}  // namespace btfkit::sim
