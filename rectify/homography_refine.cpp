// The only translation unit that includes Ceres in rectify/ (it costs ~45 s to compile).
#include <ceres/ceres.h>

#include "core/error.hpp"
#include "rectify/homography.hpp"

namespace btfkit::rectify {
namespace {

// Residual of one board point: its projection through H (8 parameters, H(2,2) = 1) and the lens
// distortion, minus the measured distorted pixel.
struct ReprojectionCost {
  Eigen::Vector2d board, pixel;
  double inv_sigma;
  const CameraModel* camera;

  template <typename T>
  bool operator()(const T* h, T* r) const {
    const T X(board.x()), Y(board.y());
    const T w = h[6] * X + h[7] * Y + T(1);
    T u = (h[0] * X + h[1] * Y + h[2]) / w;
    T v = (h[3] * X + h[4] * Y + h[5]) / w;
    if (camera && !camera->distortion.is_zero()) {
      const Distortion& d = camera->distortion;
      const T x = (u - T(camera->cx)) / T(camera->fx), y = (v - T(camera->cy)) / T(camera->fy);
      const T r2 = x * x + y * y;
      const T radial = T(1) + r2 * (T(d.k1) + r2 * (T(d.k2) + r2 * T(d.k3)));
      const T xd = x * radial + T(2 * d.p1) * x * y + T(d.p2) * (r2 + T(2) * x * x);
      const T yd = y * radial + T(d.p1) * (r2 + T(2) * y * y) + T(2 * d.p2) * x * y;
      u = xd * T(camera->fx) + T(camera->cx);
      v = yd * T(camera->fy) + T(camera->cy);
    }
    r[0] = (u - T(pixel.x())) * T(inv_sigma);
    r[1] = (v - T(pixel.y())) * T(inv_sigma);
    return true;
  }
};

}  // namespace

Eigen::Matrix3d refine_homography(const Eigen::Matrix3d& H0, const std::vector<Correspondence>& c,
                                  const CameraModel* camera, const HomographyRefineOptions& o) {
  if (c.size() < 4) throw Error("homography refinement: needs at least 4 correspondences");
  const Eigen::Matrix3d Hn = H0 / H0(2, 2);
  double h[8] = {Hn(0, 0), Hn(0, 1), Hn(0, 2), Hn(1, 0), Hn(1, 1), Hn(1, 2), Hn(2, 0), Hn(2, 1)};
  ceres::Problem problem;
  for (const auto& k : c) {
    auto* cost = new ceres::AutoDiffCostFunction<ReprojectionCost, 2, 8>(
        new ReprojectionCost{k.board_mm, k.pixel, 1 / k.sigma_px, camera});
    problem.AddResidualBlock(cost, new ceres::HuberLoss(o.huber_sigmas), h);
  }
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_QR;
  options.max_num_iterations = o.max_iterations;
  options.function_tolerance = 1e-14;
  options.parameter_tolerance = 1e-14;
  options.gradient_tolerance = 1e-16;
  options.num_threads = 1;
  options.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  Eigen::Matrix3d H;
  H << h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], 1.0;
  return H;
}

}  // namespace btfkit::rectify
