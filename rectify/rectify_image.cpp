#include "rectify/rectify_image.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <set>

#include "core/error.hpp"
#include "core/parallel.hpp"
#include "rectify/pose.hpp"

namespace btfkit::rectify {
namespace {

using Eigen::Vector2d;
using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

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

}  // namespace

float luminance_at(const Image& photo, size_t pixel) {
  const float* p = &photo.pixels[pixel * size_t(photo.channels)];
  return photo.channels >= 3 ? 0.2126f * p[0] + 0.7152f * p[1] + 0.0722f * p[2] : p[0];
}

GreyU8 detector_input(const Image& photo, int threads, int step) {
  return detector_input(photo, threads, step, {0, 0, photo.width, photo.height});
}

GreyU8 detector_input(const Image& photo, int threads, int step, const PixelBox& box) {
  if (photo.width < kMinPhotoSide || photo.height < kMinPhotoSide)
    throw Error("the image is " + std::to_string(photo.width) + "x" + std::to_string(photo.height) +
                " pixels: too small to measure (the minimum is " + std::to_string(kMinPhotoSide) + "x" +
                std::to_string(kMinPhotoSide) + ")");
  step = std::max(1, step);
  if (!(box.x0 >= 0 && box.y0 >= 0 && box.width > 0 && box.height > 0 && box.x0 + box.width <= photo.width &&
        box.y0 + box.height <= photo.height))
    throw Error("detector input: the region is not inside the photo");
  GreyU8 out;
  out.width = (box.width + step - 1) / step;
  out.height = (box.height + step - 1) / step;
  // Luminance of the sampled pixels (one pass over the region), then the 99.9th percentile of a
  // sparse subset of them sets the scale: a few specular or hot pixels do not.
  std::vector<float> lum(size_t(out.width) * out.height);
  parallel_for(size_t(out.height), threads, [&](size_t y) {
    const size_t src = (size_t(box.y0) + y * size_t(step)) * size_t(photo.width) + size_t(box.x0);
    float* dst = &lum[y * size_t(out.width)];
    for (int x = 0; x < out.width; ++x) dst[x] = luminance_at(photo, src + size_t(x) * size_t(step));
  });
  std::vector<float> subset;
  const size_t stride = std::max<size_t>(1, lum.size() / 65536);
  for (size_t k = 0; k < lum.size(); k += stride) subset.push_back(lum[k]);
  const size_t q = size_t(0.999 * double(subset.size() - 1));
  std::nth_element(subset.begin(), subset.begin() + long(q), subset.end());
  const float level = subset[q] > 0 ? subset[q] : 1.0f;
  const float scale = 255.0f / level;
  out.pixels.resize(lum.size());
  for (size_t k = 0; k < lum.size(); ++k)
    out.pixels[k] = static_cast<unsigned char>(std::clamp(lum[k] * scale + 0.5f, 0.0f, 255.0f));
  return out;
}

std::vector<TagDetection> BoardCornerFinder::detect_board_tags(const Image& photo) {
  const long board_tags = long(board_.tags.size());
  auto known = [&](const std::vector<TagDetection>& f) {
    return std::count_if(f.begin(), f.end(), [&](const TagDetection& d) { return board_.find_tag(d.id) != nullptr; });
  };
  const float decimate = options_.detector.decimate;
  const int threads = options_.detector.threads;
  std::vector<TagDetection> found;
  // First look: our own decimation by point sampling, which reads only every D-th row (the
  // library's decimation needs the whole full-resolution image converted first), and the library
  // on the small image. Corners come back at 1/D precision; the edge refinement re-measures them
  // at full resolution.
  const int step = int(decimate);
  if (options_.predecimate && options_.refine_corners && step >= 2 && float(step) == decimate) {
    found = detector_.detect(detector_input(photo, threads, step), 1.0f);
    for (auto& d : found)
      for (auto& c : d.corners) c *= double(step);
    if (known(found) == board_tags) return found;
    // Board tags missing: where the tags found put them. Those outside the photo are not looked
    // for again, the others in a small window each at full resolution: a board partly out of the
    // frame, or a few tags too small for the decimated look, then cost milliseconds, not seconds.
    if (look_where_missing(photo, found)) return found;
  }
  // apriltag 3.3.0 misses some tags at quad_decimate > 1 (axis-aligned ones especially): when
  // board tags are missing, look at full resolution, halving the decimation down to 1, until the
  // tags found predict where the others are.
  const GreyU8 full = detector_input(photo, threads, 1);
  for (float dec = decimate; dec >= 1; dec /= 2) {
    std::vector<TagDetection> finer = detector_.detect(full, dec);
    if (known(finer) > known(found)) found.swap(finer);
    if (known(found) == board_tags || dec == 1) break;
    if (look_where_missing(photo, found)) break;
  }
  return found;
}

bool BoardCornerFinder::look_where_missing(const Image& photo, std::vector<TagDetection>& found) {
  // Rounds: the tags found predict the missing ones; what the windows find sharpens the next
  // prediction (two tags seen obliquely extrapolate poorly along the ring).
  for (int round = 0; round < 3; ++round) {
    // The tags found, once each, as correspondences of their detector corners (distorted
    // pixels: a window's margin covers the lens).
    std::map<int, int> seen;
    for (const auto& d : found) ++seen[d.id];
    std::vector<Correspondence> corr;
    for (const auto& d : found)
      if (const BoardTag* tag = board_.find_tag(d.id); tag && seen[d.id] == 1 && detector_.accept(d))
        for (int k = 0; k < 4; ++k)
          corr.push_back({tag->corners_mm[size_t(k)], d.corners[size_t(k)], d.corners[size_t(k)], d.id});
    if (corr.size() < 8) return round > 0;  // fewer than two tags: no prediction
    const RobustFit fit = fit_homography_robust(corr, 3 * options_.detector.decimate);
    if (fit.inlier_tags.size() < 2) return round > 0;
    bool added = false;
    for (const BoardTag& tag : board_.tags) {
      if (seen.count(tag.id)) continue;
      double lo_x = 1e300, lo_y = 1e300, hi_x = -1e300, hi_y = -1e300;
      for (const Vector2d& mm : tag.corners_mm) {
        const Eigen::Vector3d p = fit.H * Eigen::Vector3d(mm.x(), mm.y(), 1);
        const Vector2d px = p.z() > 0 ? Vector2d(p.head<2>() / p.z()) : Vector2d(-1, -1);  // behind: not in the photo
        lo_x = std::min(lo_x, px.x()), hi_x = std::max(hi_x, px.x());
        lo_y = std::min(lo_y, px.y()), hi_y = std::max(hi_y, px.y());
      }
      // Not wholly inside the photo: its edges could not all be measured anyway.
      if (!(lo_x >= 2 && lo_y >= 2 && hi_x <= photo.width - 3 && hi_y <= photo.height - 3)) continue;
      const double size = std::max(hi_x - lo_x, hi_y - lo_y);
      if (!(size >= 8)) continue;  // too small for the detector at any resolution
      // A window around the prediction (its error: a few pixels of the decimated corners), at a
      // resolution that keeps the tag 40+ px across: the detector costs about 60 ns per pixel.
      const double margin = 0.25 * size + 4 * options_.detector.decimate;
      const int x0 = std::max(0, int(lo_x - margin)), y0 = std::max(0, int(lo_y - margin));
      const int x1 = std::min(photo.width, int(hi_x + margin) + 1), y1 = std::min(photo.height, int(hi_y + margin) + 1);
      const int window_step = std::clamp(int(size / 40), 1, 3);
      // Any missing board tag it shows counts (a poor prediction may frame a neighbour).
      for (TagDetection d : detector_.detect(detector_input(photo, 1, window_step, {x0, y0, x1 - x0, y1 - y0}), 1.0f)) {
        if (!board_.find_tag(d.id) || seen.count(d.id)) continue;
        for (auto& c : d.corners) c = c * double(window_step) + Vector2d(x0, y0);
        found.push_back(d);
        seen[d.id] = 1;
        added = true;
      }
    }
    if (!added) break;
  }
  return true;
}

BoardCornerFinder::BoardCornerFinder(const Board& board, const RectifyOptions& options)
    : board_((board.validate(), board)), options_(options),
      detector_(board_.family, [&] {
        if (board_.is_chessboard()) throw Error("a chessboard has no tags to detect (rectification needs a tag board)");
        DetectorOptions d = options_.detector;
        d.refine_edges = !options_.refine_corners;  // our edge refinement replaces the library's
        return d;
      }()) {}

BoardCornerFinder::Found BoardCornerFinder::find(const Image& photo, const CameraModel* cam) {
  Found out;
  auto t = Clock::now();
  const std::vector<TagDetection> found = detect_board_tags(photo);
  out.detect_s = seconds_since(t);
  t = Clock::now();
  out.tags_detected = int(found.size());
  // Which detections to use: known ids, decoded confidently, seen once.
  std::map<int, int> seen;
  for (const auto& d : found) ++seen[d.id];
  // Edge refinement of every detection, in parallel (each tag is independent).
  std::vector<std::optional<RefinedTag>> refined_tags(found.size());
  if (options_.refine_corners)
    parallel_for(found.size(), options_.detector.threads, [&](size_t i) {
      if (board_.find_tag(found[i].id) && seen.at(found[i].id) == 1 && detector_.accept(found[i]))
        refined_tags[i] = refine_tag_corners(photo, found[i].corners, detector_.width_at_border(), cam, options_.edges);
    });
  for (size_t i = 0; i < found.size(); ++i) {
    const TagDetection& d = found[i];
    const BoardTag* tag = board_.find_tag(d.id);
    if (!tag) {
      out.rejected_tags.push_back({d.id, "not on the board"});
      continue;
    }
    if (seen[d.id] > 1) {
      out.rejected_tags.push_back({d.id, "detected " + std::to_string(seen[d.id]) + " times"});
      continue;
    }
    if (!detector_.accept(d)) {
      out.rejected_tags.push_back({d.id, "weak decode (hamming " + std::to_string(d.hamming) +
                                             ", margin " + std::to_string(int(d.decision_margin)) + ")"});
      continue;
    }
    std::array<Vector2d, 4> px = d.corners, px_u;
    for (int k = 0; k < 4; ++k) px_u[size_t(k)] = undistort_pixel(cam, px[size_t(k)]);
    double sigma = 0.1;  // the detector's corners scatter by about this (docs/rectify.md)
    std::array<Vector2d, 4> shift;
    shift.fill(Vector2d::Zero());
    if (options_.refine_corners) {
      const auto& refined = refined_tags[i];
      if (!refined) {
        out.rejected_tags.push_back({d.id, "edges could not be measured"});
        continue;
      }
      px = refined->corners;
      px_u = refined->corners_undistorted;
      shift = refined->edge_shift_px;
      sigma = 0.02;  // edge-refined corners
    }
    for (int k = 0; k < 4; ++k)
      out.corners.push_back({tag->corners_mm[size_t(k)], px[size_t(k)], px_u[size_t(k)], d.id, sigma, shift[size_t(k)]});
  }
  out.edges_s = seconds_since(t);
  return out;
}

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
  BoardCornerFinder::Found found = finder_.find(photo, cam);
  out.times.detect_s = found.detect_s;
  q.tags_detected = found.tags_detected;
  q.rejected_tags = std::move(found.rejected_tags);
  const std::vector<Correspondence>& corr = found.corners;
  auto t = Clock::now();
  const int usable = int(corr.size() / 4);
  auto too_few = [&](int n) {
    q.reason = "only " + std::to_string(n) + " usable tag" + (n == 1 ? "" : "s") + " of " +
               std::to_string(board_.tags.size()) + " (minimum " + std::to_string(options_.min_tags) + ")";
  };
  if (usable < std::max(options_.min_tags, 2)) {
    too_few(usable);
    q.tags_used = usable;
    out.times.refine_s = found.edges_s + seconds_since(t);
    return out;
  }

