// The only translation unit that includes Ceres in rectify/ (it costs ~45 s to compile).
#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <cmath>
#include <map>
#include <string>

#include "core/error.hpp"
#include "rectify/homography.hpp"
#include "rectify/pose.hpp"

namespace btfkit::rectify {
namespace {

// Normalised image coordinates -> distorted pixel through the whole camera model.
template <typename T>
void normalized_to_pixel(const CameraModel& camera, const T& x, const T& y, T& u, T& v) {
  const auto coefficients = camera.distortion.opencv_order();
  T d[8];
  for (int k = 0; k < 8; ++k) d[k] = T(coefficients[size_t(k)]);
  T xd, yd;
  distort_normalized(d, x, y, xd, yd);
  u = xd * T(camera.fx) + T(camera.cx);
  v = yd * T(camera.fy) + T(camera.cy);
}

// Residual of one board point: its projection through H (8 parameters, H(2,2) = 1) and the lens
// distortion, moved by the edge shift (1 parameter), minus the measured distorted pixel.
struct ReprojectionCost {
  Eigen::Vector2d board, pixel, edge_shift;
  double inv_sigma;
  const CameraModel* camera;

  template <typename T>
  bool operator()(const T* h, const T* shift, T* r) const {
    const T X(board.x()), Y(board.y());
    const T w = h[6] * X + h[7] * Y + T(1);
    T u = (h[0] * X + h[1] * Y + h[2]) / w;
    T v = (h[3] * X + h[4] * Y + h[5]) / w;
    if (camera && !camera->distortion.is_zero())
      normalized_to_pixel(*camera, (u - T(camera->cx)) / T(camera->fx), (v - T(camera->cy)) / T(camera->fy), u, v);
    r[0] = (u + shift[0] * T(edge_shift.x()) - T(pixel.x())) * T(inv_sigma);
    r[1] = (v + shift[0] * T(edge_shift.y()) - T(pixel.y())) * T(inv_sigma);
    return true;
  }
};

// Residual of one board point through a pose (angle-axis a[0..2], translation a[3..5]) and the
// whole camera model, minus the measured distorted pixel.
struct PoseReprojectionCost {
  Eigen::Vector2d board, pixel;
  double inv_sigma;
  const CameraModel* camera;

