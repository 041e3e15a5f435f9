#include "sim/sim_devices.hpp"

#include "core/direction.hpp"
#include "core/error.hpp"

namespace btfkit::sim {

SimCamera::SimCamera(CameraModel model, SensorConfig sensor, int supersampling,
                     double blur_sigma_px, int threads)
    : model_(std::move(model)), sensor_(sensor), supersampling_(supersampling), threads_(threads),
      blur_sigma_px_(blur_sigma_px) {
  model_.validate();
  sensor_.validate();
}

void SimCamera::set_pose(const Scene& scene, const CameraPose& pose) {
  pose_ = pose;
  view_.reset();  // free the previous view before tracing the next
  if (!rays_) rays_.emplace(model_, threads_);
  view_.emplace(camera_samples(scene, *rays_, pose, supersampling_, threads_, vignetting_power_));
}

void SimCamera::set_model(CameraModel model) {
  model.validate();
  if (model.width != model_.width || model.height != model_.height)
    throw Error("simulated camera: a rig's cameras share one image size");
  model_ = std::move(model);
  rays_.reset();
  view_.reset();
}

Image SimCamera::capture(const std::optional<PointLight>& light, std::uint64_t seed) const {
  if (!view_) throw Error("simulated camera: capture before set_pose");
  // No light: black, which a blur leaves black.
  Image radiance = light ? view_->shade(*light, blur_sigma_px_) : Image(model_.width, model_.height, 3);
  // Full scale in radiance: where the sensor clips (the black level takes part of the range).
  if (light && bloom_fraction_ > 0)
    add_bloom(radiance, (1 - sensor_.black_level) / sensor_.value_per_radiance(), bloom_sigma_px_, bloom_fraction_);
  return expose(radiance, sensor_, seed, dark_pattern_);
}

SimDome::SimDome(std::vector<Eigen::Vector3d> positions_mm, double radius_mm, double intensity,
                 std::vector<Eigen::Vector3d> rgb_factors, double beam_exponent)
    : positions_(std::move(positions_mm)), radiant_intensity_(intensity * kPi * radius_mm * radius_mm),
      rgb_(std::move(rgb_factors)), beam_exponent_(beam_exponent) {
  if (rgb_.empty()) rgb_.assign(positions_.size(), Eigen::Vector3d::Ones());
  if (rgb_.size() != positions_.size()) throw Error("simulated dome: one colour factor per LED");
}

PointLight SimDome::light(int led, const Eigen::Vector3d& position_mm, const ShadowMap* shadows) const {
  return PointLight{position_mm, radiant_intensity_, shadows, rgb_factors(led).cast<float>(), float(beam_exponent_)};
}

void SimDome::switch_on(int led) {
  if (led < 0 || led >= size())
    throw Error("simulated dome: no LED " + std::to_string(led) + " (it has " +
                std::to_string(size()) + ")");
  lit_ = led;
  ++switches_;
}

Eigen::Matrix3d SimTurntable::rig_to_sample() const {
  return turntable_rig_to_sample(angle_deg_);
}

}  // namespace btfkit::sim
