#include "rectify/homography.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include <Eigen/Dense>

#include "core/error.hpp"
#include "rectify/edge_refine.hpp"

namespace btfkit::rectify {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector2d;

// Similarity taking points to zero mean and mean distance sqrt(2).
Matrix3d normaliser(const std::vector<Vector2d>& p) {
  Vector2d mean = Vector2d::Zero();
  for (const auto& q : p) mean += q;
  mean /= double(p.size());
  double d = 0;
  for (const auto& q : p) d += (q - mean).norm();
  d /= double(p.size());
  const double s = d > 0 ? std::sqrt(2.0) / d : 1.0;
  Matrix3d T;
  T << s, 0, -s * mean.x(), 0, s, -s * mean.y(), 0, 0, 1;
  return T;
}

Vector2d apply(const Matrix3d& H, const Vector2d& p) { return apply_homography(H, p); }

}  // namespace

Vector2d apply_homography(const Matrix3d& H, const Vector2d& p) {
  const Eigen::Vector3d q = H * Eigen::Vector3d(p.x(), p.y(), 1);
  return q.head<2>() / q.z();
}

Matrix3d fit_homography_dlt(const std::vector<Correspondence>& c, double* condition) {
  if (c.size() < 4) throw Error("homography: needs at least 4 correspondences, got " + std::to_string(c.size()));
  std::vector<Vector2d> from, to;
  for (const auto& k : c) from.push_back(k.board_mm), to.push_back(k.pixel_undistorted);
  return homography_dlt(from, to, condition);
}

Matrix3d homography_dlt(const std::vector<Vector2d>& from, const std::vector<Vector2d>& to, double* condition) {
  if (from.size() < 4 || to.size() != from.size())
    throw Error("homography: needs at least 4 point pairs, got " + std::to_string(std::min(from.size(), to.size())));
  const Matrix3d Tf = normaliser(from), Tt = normaliser(to);
  Eigen::MatrixXd A(2 * from.size(), 9);
  for (size_t k = 0; k < from.size(); ++k) {
    const Vector2d x = apply(Tf, from[k]), y = apply(Tt, to[k]);
    A.row(long(2 * k)) << x.x(), x.y(), 1, 0, 0, 0, -y.x() * x.x(), -y.x() * x.y(), -y.x();
    A.row(long(2 * k + 1)) << 0, 0, 0, x.x(), x.y(), 1, -y.y() * x.x(), -y.y() * x.y(), -y.y();
  }
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(A, Eigen::ComputeFullV);
  const Eigen::VectorXd h = svd.matrixV().col(8);
  Matrix3d Hn;
  Hn << h(0), h(1), h(2), h(3), h(4), h(5), h(6), h(7), h(8);
  Matrix3d H = Tt.inverse() * Hn * Tf;
  if (condition) {
    const auto& sv = svd.singularValues();
    *condition = sv(7) > 0 ? sv(0) / sv(7) : INFINITY;
  }
  return H / H(2, 2);
}

RobustFit fit_homography_robust(const std::vector<Correspondence>& c, double threshold_px) {
  std::map<int, std::vector<Correspondence>> by_tag;
  for (const auto& k : c) by_tag[k.tag_id].push_back(k);
  std::vector<int> ids;
  for (const auto& [id, _] : by_tag) ids.push_back(id);
  auto agreeing = [&](const Matrix3d& H) {
    std::vector<int> in;
    for (int id : ids) {
      bool ok = true;
      for (const auto& k : by_tag[id]) ok = ok && (apply(H, k.board_mm) - k.pixel_undistorted).norm() <= threshold_px;
      if (ok) in.push_back(id);
    }
    return in;
  };
  auto points_of = [&](const std::vector<int>& tags) {
    std::vector<Correspondence> pts;
    for (int id : tags) pts.insert(pts.end(), by_tag[id].begin(), by_tag[id].end());
    return pts;
  };
  RobustFit best;
  if (ids.size() <= 2) {
    best.H = fit_homography_dlt(c);
    best.inlier_tags = ids;
    return best;
  }
  // Pairs of tags, spread over the list when there are more than we try.
  std::vector<std::pair<size_t, size_t>> pairs;
  for (size_t i = 0; i < ids.size(); ++i)
    for (size_t j = i + 1; j < ids.size(); ++j) pairs.push_back({i, j});
  const size_t tries = std::min<size_t>(pairs.size(), 300);
  for (size_t t = 0; t < tries; ++t) {
    const auto& [i, j] = pairs[t * pairs.size() / tries];
    const auto pts = points_of({ids[i], ids[j]});
    if (pts.size() < 8) continue;
    const auto in = agreeing(fit_homography_dlt(pts));
    if (in.size() > best.inlier_tags.size()) {
      best.inlier_tags = in;
      if (in.size() == ids.size()) break;  // everyone agrees
    }
  }
  if (best.inlier_tags.size() < 2) best.inlier_tags = ids;  // no consensus: keep all, let the caller judge
  best.H = fit_homography_dlt(points_of(best.inlier_tags));
  best.inlier_tags = agreeing(best.H);
  if (best.inlier_tags.size() >= 2) best.H = fit_homography_dlt(points_of(best.inlier_tags));
  const std::set<int> in(best.inlier_tags.begin(), best.inlier_tags.end());
  for (int id : ids)
    if (!in.count(id)) best.outlier_tags.push_back(id);
  return best;
}

Vector2d project_board_point(const Matrix3d& H, const CameraModel* camera, const Vector2d& mm) {
  return distort_pixel(camera, apply(H, mm));
}

double reprojection_rms(const Matrix3d& H, const CameraModel* camera, const std::vector<Correspondence>& c) {
  double sq = 0;
  for (const auto& k : c) sq += (project_board_point(H, camera, k.board_mm) - k.pixel).squaredNorm();
  return c.empty() ? 0 : std::sqrt(sq / double(c.size()));
}

}  // namespace btfkit::rectify