  // Homography: consensus over tags, normalised DLT, then the refinement in the image.
  const RobustFit fit = fit_homography_robust(corr, options_.outlier_threshold_px);
  for (int id : fit.outlier_tags) q.rejected_tags.push_back({id, "disagrees with the other tags (mis-identified?)"});
  const std::set<int> inliers(fit.inlier_tags.begin(), fit.inlier_tags.end());
  std::vector<Correspondence> used;
  for (const auto& c : corr)
    if (inliers.count(c.tag_id)) used.push_back(c);
  q.tags_used = int(used.size() / 4);
  if (q.tags_used < options_.min_tags) {
    too_few(q.tags_used);
    out.times.refine_s = found.edges_s + seconds_since(t);
    return out;
  }
  Eigen::Matrix3d H = fit_homography_dlt(used, &q.condition);
  q.rms_dlt_px = reprojection_rms(H, cam, used);
  if (options_.refine_homography && options_.refine_corners && options_.estimate_edge_shift) {
    // The edge shift comes out of the corners, so that the pose, the residuals and a view's
    // registration all see corners free of it.
    const EdgeShiftFit shifted = refine_homography_and_edge_shift(H, used, cam, options_.refine);
    H = shifted.H;
    for (Correspondence& c : used) {
      c.pixel -= shifted.tag_shift_px.at(c.tag_id) * c.edge_shift_px;
      c.pixel_undistorted = undistort_pixel(cam, c.pixel);
    }
    out.tag_edge_shift_px = shifted.tag_shift_px;
    std::vector<double> shifts;
    for (const auto& [id, shift] : shifted.tag_shift_px) shifts.push_back(shift);
    std::sort(shifts.begin(), shifts.end());
    q.edge_shift_px = shifts[shifts.size() / 2];
    q.edge_shift_range_px = {shifts.front(), shifts.back()};
  } else if (options_.refine_homography) {
    H = refine_homography(H, used, cam, options_.refine);
  }
  q.rms_px = reprojection_rms(H, cam, used);
  out.homography = H;
  out.corners = used;
  if (cam && options_.measure_pose) {
    try {
      out.pose = refine_pose(pose_from_homography(H, cam->K()), used, *cam, options_.refine);
      out.pose_rms_px = reprojection_rms(*out.pose, *cam, used);
    } catch (const Error&) {  // a degenerate fit: no pose, the record says so (null)
      out.pose.reset();
    }
  }
  out.times.refine_s = found.edges_s + seconds_since(t);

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
  WarpResult w = warp_to_texture(photo, H, cam, frame_, options_.warp, valid);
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
