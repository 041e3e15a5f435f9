#pragma once
// The plane-to-image homography from board correspondences: normalised DLT, a tag-level
// consensus that drops wrongly identified tags, and a Ceres refinement of the one-sided
// reprojection error in the (distorted) image. The board's coordinates are exact, so all the
// error is in the image, where it is measured.
#include <map>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "core/camera_model.hpp"

namespace btfkit::rectify {

struct Correspondence {
  Eigen::Vector2d board_mm;           // exact, sample frame (z = 0)
  Eigen::Vector2d pixel;              // measured, distorted pixels
  Eigen::Vector2d pixel_undistorted;  // the same, undistorted (equal without a camera model)
  int tag_id = 0;
  double sigma_px = 1;  // expected measurement error: scales the robust loss per point
  // How `pixel` moves when every border edge of its tag lies 1 px further out
  // (RefinedTag::edge_shift_px); zero where the corners were not edge-refined.
  Eigen::Vector2d edge_shift_px = Eigen::Vector2d::Zero();
};

// Normalised DLT (Hartley) from point pairs, `to` ~ H `from`, H(2,2) = 1: the one DLT in rectify/
// (a tag's square to its quad in the edge refinement too). `condition`, if given, receives the
// ratio of the largest to the second-smallest singular value of the normalised design matrix
// (large = badly conditioned, e.g. nearly collinear points). Throws btfkit::Error with fewer than
// 4 pairs.
Eigen::Matrix3d homography_dlt(const std::vector<Eigen::Vector2d>& from, const std::vector<Eigen::Vector2d>& to,
                               double* condition = nullptr);
// The same for correspondences: board mm -> undistorted pixels.
Eigen::Matrix3d fit_homography_dlt(const std::vector<Correspondence>& c, double* condition = nullptr);
// H applied to a point (the homogeneous division included).
Eigen::Vector2d apply_homography(const Eigen::Matrix3d& H, const Eigen::Vector2d& p);

struct RobustFit {
  Eigen::Matrix3d H = Eigen::Matrix3d::Identity();
  std::vector<int> inlier_tags, outlier_tags;
};
// Consensus over tags: every pair of tags (up to 300 pairs) proposes a homography; the one that
// most tags agree with (all four corners within `threshold_px`) wins and is refitted on them.
RobustFit fit_homography_robust(const std::vector<Correspondence>& c, double threshold_px);

// Board point -> distorted pixel through H and the camera's distortion (none without a camera).
Eigen::Vector2d project_board_point(const Eigen::Matrix3d& H, const CameraModel* camera,
                                    const Eigen::Vector2d& mm);
// RMS over correspondences of |project(X) - pixel| in distorted pixels.
double reprojection_rms(const Eigen::Matrix3d& H, const CameraModel* camera,
                        const std::vector<Correspondence>& c);

struct HomographyRefineOptions {
  double huber_sigmas = 3;  // robust loss scale, in standard deviations of each measurement
  int max_iterations = 50;  // passed to Ceres as it is (a negative count is refused by Ceres: the
                            // refinement then fails and its start is kept)
};

// How a refinement went. Ceres' answer is taken only when its summary says the solution is
// usable, its final cost is finite and no higher than its initial cost, and every parameter is
// finite; otherwise the start (the DLT) is kept and `failure` says why (Ceres' message, or what
// was wrong with its answer).
struct RefineOutcome {
  bool refined = false;
  std::string failure;  // empty when refined
  // For a record: "ceres", or "dlt (ceres failed: <failure>)".
  std::string describe() const;
};

// Ceres (Levenberg-Marquardt, automatic derivatives): minimises the robust sum of squared,
// whitened distances in the distorted image. Returns H with H(2,2) = 1, or H itself when the
// refinement failed (`outcome`, if given, says which).
Eigen::Matrix3d refine_homography(const Eigen::Matrix3d& H, const std::vector<Correspondence>& c,
                                  const CameraModel* camera, const HomographyRefineOptions& o = {},
                                  RefineOutcome* outcome = nullptr);

// refine_homography with one more unknown per tag: the signed distance by which its measured
// border edges lie outside the true ones (px, positive outward). A tone curve that the decoding
// did not undo moves every dark-to-light edge towards one side, by an amount that depends on the
// edge's blur and levels (so on the light and the depth across a tilted board, hence per tag);
// that grows or shrinks each tag about its own centre, which a homography cannot absorb, so with
// two or more tags the shifts are separable from H. A corner's residual is
// project(X) + shift(tag) * edge_shift_px - pixel.
// When the refinement fails, H is the start and every tag's shift 0.
struct EdgeShiftFit {
  Eigen::Matrix3d H = Eigen::Matrix3d::Identity();
  std::map<int, double> tag_shift_px;  // by tag id
  RefineOutcome outcome;
};
EdgeShiftFit refine_homography_and_edge_shift(const Eigen::Matrix3d& H, const std::vector<Correspondence>& c,
                                              const CameraModel* camera, const HomographyRefineOptions& o = {});

}  // namespace btfkit::rectify
