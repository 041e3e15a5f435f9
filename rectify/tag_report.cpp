#include "rectify/tag_report.hpp"

#include <algorithm>
#include <map>

#include "core/error.hpp"
#include "rectify/edge_refine.hpp"
#include "rectify/homography.hpp"

namespace btfkit::rectify {

namespace {

// The library's detections at the options' decimation and at each halving down to 1, the look
// that found the most tags (apriltag misses some tags when decimating; without a board, how many
// to expect is not known, so every look is taken).
std::vector<TagDetection> detect_all(TagDetector& detector, const Image& photo) {
  const GreyU8 grey = detector_input(photo, detector.options().threads, 1);
  std::vector<TagDetection> best;
  for (float dec = detector.options().decimate;; dec /= 2) {
    std::vector<TagDetection> found = detector.detect(grey, std::max(dec, 1.0f));
    if (found.size() > best.size()) best.swap(found);
    if (dec <= 1) break;
  }
  return best;
}

}  // namespace

TagReport detect_tags(const Image& photo, const Board* board, const CameraModel* camera, const TagReportOptions& options) {
  if (board && board->is_chessboard()) throw Error("detect: a chessboard has no tags (a tag board is needed)");
  TagReport out;
  out.width = photo.width;
  out.height = photo.height;
  out.family = board ? board->family : options.family;
  // With a board, the detections rectify starts from; else the library's over the whole photo.
  std::optional<BoardCornerFinder> finder;
  std::optional<TagDetector> own;
  if (board) {
    finder.emplace(*board, options.rectify);
  } else {
    DetectorOptions d = options.rectify.detector;
    d.refine_edges = false;  // the corners are re-measured below, as rectify does
    own.emplace(out.family, d);
  }
  const TagDetector& detector = finder ? finder->detector() : *own;
  for (const TagDetection& t : finder ? finder->detect_board_tags(photo) : detect_all(*own, photo)) {
    DetectedTag tag;
    tag.id = t.id;
    tag.hamming = t.hamming;
    tag.decision_margin = t.decision_margin;
    tag.decoded_well = detector.accept(t);
    tag.detector_px = t.corners;
    if (!board) {
      if (const auto r = refine_tag_corners(photo, t.corners, detector.width_at_border(), camera, options.rectify.edges)) {
        tag.refined_px = r->corners;
        tag.line_rms_px = r->line_rms_px;
      }
    }
    out.tags.push_back(tag);
  }
  std::sort(out.tags.begin(), out.tags.end(), [](const DetectedTag& a, const DetectedTag& b) { return a.id < b.id; });
  if (!board) return out;

  // With a board: what rectify measures and decides, from its own code (a texture frame of one
  // texel per mm: the warp is not looked at).
  out.with_board = true;
  Rectifier rectifier(*board, std::nullopt, TextureFrame{board->sample, 1}, options.rectify);  // detects again
  const RectifiedImage r = rectifier.rectify(photo, camera);
  out.quality = r.quality;
  if (!r.corners.empty()) out.homography = r.homography;
  std::map<int, std::string> notes;
  for (const TagNote& n : r.quality.rejected_tags) notes.emplace(n.id, n.why);
  std::map<int, std::vector<const Correspondence*>> used;
  for (const Correspondence& c : r.corners) used[c.tag_id].push_back(&c);
  for (DetectedTag& tag : out.tags) {
    tag.on_board = board->find_tag(tag.id) != nullptr;
    const auto u = used.find(tag.id);
    if (u != used.end() && u->second.size() == 4) {
      tag.used = true;
      std::array<Eigen::Vector2d, 4> px;
      for (size_t k = 0; k < 4; ++k) {
        px[k] = u->second[k]->pixel;
        tag.residual_px[k] = (project_board_point(r.homography, camera, u->second[k]->board_mm) - px[k]).norm();
      }
      tag.refined_px = px;
      if (const auto s = r.tag_edge_shift_px.find(tag.id); s != r.tag_edge_shift_px.end()) tag.edge_shift_px = s->second;
    } else {
      const auto n = notes.find(tag.id);
      tag.note = n != notes.end() ? n->second : !tag.on_board ? "not on the board" : "not used (" + r.quality.reason + ")";
    }
  }
  for (const BoardTag& t : board->tags)
    if (std::none_of(out.tags.begin(), out.tags.end(), [&](const DetectedTag& x) { return x.id == t.id; }))
      out.missing.push_back(t.id);
  return out;
}

}  // namespace btfkit::rectify
