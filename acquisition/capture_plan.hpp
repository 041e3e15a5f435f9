#pragma once
// The capture plan and its deterministic schedule. A view is one camera at one turntable angle;
// for each view, in order: the dark frames (no LED), then every LED, each at every exposure of
// the bracket. Frames are numbered in that order, so a frame number means the same shot in every
// run of the same plan (what --resume relies on).
#include <vector>

namespace btfkit::acquisition {

struct PlannedView {
  int camera = 0;            // index into the rig's cameras
  double turntable_deg = 0;  // sample rotation for this view
};

struct CapturePlan {
  std::vector<PlannedView> views;
  int lights = 0;                             // LEDs of the dome, all used
  std::vector<double> exposures_us{20000};    // the bracket, per LED (HDR when several)
  int dark_frames = 0;                        // per view and exposure, with every LED off

  long frames_per_view() const { return long(exposures_us.size()) * (long(dark_frames) + lights); }
  long frame_count() const { return long(views.size()) * frames_per_view(); }
  void validate() const;  // throws Error: no views, no exposures, a non-positive exposure, ...
};

struct PlannedFrame {
  long frame = 0;
  int view = 0;
  int light = -1;         // -1: a dark frame
  int exposure = 0;       // index into the bracket
  double exposure_us = 0;
};

// Every frame of the plan, in capture order.
std::vector<PlannedFrame> schedule(const CapturePlan& plan);

}  // namespace btfkit::acquisition
