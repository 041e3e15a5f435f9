#include "rectify/rectify_image.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>

#include "core/error.hpp"
#include "core/parallel.hpp"
#include "rectify/lens_fold.hpp"
#include "rectify/stage_clock.hpp"

namespace btfkit::rectify {
namespace {

using Eigen::Vector2d;
using Clock = std::chrono::steady_clock;

}  // namespace

std::string stage_failure(std::string_view stage, std::string_view what) {
  std::string s(stage);
  s += " failed: ";
  s += what;
  return s;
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
    double sigma = 0.1;  // the detector's corners scatter by about this (docs/rectify.md)
    std::array<Vector2d, 4> shift;
    shift.fill(Vector2d::Zero());
    if (!options_.refine_corners) {
      bool undistorted = true;
      for (int k = 0; k < 4; ++k) {
        const auto u = try_undistort_pixel(cam, px[size_t(k)]);
        undistorted = undistorted && u;
        if (u) px_u[size_t(k)] = *u;
      }
      if (!undistorted) {
        out.rejected_tags.push_back({d.id, "a corner lies past the lens model's fold"});
        continue;
      }
    } else {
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

}  // namespace btfkit::rectify
