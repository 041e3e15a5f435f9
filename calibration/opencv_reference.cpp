#include "calibration/opencv_reference.hpp"

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

namespace btfkit::calibration {

OpenCvReport opencv_calibrate(const std::vector<const CalibrationPhoto*>& photos, int width, int height,
                              const CameraCalibrationOptions& o) {
  OpenCvReport r;
  std::vector<std::vector<cv::Point3f>> object;
  std::vector<std::vector<cv::Point2f>> image;
  for (const CalibrationPhoto* p : photos) {
    auto& obj = object.emplace_back();
    auto& img = image.emplace_back();
    for (const auto& c : p->corners) {
      obj.emplace_back(float(c.board_mm.x()), float(c.board_mm.y()), 0.0f);
      img.emplace_back(float(c.pixel.x()), float(c.pixel.y()));
    }
  }
  int flags = 0;
  if (o.model == LensModel::OpenCV8) flags |= cv::CALIB_RATIONAL_MODEL;
  if (o.fix_aspect) flags |= cv::CALIB_FIX_ASPECT_RATIO;  // the ratio of the matrix below: 1
  if (o.fix_principal_point) flags |= cv::CALIB_FIX_PRINCIPAL_POINT;  // at the centre
  cv::Mat K = cv::Mat::eye(3, 3, CV_64F), dist, std_intrinsics, std_extrinsics, per_view;
  std::vector<cv::Mat> rvecs, tvecs;
  try {
    r.rms_px = cv::calibrateCamera(object, image, cv::Size(width, height), K, dist, rvecs, tvecs, std_intrinsics,
                                   std_extrinsics, per_view, flags,
                                   cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 200, 1e-15));
  } catch (const cv::Exception& e) {
    r.error = e.what();
    return r;
  }
  r.camera.width = width;
  r.camera.height = height;
  r.camera.fx = K.at<double>(0, 0);
  r.camera.fy = K.at<double>(1, 1);
  r.camera.cx = K.at<double>(0, 2);
  r.camera.cy = K.at<double>(1, 2);
  std::vector<double> d(dist.begin<double>(), dist.end<double>());
  d.resize(d.size() >= 8 ? 8 : 5, 0.0);
  r.camera.distortion = Distortion::from_opencv_order(d.data(), int(d.size()));
  // OpenCV's order is btfkit's for the first 12 entries (fx fy cx cy k1 k2 p1 p2 k3 k4 k5 k6).
  for (int k = 0; k < kIntrinsicCount && k < std_intrinsics.rows; ++k) r.sigma.push_back(std_intrinsics.at<double>(k));
  r.sigma.resize(kIntrinsicCount, 0.0);
  r.done = true;
  return r;
}

}  // namespace btfkit::calibration