  template <typename T>
  bool operator()(const T* a, T* r) const {
    const T X[3] = {T(board.x()), T(board.y()), T(0)};
    T P[3];
    ceres::AngleAxisRotatePoint(a, X, P);
    for (int k = 0; k < 3; ++k) P[k] += a[3 + k];
    T u, v;
    normalized_to_pixel(*camera, P[0] / P[2], P[1] / P[2], u, v);
    r[0] = (u - T(pixel.x())) * T(inv_sigma);
    r[1] = (v - T(pixel.y())) * T(inv_sigma);
    return true;
  }
};

ceres::Solver::Options solver_options(int max_iterations) {
  ceres::Solver::Options options;
  // Small, well-conditioned problems (whitened residuals, at most a few dozen parameters): the
  // normal equations are exact enough and several times faster than QR.
  options.linear_solver_type = ceres::DENSE_NORMAL_CHOLESKY;
  options.max_num_iterations = max_iterations;
  options.function_tolerance = 1e-14;
  options.parameter_tolerance = 1e-14;
  options.gradient_tolerance = 1e-16;
  options.num_threads = 1;
  options.logging_type = ceres::SILENT;
  return options;
}

// Why Ceres' answer cannot be used (empty: it can). Ceres reports most failures itself (a
// residual it could not evaluate, options it refused); a non-finite or higher final cost, or a
// non-finite parameter, are caught here too.
std::string failure_of(const ceres::Solver::Summary& s, const double* parameters, int n) {
  if (!s.IsSolutionUsable())
    return s.message.empty() ? std::string(ceres::TerminationTypeToString(s.termination_type)) : s.message;
  if (!std::isfinite(s.final_cost)) return "the final cost is not finite";
  if (!(s.final_cost <= s.initial_cost)) return "the final cost is above the initial cost";
  for (int k = 0; k < n; ++k)
    if (!std::isfinite(parameters[k])) return "the solution is not finite";
  return "";
}

}  // namespace

std::string RefineOutcome::describe() const {
  if (refined) return "ceres";
  std::string s = "dlt (ceres failed: ";
  s += failure;
  s += ")";
  return s;
}

CameraPose refine_pose(const CameraPose& initial, const std::vector<Correspondence>& c, const CameraModel& camera,
                       const HomographyRefineOptions& o, bool* converged) {
  if (c.size() < 4) throw Error("pose refinement: needs at least 4 correspondences, got " + std::to_string(c.size()));
  double a[6];
  const Eigen::Matrix<double, 3, 3, Eigen::RowMajor> R0 = initial.R;
  ceres::RotationMatrixToAngleAxis(ceres::RowMajorAdapter3x3(R0.data()), a);
  for (int k = 0; k < 3; ++k) a[3 + k] = initial.t[k];
  ceres::Problem problem;
  for (const auto& k : c) {
    auto* cost = new ceres::AutoDiffCostFunction<PoseReprojectionCost, 2, 6>(
        new PoseReprojectionCost{k.board_mm, k.pixel, 1 / k.sigma_px, &camera});
    problem.AddResidualBlock(cost, new ceres::HuberLoss(o.huber_sigmas), a);
  }
  ceres::Solver::Summary summary;
  ceres::Solve(solver_options(o.max_iterations), &problem, &summary);
  if (converged) *converged = summary.termination_type == ceres::CONVERGENCE;
  if (const std::string failure = failure_of(summary, a, 6); !failure.empty())
    throw Error("pose refinement: ceres failed: " + failure);
  Eigen::Matrix<double, 3, 3, Eigen::RowMajor> R;
  ceres::AngleAxisToRotationMatrix(a, ceres::RowMajorAdapter3x3(R.data()));
  CameraPose p;
  p.R = R;
  p.t = Eigen::Vector3d(a[3], a[4], a[5]);
  return p;
}

namespace {

// The homography refinement, with one edge shift per tag as unknowns or all held at 0.
EdgeShiftFit refine(const Eigen::Matrix3d& H0, const std::vector<Correspondence>& c, const CameraModel* camera,
                    const HomographyRefineOptions& o, bool estimate_shifts) {
  if (c.size() < 4) throw Error("homography refinement: needs at least 4 correspondences");
  const Eigen::Matrix3d Hn = H0 / H0(2, 2);
  double h[8] = {Hn(0, 0), Hn(0, 1), Hn(0, 2), Hn(1, 0), Hn(1, 1), Hn(1, 2), Hn(2, 0), Hn(2, 1)};
  EdgeShiftFit fit;
  ceres::Problem problem;
  for (const auto& k : c) {
    auto* cost = new ceres::AutoDiffCostFunction<ReprojectionCost, 2, 8, 1>(
        new ReprojectionCost{k.board_mm, k.pixel, k.edge_shift_px, 1 / k.sigma_px, camera});
    double* shift = &fit.tag_shift_px[k.tag_id];  // std::map: the address stays
    problem.AddResidualBlock(cost, new ceres::HuberLoss(o.huber_sigmas), h, shift);
  }
  if (!estimate_shifts)
    for (auto& [id, shift] : fit.tag_shift_px) problem.SetParameterBlockConstant(&shift);
  ceres::Solver::Summary summary;
  ceres::Solve(solver_options(o.max_iterations), &problem, &summary);
  std::string failure = failure_of(summary, h, 8);
  for (const auto& [id, shift] : fit.tag_shift_px)
    if (failure.empty() && !std::isfinite(shift)) failure = "the solution is not finite";
  if (!failure.empty()) {  // the start is kept, with no shifts
    fit.H = H0;
    for (auto& [id, shift] : fit.tag_shift_px) shift = 0;
    fit.outcome.failure = failure;
    return fit;
  }
  fit.H << h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], 1.0;
  fit.outcome.refined = true;
  return fit;
}

}  // namespace

Eigen::Matrix3d refine_homography(const Eigen::Matrix3d& H0, const std::vector<Correspondence>& c,
                                  const CameraModel* camera, const HomographyRefineOptions& o, RefineOutcome* outcome) {
  EdgeShiftFit fit = refine(H0, c, camera, o, false);
  if (outcome) *outcome = fit.outcome;
  return fit.H;
}

EdgeShiftFit refine_homography_and_edge_shift(const Eigen::Matrix3d& H0, const std::vector<Correspondence>& c,
                                              const CameraModel* camera, const HomographyRefineOptions& o) {
  return refine(H0, c, camera, o, true);
}

}  // namespace btfkit::rectify
