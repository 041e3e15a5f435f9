#include "calibration/corner_detection.hpp"

#include <memory>

#include "calibration/chessboard_corners.hpp"
#include "core/error.hpp"
#include "core/parallel.hpp"

namespace btfkit::calibration {

std::vector<CalibrationPhoto> detect_calibration_corners(const std::vector<std::filesystem::path>& photos,
                                                         const Board& board, const CornerDetectionOptions& options,
                                                         const CameraModel* camera,
                                                         const std::vector<CalibrationPhoto>* previous) {
  if (previous && previous->size() != photos.size()) throw Error("corner detection: previous corners of other photos");
  std::vector<CalibrationPhoto> out(photos.size());
  const int threads = resolve_thread_count(options.threads);
  const int workers = std::max(1, std::min(threads, int(photos.size())));
  rectify::RectifyOptions per_worker = options.finder;
  per_worker.detector.threads = std::max(1, threads / workers);
  std::vector<std::unique_ptr<rectify::BoardCornerFinder>> finders(static_cast<size_t>(workers));
  Progress progress("detect", long(photos.size()), "photos", options.progress);
  parallel_for_workers(photos.size(), workers, [&](size_t i, int w) {
    CalibrationPhoto& p = out[i];
    p.name = photos[i].string();
    try {
      const Image photo = load_image(photos[i], options.load);
      p.width = photo.width;
      p.height = photo.height;
      p.decoded = describe_decoding(photo.meta);
      const CameraModel* cam = camera && camera->width == photo.width && camera->height == photo.height ? camera : nullptr;
      if (board.is_chessboard()) {
        const bool known = previous && !(*previous)[i].corners.empty();
        p.corners = known ? refine_chessboard_corners(photo, *board.chessboard, (*previous)[i].corners, cam)
                          : find_chessboard_corners(photo, *board.chessboard, cam, options.finder.refine_corners);
        if (p.corners.empty()) p.problem = "the chessboard was not found whole";
      } else {
        if (!finders[size_t(w)]) finders[size_t(w)] = std::make_unique<rectify::BoardCornerFinder>(board, per_worker);
        const auto found = finders[size_t(w)]->find(photo, cam);
        for (const auto& c : found.corners) p.corners.push_back({c.board_mm, c.pixel, c.tag_id});
        if (p.corners.size() < 8)
          p.problem = "only " + std::to_string(p.corners.size() / 4) + " usable tags (" +
                      std::to_string(found.tags_detected) + " detected; at least 2 needed)";
      }
    } catch (const std::exception& e) {
      p.problem = std::string("cannot read: ") + e.what();
    }
    progress.advance();
  });
  progress.finish();
  return out;
}

}  // namespace btfkit::calibration
