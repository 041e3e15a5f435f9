#include "sim/sim_capture.hpp"

#include <chrono>
#include <cmath>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include "core/direction.hpp"
#include "core/ground_truth.hpp"
#include "core/parallel.hpp"
#include "core/session.hpp"
#include "sim/random.hpp"
#include "sim/sim_devices.hpp"

namespace btfkit::sim {
namespace fs = std::filesystem;
using Eigen::Vector3d;

Eigen::Matrix3d plane_homography(const CameraModel& camera, const CameraPose& pose) {
  Eigen::Matrix3d Rt;
  Rt << pose.R.col(0), pose.R.col(1), pose.t;
  Eigen::Matrix3d H = camera.K() * Rt;
  return H / H(2, 2);
}

namespace {

// Nominal pose of a camera at `dir` (rig frame), as the sample sees it after the turntable.
CameraPose nominal_pose(const Vector3d& dir, double distance, const Eigen::Matrix3d& rig_to_sample) {
  const Vector3d centre = rig_to_sample * (distance * dir);
  // Image "up" towards the zenith, except looking straight down, where it is +y of the rig.
  const Vector3d up = dir.z() > 0.9999 ? Vector3d(rig_to_sample * Vector3d::UnitY()) : Vector3d::UnitZ();
  return CameraPose::look_at(centre, Vector3d::Zero(), up);
}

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

std::uint64_t directory_bytes(const fs::path& dir) {
  std::uint64_t total = 0;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file()) total += e.file_size();
  return total;
}

}  // namespace

SimCaptureSummary run_sim_capture(const SimConfig& config, const fs::path& out_dir,
                                  const ProgressOptions& progress_options) {
  const auto start = std::chrono::steady_clock::now();
  config.validate();
  const int threads = resolve_thread_count(config.threads);
  const Board board = make_ring_board(config.board);
  const std::vector<Vector3d> view_dirs = config.views.directions();
  const std::vector<Vector3d> light_dirs = config.dome.layout.directions();
  std::vector<Vector3d> led_positions;
  for (const auto& d : light_dirs) led_positions.push_back(config.dome.radius_mm * d);

  SimCamera camera(config.camera.model(), config.sensor, config.camera.supersampling,
                   config.camera.blur_sigma_px, threads);
  SimDome dome(led_positions, config.dome.radius_mm, config.dome.intensity);
  SimTurntable turntable;

  // The plan: poses of every (turntable angle, view), nominal and true.
  SessionHeader header;
  header.rig_name = config.rig_name;
  header.cameras.push_back({"cam0", camera.model(), config.sensor.bit_depth, config.sensor.transfer, 3});
  for (int i = 0; i < dome.size(); ++i)
    header.lights.push_back({i, "led" + std::to_string(i), dome.position(i)});
  std::vector<CameraPose> true_poses;
  for (size_t a = 0; a < config.turntable_deg.size(); ++a) {
    turntable.rotate_to(config.turntable_deg[a]);
    for (const auto& d : view_dirs) {
      SessionView v;
      v.index = int(header.views.size());
      v.turntable_deg = turntable.angle_deg();
      v.pose = nominal_pose(d, config.camera.distance_mm, turntable.rig_to_sample());
      true_poses.push_back(jitter_pose(v.pose, config.camera.pose_jitter_mm,
                                       config.camera.pose_jitter_deg,
                                       hash_combine(config.seed, 0x7000 + std::uint64_t(v.index))));
      header.views.push_back(v);
    }
  }
  header.planned_frames = config.frame_count();
  header.generator = {{"program", "btfkit sim"}, {"config", config}};

  // Nothing is written until the configuration has been fully checked and the scene built.
  Scene scene(board, make_material(config.material, board.sample));
  SessionWriter writer(out_dir, header, board);
  TruthHeader truth_header;
  truth_header.texture = {board.sample, config.truth_texels_per_mm};
  truth_header.camera = camera.model();
  truth_header.material = config.material.name;
  truth_header.extra = {{"value_per_radiance", config.sensor.value_per_radiance()}};
  TruthWriter truth(out_dir, truth_header);

  ImageWriteOptions frame_format;
  frame_format.depth = config.sensor.bit_depth == 8 ? PixelDepth::U8 : PixelDepth::U16;
  frame_format.transfer = config.sensor.transfer;
  frame_format.png_compression = 1;  // noisy frames: level 1 is ~20% faster than 3, <1% larger
  const double value_scale = config.sensor.value_per_radiance();

  Progress progress("sim", header.planned_frames, "frames", progress_options);
  const size_t n_views = view_dirs.size(), n_lights = led_positions.size();
  for (size_t a = 0; a < config.turntable_deg.size(); ++a) {
    turntable.rotate_to(config.turntable_deg[a]);
    const Eigen::Matrix3d to_sample = turntable.rig_to_sample();
    std::vector<ShadowMap> shadows(n_lights);
    parallel_for(n_lights, threads, [&](size_t l) {
      shadows[l] = scene.shadow_map(to_sample * dome.position(int(l)), config.shadow_spacing_mm, 1);
    });
    for (size_t v = 0; v < n_views; ++v) {
      const size_t view_index = a * n_views + v;
      const CameraPose& pose = true_poses[view_index];
      camera.set_pose(scene, pose);
      const SampleSet texels = texture_samples(scene, pose.centre(), truth_header.texture,
                                               config.truth_supersampling, threads);
      const Eigen::Matrix3d H = plane_homography(camera.model(), pose);
      const SessionView& nominal = header.views[view_index];
      parallel_for(n_lights, threads, [&](size_t l) {
        const long frame = long(view_index * n_lights + l);
        const Vector3d light_pos = to_sample * dome.position(int(l));
        const PointLight light{light_pos, dome.radiant_intensity(), &shadows[l]};
        FrameRecord rec;
        rec.frame = frame;
        rec.camera = "cam0";
        rec.view = int(view_index);
        rec.light = int(l);
        rec.turntable_deg = nominal.turntable_deg;
        rec.view_dir = nominal.pose.centre().normalized();
        rec.light_pos_mm = light_pos;
        rec.light_dir = light_pos.normalized();
        rec.exposure_us = config.sensor.exposure_us;
        rec.gain = config.sensor.gain;
        rec.t_capture_ns = realtime_ns();
        const Image image = camera.capture(light, hash_combine(config.seed, std::uint64_t(frame)));
        writer.write_frame(rec, image, frame_format);

        Image ideal = texels.shade(light);
        for (float& px : ideal.pixels) px = float(px * value_scale);
        FrameTruth t;
        t.frame = frame;
        t.homography = H;
        t.pose = pose;
        t.light_pos_mm = light_pos;
        t.light_dir = light_pos.normalized();
        t.view_dir = pose.centre().normalized();
        truth.write(t, ideal);
        progress.advance();
      });
    }
  }
  progress.finish();
  SimCaptureSummary s;
  s.frames = header.planned_frames;
  s.bytes = directory_bytes(out_dir);
  s.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return s;
}

}  // namespace btfkit::sim
