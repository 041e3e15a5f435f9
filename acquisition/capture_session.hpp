#pragma once
// The capture session: runs a plan on a rig (real or simulated, through the Camera, LightDome
// and Turntable interfaces) into a session directory (core/session.hpp), crash-safely.
//   - Deterministic schedule (acquisition/capture_plan.hpp); frames stored by a background
//     writer with a bounded queue; each frame durable before its journal record.
//   - Resume: after a crash, a kill or a power cut, the journal is verified (every recorded
//     frame's size and SHA-256) and the plan continues with the frames it lacks. Frames on disk
//     without a record are taken again (their files are replaced atomically).
//   - The dome is switched off before the first frame, between views, at the end and on every
//     error; a stop request (SIGINT/SIGTERM through `stop_requested`) ends the run after the
//     frames already taken are stored.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <vector>

#include "acquisition/background_writer.hpp"
#include "acquisition/camera.hpp"
#include "acquisition/capture_plan.hpp"
#include "acquisition/light_dome.hpp"
#include "acquisition/turntable.hpp"
#include "core/board.hpp"
#include "core/progress.hpp"
#include "core/session.hpp"

namespace btfkit::acquisition {

struct CaptureDevices {
  std::vector<Camera*> cameras;  // PlannedView::camera indexes this
  LightDome* dome = nullptr;
  Turntable* turntable = nullptr;  // may be null when every view has turntable_deg 0
};

struct CaptureOptions {
  bool resume = false;
  int retakes = 2;  // a frame whose capture fails (timeout, dropped frames) is tried this often more
  BackgroundWriterOptions writer;
  ProgressOptions progress;
  std::function<bool()> stop_requested;       // polled before every frame
  BackgroundWriter::Hook before_store;        // runs on the writer thread before each frame is stored
};

struct CaptureSummary {
  long planned = 0, already_present = 0, captured = 0, retaken = 0;
  bool stopped = false;  // a stop request ended the run early
  int lit_at_end = -1;   // the dome's lit LED when the run returned (-1: all off, as it must be)
  double seconds = 0;
  std::uint64_t bytes = 0;  // the whole session directory at the end
  BackgroundWriterStats writer;
};

// `header` must describe the plan: one SessionView per planned view (same order), one
// SessionLight per LED, the cameras by id. Throws Error/CameraError/FileError; whatever was
// stored before an error stays valid and --resume continues from it.
CaptureSummary run_capture(const CaptureDevices& devices, const SessionHeader& header, const Board& board,
                           const CapturePlan& plan, const std::filesystem::path& dir, const CaptureOptions& options);

// The record of a planned frame, from the session header (directions in the sample frame).
FrameRecord planned_record(const SessionHeader& header, const PlannedFrame& f);

}  // namespace btfkit::acquisition
