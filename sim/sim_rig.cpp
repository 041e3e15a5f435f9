#include "sim/sim_rig.hpp"

#include <time.h>

#include <cmath>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include "core/direction.hpp"
#include "core/error.hpp"
#include "core/parallel.hpp"
#include "sim/random.hpp"
#include "sim/sim_capture.hpp"

namespace btfkit::sim {
using Eigen::Vector3d;

namespace {

// The rig is never built exactly as drawn: the true pose differs from the nominal one.
CameraPose jitter_pose(const CameraPose& nominal, double mm, double deg, std::uint64_t key) {
  Vector3d axis(standard_normal(key + 1), standard_normal(key + 2), standard_normal(key + 3));
  const double angle = deg_to_rad(deg) * standard_normal(key + 4);
  CameraPose p = nominal;
  if (axis.norm() > 0) p.R = Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix() * p.R;
  const Vector3d centre = nominal.centre() +
      mm * Vector3d(standard_normal(key + 5), standard_normal(key + 6), standard_normal(key + 7));
  p.t = -p.R * centre;
  return p;
}

std::vector<Vector3d> led_positions(const SimConfig& c) {
  std::vector<Vector3d> p;
  for (const auto& d : c.dome.layout.directions()) p.push_back(c.dome.radius_mm * d);
  return p;
}

// Keys a camera's fixed dark-current pattern: the same in every frame of the camera.
std::uint64_t dark_pattern_seed_of(std::uint64_t seed, int cam) { return hash_combine(seed, 0xDC500000ull + std::uint64_t(cam)); }

void sleep_until(std::int64_t t_ns) {
  const timespec ts{time_t(t_ns / 1'000'000'000), long(t_ns % 1'000'000'000)};
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) != 0) {
  }
}

}  // namespace

// --- camera --------------------------------------------------------------------------------------

SimRigCamera::SimRigCamera(SimRig& rig, int index) : rig_(rig), index_(index), sensor_(rig.config().sensor) {}

std::string SimRigCamera::id() const { return "cam" + std::to_string(index_); }
int SimRigCamera::width() const { return rig_.config_.camera.width; }
int SimRigCamera::height() const { return rig_.config_.camera.height; }

acquisition::Frame SimRigCamera::fresh_frame(std::int64_t changed_at_ns) {
  const long n = rig_.captures_++;
  const SimFaults& f = rig_.faults_;
  if (f.lost_device_at >= 0 && n >= f.lost_device_at) throw acquisition::CameraError("simulated camera " + id() + ": device lost");
  if (n == f.timeout_at) throw acquisition::CameraError("simulated camera " + id() + ": no frame within the timeout");
  const double rate = rig_.config_.camera.frame_rate_hz;
  const std::int64_t period = rate > 0 ? std::int64_t(1e9 / rate) : 0;
  // The frame offered first: exposed before the change (the fault), or the next one.
  std::int64_t t = std::max(acquisition::monotonic_ns(), rig_.last_frame_ns_ + period);
  if (n == f.stale_at) t = changed_at_ns - 1;
  // The freshness rule, as the V4L2 camera applies it: exposure must start a frame period after
  // the change; an earlier frame is discarded (a stale one would show the previous light).
  const std::int64_t cutoff = changed_at_ns + std::max<std::int64_t>(period, 1);
  if (t < cutoff) {
    ++stale_discarded_;
    t = cutoff;
  }
  if (period > 0) sleep_until(t + period);  // exposed for one period, then read out
  rig_.last_frame_ns_ = t;
  acquisition::Frame frame;
  frame.image = rig_.render(index_, rig_.dome_.lit(), sensor_);
  frame.t_monotonic_ns = t;
  frame.sequence = std::uint32_t(n);
  frame.exposure_us = sensor_.exposure_us;
  frame.gain = sensor_.gain;
  return frame;
}

// --- rig -----------------------------------------------------------------------------------------

