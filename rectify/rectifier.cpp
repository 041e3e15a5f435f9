// Rectifier (rectify/rectify_image.hpp): one photo's stages (detection and corners, homography,
// refinement, pose, verdict, warp), each failure a verdict of its own.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <set>

#include "core/error.hpp"
#include "rectify/lens_fold.hpp"
#include "rectify/pose.hpp"
#include "rectify/rectify_image.hpp"
#include "rectify/stage_clock.hpp"

namespace btfkit::rectify {
namespace {

using Eigen::Vector2d;
using Clock = std::chrono::steady_clock;

double cross(const Vector2d& o, const Vector2d& a, const Vector2d& b) {
  return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
}

// Convex hull, counter-clockwise (Andrew's monotone chain).
std::vector<Vector2d> hull(std::vector<Vector2d> p) {
  std::sort(p.begin(), p.end(), [](const Vector2d& a, const Vector2d& b) {
    return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
  });
  if (p.size() < 3) return p;
  std::vector<Vector2d> h(2 * p.size());
  size_t k = 0;
  for (size_t i = 0; i < p.size(); ++i) {
    while (k >= 2 && cross(h[k - 2], h[k - 1], p[i]) <= 0) --k;
    h[k++] = p[i];
  }
  for (size_t i = p.size() - 1, t = k + 1; i > 0; --i) {
    while (k >= t && cross(h[k - 2], h[k - 1], p[i - 1]) <= 0) --k;
    h[k++] = p[i - 1];
  }
  h.resize(k - 1);
  return h;
}

double area(const std::vector<Vector2d>& poly) {
  double a = 0;
  for (size_t i = 0; i < poly.size(); ++i) a += cross(Vector2d::Zero(), poly[i], poly[(i + 1) % poly.size()]);
  return 0.5 * a;
}

bool inside(const std::vector<Vector2d>& ccw, const Vector2d& q) {
  if (ccw.size() < 3) return false;
  for (size_t i = 0; i < ccw.size(); ++i)
    if (cross(ccw[i], ccw[(i + 1) % ccw.size()], q) < -1e-9) return false;
  return true;
}

// The refinement of the DLT `H` over `used` (their edge shifts taken out of them when estimated):
// H and `used` stay as they are when it fails, and quality.refinement says so.
void refine(Eigen::Matrix3d& H, std::vector<Correspondence>& used, RectifiedImage& out, const CameraModel* cam,
            const RectifyOptions& o) {
  ImageQuality& q = out.quality;
  q.refinement = "dlt";
  if (!o.refine_homography) return;
  try {
    if (o.refine_corners && o.estimate_edge_shift) {
      // The edge shift comes out of the corners, so that the pose, the residuals and a view's
      // registration all see corners free of it.
      const EdgeShiftFit shifted = refine_homography_and_edge_shift(H, used, cam, o.refine);
      q.refinement = shifted.outcome.describe();
      if (!shifted.outcome.refined) return;
      std::vector<Correspondence> corrected = used;
      for (Correspondence& c : corrected) {
        c.pixel -= shifted.tag_shift_px.at(c.tag_id) * c.edge_shift_px;
        const auto u = try_undistort_pixel(cam, c.pixel);
        if (!u) throw Error("a corner moved by its edge shift lies past the lens model's fold");
        c.pixel_undistorted = *u;
      }
      H = shifted.H;
      used = std::move(corrected);
      out.tag_edge_shift_px = shifted.tag_shift_px;
      std::vector<double> shifts;
      for (const auto& [id, shift] : shifted.tag_shift_px) shifts.push_back(shift);
      std::sort(shifts.begin(), shifts.end());
      q.edge_shift_px = shifts[shifts.size() / 2];
      q.edge_shift_range_px = {shifts.front(), shifts.back()};
    } else {
      RefineOutcome outcome;
      H = refine_homography(H, used, cam, o.refine, &outcome);
      q.refinement = outcome.describe();
    }
  } catch (const std::exception& e) {  // the DLT stands
    q.refinement = "dlt (refinement failed: ";
    q.refinement += e.what();
    q.refinement += ")";
  }
}

}  // namespace

Rectifier::Rectifier(Board board, std::optional<CameraModel> camera, TextureFrame frame, RectifyOptions options)
    : board_(std::move(board)), camera_(std::move(camera)), frame_(frame), options_(options),
      finder_(board_, options_) {
  if (camera_) camera_->validate();
  if (frame_.width() < 1 || frame_.height() < 1) throw Error("texture frame is empty");
}

RectifiedImage Rectifier::rectify(const Image& photo) { return rectify(photo, camera_ ? &*camera_ : nullptr); }

RectifiedImage Rectifier::rectify(const Image& photo, const CameraModel* cam, const Image* valid) {
  RectifiedImage out = measure(photo, cam);
  if (out.quality.accepted) warp(out, photo, out.homography, cam, valid);
  return out;
}

RectifiedImage Rectifier::measure(const Image& photo, const CameraModel* cam) {
  RectifiedImage out;
  ImageQuality& q = out.quality;
  if (cam && !(camera_ && cam == &*camera_)) cam->validate();  // the constructor checked its own
  if (cam && (photo.width != cam->width || photo.height != cam->height)) {
    q.reason = "image is " + std::to_string(photo.width) + "x" + std::to_string(photo.height) +
               " but the camera model is " + std::to_string(cam->width) + "x" +
               std::to_string(cam->height);
    return out;
  }
  BoardCornerFinder::Found found;
  try {
    found = finder_.find(photo, cam);
  } catch (const std::exception& e) {
    q.reason = stage_failure("detection", e.what());
    return out;
  }
  out.times.detect_s = found.detect_s;
  q.tags_detected = found.tags_detected;
  q.rejected_tags = std::move(found.rejected_tags);
  const std::vector<Correspondence>& corr = found.corners;
  auto t = Clock::now();
  auto stop = [&] { out.times.refine_s = found.edges_s + seconds_since(t); };
  const int usable = int(corr.size() / 4);
  auto too_few = [&](int n) {
    q.reason = "only " + std::to_string(n) + " usable tag" + (n == 1 ? "" : "s") + " of " +
               std::to_string(board_.tags.size()) + " (minimum " + std::to_string(options_.min_tags) + ")";
  };
  if (usable < std::max(options_.min_tags, 2)) {
    too_few(usable);
    q.tags_used = usable;
    stop();
    return out;
  }

  // Homography: consensus over tags, normalised DLT, then the refinement in the image.
  std::vector<Correspondence> used;
  Eigen::Matrix3d H;
  try {
    const RobustFit fit = fit_homography_robust(corr, options_.outlier_threshold_px);
    for (int id : fit.outlier_tags) q.rejected_tags.push_back({id, "disagrees with the other tags (mis-identified?)"});
    const std::set<int> inliers(fit.inlier_tags.begin(), fit.inlier_tags.end());
    for (const auto& c : corr)
      if (inliers.count(c.tag_id)) used.push_back(c);
    q.tags_used = int(used.size() / 4);
    if (q.tags_used < options_.min_tags) {
      too_few(q.tags_used);
      stop();
      return out;
    }
    H = fit_homography_dlt(used, &q.condition);
    if (!H.allFinite()) throw Error("the normalised DLT is not finite (degenerate corners?)");
    q.rms_dlt_px = reprojection_rms(H, cam, used);
  } catch (const std::exception& e) {
    q.reason = stage_failure("homography", e.what());
    stop();
    return out;
  }
  refine(H, used, out, cam, options_);
  q.rms_px = reprojection_rms(H, cam, used);
  out.homography = H;
  out.corners = used;
  if (cam && options_.measure_pose) {
    try {
      out.pose = refine_pose(pose_from_homography(H, cam->K()), used, *cam, options_.refine);
      out.pose_rms_px = reprojection_rms(*out.pose, *cam, used);
    } catch (const Error&) {  // a degenerate fit, or Ceres failed: no pose, the record says so (null)
      out.pose.reset();
    }
  }
  stop();

  // Geometry of what was used: does it surround the sample, how much of the board does it span.
  std::vector<Vector2d> used_mm, all_mm;
  for (const auto& c : used) used_mm.push_back(c.board_mm);
  for (const auto& tag : board_.tags) all_mm.insert(all_mm.end(), tag.corners_mm.begin(), tag.corners_mm.end());
  const auto used_hull = hull(used_mm);
  q.coverage = area(used_hull) / area(hull(all_mm));
  const RectMm& s = board_.sample;
  for (const Vector2d& corner : {Vector2d(s.x0, s.y0), Vector2d(s.x1, s.y0), Vector2d(s.x1, s.y1), Vector2d(s.x0, s.y1)})
    if (!inside(used_hull, corner)) {
      q.reason = "the tags used do not surround the sample (extrapolation)";
      return out;
    }
  if (!(q.rms_px <= options_.max_rms_px)) {
    char buf[96];
    std::snprintf(buf, sizeof buf, "corner residual %.3f px exceeds %.3f px", q.rms_px, options_.max_rms_px);
    q.reason = buf;
    return out;
  }
  q.accepted = true;  // so far: the warp decides the rest
  return out;
}

void Rectifier::warp(RectifiedImage& out, const Image& photo, const Eigen::Matrix3d& H, const CameraModel* cam,
                     const Image* valid) {
  ImageQuality& q = out.quality;
  const auto t = Clock::now();
  WarpResult w;
  try {
    w = warp_to_texture(photo, H, cam, frame_, options_.warp, valid);
  } catch (const std::exception& e) {
    out.times.warp_s = seconds_since(t);
    q.reason = stage_failure("warp", e.what());
    q.accepted = false;
    return;
  }
  out.times.warp_s = seconds_since(t);
  q.valid_fraction = w.valid_fraction;
  q.clipped_texels = w.clipped_texels;
  if (w.inside_fraction < options_.min_inside_fraction) {
    char buf[96];
    std::snprintf(buf, sizeof buf, "only %.0f%% of the texture is inside the photo (minimum %.0f%%)",
                  100 * w.inside_fraction, 100 * options_.min_inside_fraction);
    q.reason = buf;
    q.accepted = false;
    return;
  }
  out.texture = std::move(w.texture);
  out.mask = std::move(w.mask);
  q.reason.clear();
  q.accepted = true;
}

}  // namespace btfkit::rectify
