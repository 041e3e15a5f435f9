// The only translation unit of calibration/ that includes Ceres (it costs ~45 s to compile).
#include "calibration/bundle_adjustment.hpp"

#include <cmath>
#include <mutex>

#include <ceres/ceres.h>
#include <ceres/rotation.h>
#include <Eigen/Geometry>

#include "core/error.hpp"

namespace btfkit::calibration {
namespace {

// One corner: board point -> camera (angle-axis + translation) -> normalised -> distorted -> K.
// Intrinsics block: fx, fy, cx, cy (fy replaced by fx * aspect when the aspect is fixed);
// distortion block: OpenCV's order.
struct CornerCost {
  Eigen::Vector2d board, pixel;
  double aspect;  // > 0: fy = aspect * fx
  template <typename T>
  bool operator()(const T* intr, const T* dist, const T* pose, T* r) const {
    const T X[3] = {T(board.x()), T(board.y()), T(0)};
    T P[3];
    ceres::AngleAxisRotatePoint(pose, X, P);
    P[0] += pose[3], P[1] += pose[4], P[2] += pose[5];
    const T x = P[0] / P[2], y = P[1] / P[2];
    T xd, yd;
    distort_normalized(dist, x, y, xd, yd);
    const T fy = aspect > 0 ? intr[0] * T(aspect) : intr[1];
    r[0] = intr[0] * xd + intr[2] - T(pixel.x());
    r[1] = fy * yd + intr[3] - T(pixel.y());
    return true;
  }
};

std::array<double, 6> pose_parameters(const CameraPose& p) {
  const Eigen::AngleAxisd aa(p.R);
  const Eigen::Vector3d w = aa.angle() * aa.axis();
  return {w.x(), w.y(), w.z(), p.t.x(), p.t.y(), p.t.z()};
}

CameraPose pose_from_parameters(const std::array<double, 6>& q) {
  CameraPose p;
  const Eigen::Vector3d w(q[0], q[1], q[2]);
  const double angle = w.norm();
  p.R = angle > 0 ? Eigen::AngleAxisd(angle, w / angle).toRotationMatrix() : Eigen::Matrix3d::Identity();
  p.t = {q[3], q[4], q[5]};
  return p;
}

}  // namespace

const char* intrinsic_name(int index) {
  static const char* names[kIntrinsicCount] = {"fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6"};
  return index >= 0 && index < kIntrinsicCount ? names[index] : "?";
}

Eigen::Matrix<double, kIntrinsicCount, 1> intrinsic_vector(const CameraModel& c) {
  Eigen::Matrix<double, kIntrinsicCount, 1> v;
  const auto d = c.distortion.opencv_order();
  v << c.fx, c.fy, c.cx, c.cy, d[0], d[1], d[2], d[3], d[4], d[5], d[6], d[7];
  return v;
}

Eigen::Vector2d project_with(const Eigen::Matrix<double, kIntrinsicCount, 1>& v, const Eigen::Vector3d& p) {
  double xd, yd;
  distort_normalized(v.data() + 4, p.x() / p.z(), p.y() / p.z(), xd, yd);
  return {v(0) * xd + v(2), v(1) * yd + v(3)};
}

BundleResult bundle_adjust(const std::vector<const CalibrationPhoto*>& photos, const CameraModel& initial,
                           const std::vector<CameraPose>& initial_poses, const BundleOptions& o) {
  if (photos.size() != initial_poses.size()) throw Error("bundle adjustment: one initial pose per photo");
  if (photos.empty()) throw Error("bundle adjustment: no photos");
  double intr[4] = {initial.fx, initial.fy, initial.cx, initial.cy};
  std::array<double, 8> dist = initial.distortion.opencv_order();
  if (o.model == LensModel::OpenCV5) dist[5] = dist[6] = dist[7] = 0;
  const double aspect = o.fix_aspect ? initial.fy / initial.fx : 0;
  std::vector<std::array<double, 6>> poses;
  for (const auto& p : initial_poses) poses.push_back(pose_parameters(p));

  ceres::Problem problem;
  long corners = 0;
  for (size_t i = 0; i < photos.size(); ++i)
    for (const auto& c : photos[i]->corners) {
      auto* cost = new ceres::AutoDiffCostFunction<CornerCost, 2, 4, 8, 6>(new CornerCost{c.board_mm, c.pixel, aspect});
      problem.AddResidualBlock(cost, new ceres::HuberLoss(o.huber_px), intr, dist.data(), poses[i].data());
      ++corners;
    }
  std::vector<int> fixed_intr;
  if (o.fix_aspect) fixed_intr.push_back(1);
  if (o.fix_principal_point) fixed_intr.insert(fixed_intr.end(), {2, 3});
  if (!fixed_intr.empty()) problem.SetManifold(intr, new ceres::SubsetManifold(4, fixed_intr));
  if (o.model == LensModel::OpenCV5) problem.SetManifold(dist.data(), new ceres::SubsetManifold(8, {5, 6, 7}));

  // Ceres reports failed steps (a singular system, when the photos cannot constrain the lens) as
  // glog warnings on stderr; the summary carries them, and the refusals explain them.
  static std::once_flag quiet;
  std::call_once(quiet, [] { FLAGS_minloglevel = google::GLOG_ERROR; });
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_SCHUR;
  options.max_num_iterations = o.max_iterations;
  options.function_tolerance = 1e-15;
  options.gradient_tolerance = 1e-14;
  options.parameter_tolerance = 1e-14;
  options.num_threads = std::max(1, o.threads);
  options.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);

