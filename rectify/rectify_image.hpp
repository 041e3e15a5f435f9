#pragma once
// One photo into the texture frame: detect the board's tags, measure their corners to sub-pixel
// accuracy, fit and refine the homography, judge the result, warp.
#include <array>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "core/board.hpp"
#include "core/camera_model.hpp"
#include "core/image.hpp"
#include "core/texture_frame.hpp"
#include "rectify/edge_refine.hpp"
#include "rectify/homography.hpp"
#include "rectify/luminance.hpp"
#include "rectify/tag_detector.hpp"
#include "rectify/warp.hpp"

namespace btfkit::rectify {

struct RectifyOptions {
  DetectorOptions detector;
  EdgeRefineOptions edges;
  HomographyRefineOptions refine;
  WarpOptions warp;
  bool refine_corners = true;        // false: the detector's corners as they are
  bool predecimate = true;           // first look on our point-sampled image (fast; its corners
                                     // are coarse and need refine_corners)
  bool refine_homography = true;     // false: normalised DLT only
  // With refine_corners and refine_homography: estimate each tag's edge shift with the homography
  // (refine_homography_and_edge_shift) and take it out of its corners. An unknown tone curve
  // biases every corner otherwise (docs/rectify.md, "Tone curves").
  bool estimate_edge_shift = true;
  bool measure_pose = true;          // with a camera model: the board's pose (rectify/pose.hpp)
  double outlier_threshold_px = 3;   // tag consensus: all four corners within this
  int min_tags = 4;                  // fewer usable tags: rejected
  double max_rms_px = 0.5;           // larger corner RMS after refinement: rejected
  double min_inside_fraction = 0.5;  // less of the texture inside the photo: rejected (clipped
                                     // texels count as inside: they are masked, not a reason)
};

struct TagNote {
  int id;
  std::string why;  // why it was not used
};

struct ImageQuality {
  bool accepted = false;
  std::string reason;               // for a rejection; empty when accepted. A stage that failed
                                    // says which: stage_failure below
  // How the homography was refined: "ceres"; "dlt" (no refinement asked); "dlt (ceres failed:
  // <why>)" or "dlt (refinement failed: <why>)", the DLT kept. Empty: no homography was fitted.
  std::string refinement;
  int tags_detected = 0;
  int tags_used = 0;
  std::vector<TagNote> rejected_tags;
  double rms_dlt_px = 0;            // corner RMS, normalised DLT (distorted pixels)
  double rms_px = 0;                // corner RMS after refinement
  double edge_shift_px = 0;         // median over the tags used of their estimated outward edge
                                    // shift (px; 0: not estimated)
  std::array<double, 2> edge_shift_range_px{0, 0};  // the smallest and largest tag's
  double condition = 0;             // of the normalised DLT system
  double coverage = 0;              // area of the used corners' hull / area of all tags' hull
  double valid_fraction = 0;        // of the texture: inside the photo and not clipped
  long clipped_texels = 0;          // masked because the photo was saturated
};

struct StageTimes {
  double detect_s = 0, refine_s = 0, warp_s = 0;
};

struct RectifiedImage {
  ImageQuality quality;
  Eigen::Matrix3d homography = Eigen::Matrix3d::Identity();  // board mm -> undistorted px
  std::vector<Correspondence> corners;                       // the ones used (edge shift taken out)
  std::map<int, double> tag_edge_shift_px;                   // by tag id, when estimated
  // With a camera model and a fitted homography: the board's pose (sample frame -> camera) from
  // the homography, refined over the corners used, and its corner RMS (distorted px).
  std::optional<CameraPose> pose;
  double pose_rms_px = 0;
  Image texture, mask;                                       // empty when rejected
  StageTimes times;
};

// The board's tag corners in one photo, measured as rectification measures them: detection, the
// filter on ids and decodes, and the edge-refined sub-pixel corners. Shared by rectify and camera
// calibration, so both see the same measurements. Owns an apriltag detector: one per thread.
class BoardCornerFinder {
 public:
  // `options`: its detector, edges, refine_corners and predecimate fields are used.
  BoardCornerFinder(const Board& board, const RectifyOptions& options);
  struct Found {
    int tags_detected = 0;
    std::vector<TagNote> rejected_tags;
    std::vector<Correspondence> corners;  // four per usable tag, in the board's corner order
    double detect_s = 0, edges_s = 0;     // time in detection and in the edge refinement
  };
  // `camera` may be null (no lens model known: edges are fitted as straight lines in the image).
  Found find(const Image& photo, const CameraModel* camera);
  // The detections `find` starts from (a first look on a decimated image, finer ones while board
  // tags are missing), unfiltered.
  std::vector<TagDetection> detect_board_tags(const Image& photo);
  const TagDetector& detector() const { return detector_; }
  const Board& board() const { return board_; }

