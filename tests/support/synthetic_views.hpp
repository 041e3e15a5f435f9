#pragma once
// Exact calibration observations without rendering: a known camera, board poses spread over the
// field of view, corners projected through the true model, plus Gaussian noise if asked.
#include <cmath>
#include <random>
#include <vector>

#include <Eigen/Geometry>

#include "calibration/calibration_photo.hpp"
#include "core/camera_model.hpp"

namespace btfkit::test {

inline CameraModel strong_lens_camera() {
  CameraModel c;
  c.width = 1280;
  c.height = 960;
  c.fx = 1510;
  c.fy = 1504;
  c.cx = 646.3;
  c.cy = 471.8;
  c.distortion = {-0.25, 0.08, 0.0, 4e-4, -3e-4};
  return c;
}

struct SyntheticViews {
  std::vector<calibration::CalibrationPhoto> photos;
  std::vector<CameraPose> poses;
};

// `count` photos of a grid of `n` x `n` points (pitch 10 mm), each board tilted by up to
// `tilt_deg` and centred on a point spread over the image, `distance_mm` away.
inline SyntheticViews synthetic_views(const CameraModel& cam, int count, double noise_px, unsigned seed,
                                      double tilt_deg = 35, double spread = 0.8, int n = 12, double distance_mm = 600) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, noise_px);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  SyntheticViews out;
  const double half = 5.0 * (n - 1);
  for (int k = 0; k < count; ++k) {
    // Aim: a point of the image, spread over it; the board centre on that point's ray.
    const double ax = spread * u(rng), ay = spread * u(rng);
    const Eigen::Vector3d aim = cam.unproject({cam.cx + ax * cam.width / 2, cam.cy + ay * cam.height / 2});
    const Eigen::Vector3d centre = distance_mm * aim.normalized();
    const Eigen::Vector3d axis(u(rng), u(rng), 0);
    const double angle = tilt_deg * M_PI / 180 * (0.3 + 0.7 * std::abs(u(rng)));
    CameraPose pose;
    pose.R = Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix() *
             Eigen::AngleAxisd(0.3 * u(rng), Eigen::Vector3d::UnitZ()).toRotationMatrix();
    pose.t = centre - pose.R * Eigen::Vector3d(half, half, 0);
    calibration::CalibrationPhoto p;
    p.name = "photo" + std::to_string(k) + ".png";
    p.width = cam.width;
    p.height = cam.height;
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const Eigen::Vector2d mm(10.0 * i, 10.0 * j);
        const Eigen::Vector2d px = cam.project(pose.R * Eigen::Vector3d(mm.x(), mm.y(), 0) + pose.t);
        if (px.x() < 0 || px.y() < 0 || px.x() > cam.width - 1 || px.y() > cam.height - 1) continue;
        p.corners.push_back({mm, px + Eigen::Vector2d(noise(rng), noise(rng)), j * n + i});
      }
    out.photos.push_back(p);
    out.poses.push_back(pose);
  }
  return out;
}

}  // namespace btfkit::test
