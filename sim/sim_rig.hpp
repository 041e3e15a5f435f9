#pragma once
// The simulated rig behind the acquisition interfaces: one SimRigCamera per view direction
// (a dome of cameras), the SimDome, the SimTurntable, and the plan and session header that a
// SimConfig describes. `btfkit sim` and `btfkit capture` with a simulated rig file both run it
// through acquisition::run_capture, the project's one capture loop and dataset writer.
//
// The cameras behave as streaming cameras do where it matters to the session: frames carry
// CLOCK_MONOTONIC timestamps, with camera.frame_rate_hz > 0 they arrive at that rate, and
// injectable faults give a timeout, a lost device or a stale frame (exposed before the last
// change) at chosen captures, for tests.
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <vector>

#include "acquisition/camera.hpp"
#include "acquisition/capture_session.hpp"
#include "core/session.hpp"
#include "sim/scene.hpp"
#include "sim/sim_config.hpp"
#include "sim/sim_devices.hpp"
#include "truth/ground_truth.hpp"

namespace btfkit::sim {

struct SimFaults {
  // Capture numbers (0-based, counted over all cameras) at which the camera misbehaves.
  long timeout_at = -1;      // this capture times out (a CameraError; the session retakes it)
  long lost_device_at = -1;  // from this capture on, the device is gone
  long stale_at = -1;        // this capture first offers a frame exposed before the last change
};

class SimRig;

class SimRigCamera : public acquisition::Camera {
 public:
  SimRigCamera(SimRig& rig, int index);
  std::string id() const override;
  int width() const override;
  int height() const override;
  void set_exposure_us(double exposure_us) override { sensor_.exposure_us = exposure_us; }
  void set_gain(double gain) override { sensor_.gain = gain; }
  acquisition::Frame fresh_frame(std::int64_t changed_at_ns) override;
  long stale_frames_discarded() const { return stale_discarded_; }

 private:
  SimRig& rig_;
  int index_;
  SensorConfig sensor_;
  long stale_discarded_ = 0;
};

class SimRig {
 public:
  explicit SimRig(const SimConfig& config, SimFaults faults = {});  // validates the config
  const SimConfig& config() const { return config_; }
  const Board& board() const { return scene_->board(); }
  const SessionHeader& header() const { return header_; }
  // The plan the config describes; `exposures_us` / `dark_frames` from a rig file's plan may
  // replace the single exposure and add dark frames (the header is unchanged by either).
  acquisition::CapturePlan plan() const;
  acquisition::CaptureDevices devices();
  SimDome& dome() { return dome_; }
  SimTurntable& turntable() { return turntable_; }
  const SimRigCamera& camera(int i) const { return *cameras_.at(size_t(i)); }

  truth::TruthHeader truth_header() const;
  // Renders and stores the ground truth of a frame about to be stored (thread-safe: the capture
  // session's before_store hook, on the writer threads).
  void write_truth(const FrameRecord& record, truth::TruthWriter& truth);

 private:
  friend class SimRigCamera;
  // One frame of camera `cam` at the current turntable angle, with `led` lit (-1: dark).
  Image render(int cam, int led, const SensorConfig& sensor);
  int angle_index(double deg) const;  // of a turntable angle in the config
  int view_index(int cam) const { return angle_index(turntable_.angle_deg()) * int(cameras_.size()) + cam; }
  const ShadowMap& shadows(int angle, int led);

  SimConfig config_;
  SimFaults faults_;
  int threads_;
  std::unique_ptr<Scene> scene_;
  SessionHeader header_;
  std::vector<CameraPose> true_poses_;  // per view
  std::vector<CameraModel> true_models_;  // per camera
  // Each LED's true position (rig frame): what is rendered; the dome and header hold the nominal.
  std::vector<Eigen::Vector3d> true_led_positions_;
  Eigen::Vector3d true_light_position(int led, double turntable_deg) const;  // sample frame
  int camera_of_view(int view) const { return view % int(cameras_.size()); }
  SimDome dome_;
  SimTurntable turntable_;
  std::vector<std::unique_ptr<SimRigCamera>> cameras_;
  SimCamera renderer_;
  int traced_view_ = -1;
  long captures_ = 0;
  int dark_view_ = -1, dark_shot_ = 0;  // dark frames taken of the current view (noise keys)
  std::int64_t last_frame_ns_ = 0;
  std::mutex shadow_mutex_, truth_mutex_;
  std::map<std::pair<int, int>, std::unique_ptr<ShadowMap>> shadows_;
  // The truth's texel rays of a view: into the scene, and onto the white reference plane.
  struct TruthView {
    SampleSet ideal;
    std::optional<SampleSet> white;  // with truth_white
  };
  std::map<int, std::shared_ptr<const TruthView>> texels_;  // per view, the latest two
  int dark_pattern_camera_ = -1;  // whose fixed dark-current pattern the renderer holds
};

}  // namespace btfkit::sim