 private:
  // After a decimated look that missed board tags: predicts every missing tag from those found
  // and looks for it in a window around it (none when it falls outside the photo). False when
  // too few tags were found to predict (then the whole photo is looked at again).
  bool look_where_missing(const Image& photo, std::vector<TagDetection>& found);
  Board board_;
  RectifyOptions options_;
  TagDetector detector_;
};

// Owns a BoardCornerFinder: one per thread.
class Rectifier {
 public:
  Rectifier(Board board, std::optional<CameraModel> camera, TextureFrame frame, RectifyOptions options);
  // Never throws for what is in the photo: problems become a rejected verdict with its reason, a
  // failed stage named by it ("detection failed: …", "homography failed: …", "warp failed: …").
  // A failed refinement keeps the DLT (quality.refinement says why), a failed pose leaves none.
  RectifiedImage rectify(const Image& photo);
  // The same for a photo taken by another camera of the rig: `camera` (may be null: no lens model)
  // instead of the one given at construction. `valid`: the photo's own pixel validity, for a
  // merged bracket (see warp_to_texture); null: saturation is judged from the values.
  RectifiedImage rectify(const Image& photo, const CameraModel* camera, const Image* valid = nullptr);
  // rectify() in two steps. measure: detection, corners, homography, pose and every verdict but
  // the texture's; quality.accepted says whether the geometry passed. warp: the texture through
  // the homography H (the photo's own, or its view's: rectify/view_registration.hpp), accepted
  // unless too little of it is inside the photo (which then is the reason).
  RectifiedImage measure(const Image& photo, const CameraModel* camera);
  void warp(RectifiedImage& r, const Image& photo, const Eigen::Matrix3d& H, const CameraModel* camera,
            const Image* valid = nullptr);
  const TextureFrame& frame() const { return frame_; }

 private:
  Board board_;
  std::optional<CameraModel> camera_;
  TextureFrame frame_;
  RectifyOptions options_;
  BoardCornerFinder finder_;
};

// The reason of a stage that failed: "<stage> failed: <what>".
std::string stage_failure(std::string_view stage, std::string_view what);

// The smallest photo side, in pixels, that tags are looked for in (a tag needs 10+ pixels across).
constexpr int kMinPhotoSide = 32;

// luminance_at(photo, pixel): rectify/luminance.hpp.
// The detector's 8-bit input: linear luminance scaled so the 99.9th percentile maps to 255 (no
// tone curve: a blurred edge keeps its midpoint where the linear image has it), taking every
// `step`-th pixel of every `step`-th row. Pixel (i, j) of the result is pixel (step i, step j).
GreyU8 detector_input(const Image& photo, int threads = 1, int step = 1);
// The same for a region of the photo only, scaled by the region's own percentile; pixel (i, j) of
// the result is pixel (x0 + step i, y0 + step j).
struct PixelBox {
  int x0 = 0, y0 = 0, width = 0, height = 0;
};
GreyU8 detector_input(const Image& photo, int threads, int step, const PixelBox& box);

}  // namespace btfkit::rectify