SimRig::SimRig(const SimConfig& config, SimFaults faults)
    : config_((config.validate(), config)),
      faults_(faults),
      threads_(resolve_thread_count(config.threads)),
      dome_(led_positions(config), config.dome.radius_mm, config.dome.intensity,
            config.dome.led_factors(int(config.dome.layout.directions().size()), config.seed), config.dome.beam_exponent),
      renderer_(config.camera.model(), config.sensor, config.camera.supersampling, config.camera.blur_sigma_px, threads_) {
  renderer_.set_vignetting_power(config_.camera.vignetting_power);
  const Board board = make_ring_board(config_.board);
  scene_ = std::make_unique<Scene>(board, make_material(config_.material, board.sample));
  true_led_positions_ = config_.dome.true_positions(led_positions(config_), config_.seed);
  if (const auto centres = config_.sphere_centres(); !centres.empty()) {
    const SimSpheresConfig& sp = *config_.spheres;
    MirrorSpheres m;
    for (const auto& c : centres) m.spheres.push_back({c, sp.radius_mm});
    m.reflectance = sp.reflectance;
    m.led_radius_mm = sp.led_radius_mm;
    m.environment = sp.environment;
    scene_->set_mirror_spheres(std::move(m));
    renderer_.set_bloom(sp.bloom_sigma_px, sp.bloom_fraction);
  }
  const std::vector<Vector3d> view_dirs = config_.views.directions();
  for (int i = 0; i < int(view_dirs.size()); ++i) {
    cameras_.push_back(std::make_unique<SimRigCamera>(*this, i));
    true_models_.push_back(config_.camera.model_of(i, config_.seed));
  }
  header_.rig_name = config_.rig_name;
  // The header holds each camera's true model, as the rig file of a calibrated rig would.
  for (size_t i = 0; i < cameras_.size(); ++i)
    header_.cameras.push_back({cameras_[i]->id(), true_models_[i], config_.sensor.bit_depth, config_.sensor.transfer, 3});
  for (int i = 0; i < dome_.size(); ++i) header_.lights.push_back({i, dome_.label(i), dome_.position(i)});
  for (double deg : config_.turntable_deg)
    for (size_t d = 0; d < view_dirs.size(); ++d) {
      SessionView v;
      v.index = int(header_.views.size());
      v.camera = cameras_[d]->id();
      v.turntable_deg = deg;
      v.pose = nominal_view_pose(view_dirs[d], config_.camera.distance_mm, deg);
      true_poses_.push_back(jitter_pose(v.pose, config_.camera.pose_jitter_mm, config_.camera.pose_jitter_deg,
                                        hash_combine(config_.seed, 0x7000 + std::uint64_t(v.index))));
      header_.views.push_back(v);
    }
  header_.planned_frames = config_.frame_count();
  nlohmann::json generator_config = config_;
  generator_config.erase("threads");  // how fast, not what: a resume may use other threads
  header_.generator = {{"program", "btfkit sim"}, {"config", generator_config}};
}

acquisition::CapturePlan SimRig::plan() const {
  acquisition::CapturePlan p;
  const int per_angle = int(cameras_.size());
  for (double deg : config_.turntable_deg)
    for (int c = 0; c < per_angle; ++c) p.views.push_back({c, deg});
  p.lights = dome_.size();
  p.exposures_us = {config_.sensor.exposure_us};
  return p;
}

acquisition::CaptureDevices SimRig::devices() {
  acquisition::CaptureDevices d;
  for (auto& c : cameras_) d.cameras.push_back(c.get());
  d.dome = &dome_;
  d.turntable = &turntable_;
  return d;
}

int SimRig::angle_index(double deg) const {
  for (size_t a = 0; a < config_.turntable_deg.size(); ++a)
    if (config_.turntable_deg[a] == deg) return int(a);
  throw Error("simulated turntable: at " + std::to_string(deg) + " degrees, not an angle of the plan");
}

Vector3d SimRig::true_light_position(int led, double turntable_deg) const {
  return turntable_rig_to_sample(turntable_deg) * true_led_positions_.at(size_t(led));
}

const ShadowMap& SimRig::shadows(int angle, int led) {
  std::lock_guard lock(shadow_mutex_);
  auto& slot = shadows_[{angle, led}];
  if (!slot) {
    const Vector3d pos = true_light_position(led, config_.turntable_deg[size_t(angle)]);
    slot = std::make_unique<ShadowMap>(scene_->shadow_map(pos, config_.shadow_spacing_mm, threads_));
  }
  return *slot;
}

Image SimRig::render(int cam, int led, const SensorConfig& sensor) {
  const int view = view_index(cam);
  if (view != traced_view_) {
    renderer_.set_model(true_models_[size_t(cam)]);
    renderer_.set_pose(*scene_, true_poses_[size_t(view)]);
    traced_view_ = view;
  }
  if (cam != dark_pattern_camera_) {  // the pattern belongs to the camera's sensor, in every view
    const size_t values = size_t(config_.camera.width) * size_t(config_.camera.height) * 3;
    renderer_.set_dark_pattern(dark_current_pattern(config_.sensor, values, dark_pattern_seed_of(config_.seed, cam)));
    dark_pattern_camera_ = cam;
  }
  renderer_.sensor() = sensor;
  std::optional<PointLight> light;
  const long lights = dome_.size();
  std::uint64_t key = std::uint64_t(view) * std::uint64_t(lights) + std::uint64_t(led);  // = the frame number
  if (led >= 0) {
    const int angle = angle_index(turntable_.angle_deg());
    light = dome_.light(led, true_light_position(led, config_.turntable_deg[size_t(angle)]), &shadows(angle, led));
  } else {  // dark frames: noise of their own, each shot of a view's dark frames its own
    if (view != dark_view_) dark_view_ = view, dark_shot_ = 0;
    key = hash_combine(0xDA4C000000ull + std::uint64_t(view), std::uint64_t(dark_shot_++));
  }
  // Frames of a bracket at other exposures get noise of their own (the configured exposure keeps
  // the plain key, so single-exposure sessions are numbered as they always were).
  if (sensor.exposure_us != config_.sensor.exposure_us) key = hash_combine(key, std::uint64_t(std::llround(sensor.exposure_us * 1000)));
  return renderer_.capture(light, hash_combine(config_.noise_seed ? config_.noise_seed : config_.seed, key));
}

