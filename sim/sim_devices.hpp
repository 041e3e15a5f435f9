#pragma once
// The simulated rig's devices. SimDome and SimTurntable are the acquisition LightDome and
// Turntable; SimCamera is the renderer behind the acquisition Camera (sim/sim_rig.hpp).
//   SimCamera    renders what the real camera would record: optics, supersampling, blur, sensor.
//   SimDome      LEDs at fixed positions in the rig frame; one (or none) lit at a time.
//   SimTurntable rotates the sample (and its frame) about the rig's z axis.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "acquisition/light_dome.hpp"
#include "acquisition/turntable.hpp"
#include "core/camera_model.hpp"
#include "core/image.hpp"
#include "sim/render.hpp"
#include "sim/scene.hpp"
#include "sim/sensor.hpp"

namespace btfkit::sim {

class SimCamera {
 public:
  SimCamera(CameraModel model, SensorConfig sensor, int supersampling, double blur_sigma_px,
            int threads);
  const CameraModel& model() const { return model_; }
  const SensorConfig& sensor() const { return sensor_; }
  SensorConfig& sensor() { return sensor_; }  // exposure and gain are settable

  // Places the camera (true pose, sample frame); traces the view once for all lights.
  void set_pose(const Scene& scene, const CameraPose& pose);
  // Another camera of the rig (its own intrinsics, same image size): set_pose again before capture.
  void set_model(CameraModel model);
  // Natural vignetting cos^power of the field angle (0: none); takes effect at the next set_pose.
  void set_vignetting_power(double power) { vignetting_power_ = power; }
  // The sensor's fixed dark-current pattern (dark_current_pattern of this camera); empty: uniform.
  void set_dark_pattern(std::vector<float> factors) { dark_pattern_ = std::move(factors); }
  // Blooming of highlights above full scale (add_bloom); fraction 0 = none (the default).
  void set_bloom(double sigma_px, double fraction) { bloom_sigma_px_ = sigma_px, bloom_fraction_ = fraction; }
  const CameraPose& pose() const { return pose_; }
  // One frame of linear values in [0, 1] (see sim/sensor.hpp); no light = a dark frame.
  // Deterministic in `seed`; safe to call from several threads after set_pose.
  Image capture(const std::optional<PointLight>& light, std::uint64_t seed) const;

 private:
  CameraModel model_;
  SensorConfig sensor_;
  int supersampling_, threads_;
  double blur_sigma_px_;
  double vignetting_power_ = 0;
  double bloom_sigma_px_ = 0, bloom_fraction_ = 0;
  std::vector<float> dark_pattern_;
  CameraPose pose_;
  std::optional<UndistortTable> rays_;  // of model_, built at the first set_pose
  std::optional<SampleSet> view_;
};

class SimDome : public acquisition::LightDome {
 public:
  // `intensity` 1 gives irradiance pi at normal incidence at distance `radius_mm`. `rgb_factors`
  // (one per LED, or empty = all 1) scale each LED's R, G, B intensity; `beam_exponent`: cos^m.
  SimDome(std::vector<Eigen::Vector3d> positions_mm, double radius_mm, double intensity,
          std::vector<Eigen::Vector3d> rgb_factors = {}, double beam_exponent = 0);
  int size() const override { return int(positions_.size()); }
  std::string label(int led) const override { return "led" + std::to_string(led); }
  const Eigen::Vector3d& position(int led) const { return positions_.at(size_t(led)); }
  double radiant_intensity() const { return radiant_intensity_; }  // nominal, on the LED's axis
  const Eigen::Vector3d& rgb_factors(int led) const { return rgb_.at(size_t(led)); }
  double beam_exponent() const { return beam_exponent_; }
  // LED `led` at `position_mm` (sample frame), shadowed by `shadows`: its true intensity and beam.
  PointLight light(int led, const Eigen::Vector3d& position_mm, const ShadowMap* shadows) const;
  void switch_on(int led) override;  // all others off; throws Error for an unknown LED
  void all_off() noexcept override { lit_ = -1; }
  int lit() const override { return lit_; }  // -1: all off
  long switches() const { return switches_; }  // switch_on calls, for tests

 private:
  std::vector<Eigen::Vector3d> positions_;
  double radiant_intensity_;
  std::vector<Eigen::Vector3d> rgb_;
  double beam_exponent_;
  int lit_ = -1;
  long switches_ = 0;
};

class SimTurntable : public acquisition::Turntable {
 public:
  void home() override { angle_deg_ = 0; }
  void rotate_to(double deg) override { angle_deg_ = deg; }
  double angle_deg() const override { return angle_deg_; }
  // Rig frame -> sample frame for the current angle (the sample turned by +angle about z).
  Eigen::Matrix3d rig_to_sample() const;

 private:
  double angle_deg_ = 0;
};

}  // namespace btfkit::sim
