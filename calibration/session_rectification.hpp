#pragma once
// Everything `btfkit rectify SESSION` sets up before the batch runs, as one call for programs and
// for the commands that rectify a session on the way (calibrate radiometry): the session read,
// the rectified set's header (board, lens models, texture frame, units), the inputs with their
// brackets and dark frames (calibration/session_brackets.hpp), and the truth of a simulated one.
#include <filesystem>
#include <memory>
#include <optional>

#include "calibration/session_brackets.hpp"
#include "rectify/batch.hpp"
#include "truth/ground_truth.hpp"

namespace btfkit::calibration {

struct SessionRectification {
  Session session;  // the inputs read it: keep this object alive while they run
  rectify::RectifiedSetHeader header;
  std::vector<rectify::BatchInput> inputs;
  std::optional<truth::GroundTruth> truth;
  SessionInputs prepared;  // what the brackets and dark frames came to (inputs moved out)
};

struct SessionRectificationOptions {
  SessionMergeOptions merge;
  double texels_per_mm = 4;
  std::optional<Board> board;          // instead of the session's own
  std::optional<CameraModel> camera;   // one model for every camera instead of each camera's own
  std::string camera_file;             // where `camera` came from, for the manifest
};

// Throws what read_session and session_inputs throw.
std::unique_ptr<SessionRectification> prepare_session_rectification(const std::filesystem::path& session_dir,
                                                                    const SessionRectificationOptions& options);

}  // namespace btfkit::calibration