truth::TruthHeader SimRig::truth_header() const {
  truth::TruthHeader t;
  t.texture = {scene_->board().sample, config_.truth_texels_per_mm};
  t.camera = true_models_.front();
  if (config_.camera.variation.any())
    for (size_t i = 0; i < cameras_.size(); ++i) t.cameras[cameras_[i]->id()] = true_models_[i];
  t.material = config_.material.name;
  const SensorConfig& s = config_.sensor;
  nlohmann::json rgb = nlohmann::json::array();
  for (int i = 0; i < dome_.size(); ++i) {
    const Vector3d& f = dome_.rgb_factors(i);
    rgb.push_back({f.x(), f.y(), f.z()});
  }
  t.extra = {{"value_per_radiance", s.value_per_radiance()},
             {"led_intensity_rgb", rgb},
             {"beam_exponent", config_.dome.beam_exponent},
             {"black_level", s.black_level},
             {"dark_current_e_per_s", s.dark_current_e_per_s},
             {"dark_current_spread", s.dark_current_spread},
             {"vignetting_power", config_.camera.vignetting_power}};
  if (config_.material.name == "white") t.extra["white_albedo"] = config_.material.white_albedo;
  // Light calibration's answers; absent (older truth, or neither in use): the nominal positions.
  const auto& spheres = scene_->mirror_spheres().spheres;
  if (config_.dome.position_jitter_mm != 0 || !spheres.empty()) {
    nlohmann::json p = nlohmann::json::array();
    for (const Vector3d& q : true_led_positions_) p.push_back({q.x(), q.y(), q.z()});
    t.extra["led_positions_mm"] = p;
  }
  if (!spheres.empty()) {
    nlohmann::json a = nlohmann::json::array();
    for (const MirrorSphere& m : spheres)
      a.push_back({{"centre_mm", {m.centre_mm.x(), m.centre_mm.y(), m.centre_mm.z()}}, {"radius_mm", m.radius_mm}});
    t.extra["spheres"] = a;
  }
  return t;
}

void SimRig::write_truth(const FrameRecord& r, truth::TruthWriter& truth) {
  const CameraPose& pose = true_poses_.at(size_t(r.view));
  std::shared_ptr<const TruthView> texels;
  {
    std::lock_guard lock(truth_mutex_);
    auto it = texels_.find(r.view);
    if (it == texels_.end()) {
      while (texels_.size() >= 2) texels_.erase(texels_.begin());  // views come in order
      // The true camera's vignetting, of each texel's ray from its centre.
      const Vignetting vignetting{optical_axis(pose), config_.camera.vignetting_power};
      const TextureFrame frame = truth_header().texture;
      auto view = std::make_shared<TruthView>(TruthView{
          texture_samples(*scene_, pose.centre(), frame, config_.truth_supersampling, threads_, vignetting), std::nullopt});
      if (config_.truth_white)
        view->white.emplace(white_texture_samples(pose.centre(), frame, config_.truth_supersampling, threads_, vignetting));
      texels_[r.view] = texels = view;
    } else {
      texels = it->second;
    }
  }
  Image ideal;
  std::optional<Image> white;
  // The record holds the nominal position (the rig file's); everything true uses the true one.
  std::optional<Vector3d> light_pos;
  if (r.light >= 0) light_pos = true_light_position(r.light, r.turntable_deg);
  if (r.light >= 0) {
    // Frame units without black level or dark current: what a perfect dark subtraction leaves.
    auto to_frame_units = [&](Image& img) {
      for (float& px : img.pixels) px = float(px * config_.sensor.value_per_radiance() * r.exposure_us / config_.sensor.exposure_us);
    };
    const PointLight light = dome_.light(r.light, *light_pos, &shadows(angle_index(r.turntable_deg), r.light));
    ideal = texels->ideal.shade(light);
    to_frame_units(ideal);
    if (texels->white) {
      PointLight unshadowed = light;
      unshadowed.shadows = nullptr;
      white = texels->white->shade(unshadowed);
      to_frame_units(*white);
    }
  } else {
    const TextureFrame tf = truth_header().texture;
    ideal = Image(tf.width(), tf.height(), 3);
  }
  truth::FrameTruth t;
  t.frame = r.frame;
  t.homography = plane_homography(true_models_.at(size_t(camera_of_view(r.view))), pose);
  t.pose = pose;
  t.light_pos_mm = light_pos ? *light_pos : r.light_pos_mm;
  t.light_dir = light_pos ? Vector3d(light_pos->normalized()) : r.light_dir;
  t.view_dir = pose.centre().normalized();
  if (const auto& spheres = scene_->mirror_spheres().spheres; !spheres.empty()) {
    SphereImagePoints points = sphere_image_points(spheres, true_models_.at(size_t(camera_of_view(r.view))), pose, light_pos);
    t.highlights_px = std::move(points.highlights);
    t.sphere_centres_px = std::move(points.centres);
  }
  truth.write(t, ideal, white ? &*white : nullptr);
}

}  // namespace btfkit::sim
