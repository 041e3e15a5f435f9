#pragma once
// Rectifying many images: a session's frames or a folder of photos, in parallel, with progress,
// skipping what an earlier run finished, recording every image (rejected ones with the reason).
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "core/ground_truth.hpp"
#include "core/progress.hpp"
#include "core/session.hpp"
#include "rectify/rectified_set.hpp"

namespace btfkit::rectify {

struct BatchInput {
  long index = 0;
  std::filesystem::path path;
  std::string source;  // as recorded: relative to the session, or the path found
  ImageLoadOptions load;
  FrameContext context;
};

// Every frame of a session (directions, exposure and transfer curve from its records).
std::vector<BatchInput> inputs_from_session(const Session& session);
// A directory (its image files: .png .jpg .jpeg .tif .tiff .exr), or a pattern whose file-name
// part has * or ?, sorted by name. Throws btfkit::Error if nothing matches.
std::vector<BatchInput> inputs_from_images(const std::string& dir_or_glob);

struct BatchOptions {
  int threads = 0;  // 0: all cores. Images run in parallel; a lone image uses them inside.
  bool force = false;  // start RECT_DIR anew instead of continuing it
  ProgressOptions progress;
};

struct BatchSummary {
  long total = 0, skipped = 0, accepted = 0, rejected = 0;
  double seconds = 0;
  StageTimes stage_seconds;               // summed over the images processed now
  std::vector<RectifiedRecord> records;   // all, including those of earlier runs
};

// `truth`, when given (a simulated session), adds errors against it to each record.
BatchSummary rectify_batch(const std::vector<BatchInput>& inputs, RectifiedSetHeader header,
                           const std::filesystem::path& out_dir, const RectifyOptions& options,
                           const BatchOptions& batch, const GroundTruth* truth = nullptr);

}  // namespace btfkit::rectify