  BundleResult r;
  r.converged = summary.termination_type == ceres::CONVERGENCE && summary.IsSolutionUsable();
  r.iterations = int(summary.iterations.size());
  r.report = summary.BriefReport();
  r.camera = initial;
  r.camera.fx = intr[0];
  r.camera.fy = o.fix_aspect ? intr[0] * aspect : intr[1];
  r.camera.cx = intr[2];
  r.camera.cy = intr[3];
  r.camera.distortion = Distortion::from_opencv_order(dist.data(), 8);
  double sum_sq = 0;
  for (size_t i = 0; i < photos.size(); ++i) {
    r.poses.push_back(pose_from_parameters(poses[i]));
    std::vector<Eigen::Vector2d> res;
    for (const auto& c : photos[i]->corners) {
      double e[2];
      CornerCost{c.board_mm, c.pixel, aspect}(intr, dist.data(), poses[i].data(), e);
      res.emplace_back(e[0], e[1]);
      sum_sq += e[0] * e[0] + e[1] * e[1];
    }
    r.residuals.push_back(std::move(res));
  }
  r.rms_px = std::sqrt(sum_sq / double(corners));
  const int free_intrinsics = 4 - int(fixed_intr.size()) + (o.model == LensModel::OpenCV5 ? 5 : 8);
  const long dof = 2 * corners - free_intrinsics - 6 * long(photos.size());
  r.sigma0_px = dof > 0 ? std::sqrt(sum_sq / double(dof)) : 0;

  // Covariance of the intrinsics, marginal over the poses (the blocks of the inverse of the
  // whole J'J), then scaled by the residual variance.
  ceres::Covariance::Options co;
  co.algorithm_type = ceres::DENSE_SVD;
  co.null_space_rank = -1;  // drop directions below min_reciprocal_condition_number, don't fail
  co.num_threads = options.num_threads;
  ceres::Covariance covariance(co);
  const std::vector<std::pair<const double*, const double*>> blocks = {
      {intr, intr}, {intr, dist.data()}, {dist.data(), dist.data()}};
  if (dof > 0 && covariance.Compute(blocks, &problem)) {
    Eigen::Matrix<double, 4, 4, Eigen::RowMajor> cii;
    Eigen::Matrix<double, 4, 8, Eigen::RowMajor> cid;
    Eigen::Matrix<double, 8, 8, Eigen::RowMajor> cdd;
    covariance.GetCovarianceBlock(intr, intr, cii.data());
    covariance.GetCovarianceBlock(intr, dist.data(), cid.data());
    covariance.GetCovarianceBlock(dist.data(), dist.data(), cdd.data());
    auto& C = r.covariance;
    C.block<4, 4>(0, 0) = cii;
    C.block<4, 8>(0, 4) = cid;
    C.block<8, 4>(4, 0) = cid.transpose();
    C.block<8, 8>(4, 4) = cdd;
    if (o.fix_aspect) {  // fy = aspect * fx exactly
      C.row(1) = aspect * C.row(0);
      C.col(1) = aspect * C.col(0);
    }
    C *= r.sigma0_px * r.sigma0_px;
    r.covariance_ok = C.allFinite();
  }
  return r;
}

}  // namespace btfkit::calibration
