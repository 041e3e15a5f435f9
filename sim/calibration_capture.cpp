#include "sim/calibration_capture.hpp"

#include <chrono>
#include <cstdio>
#include <future>
#include <memory>
#include <optional>

#include <nlohmann/json.hpp>

#include "core/atomic_file.hpp"
#include "core/direction.hpp"
#include "core/error.hpp"
#include "core/json_io.hpp"
#include "core/parallel.hpp"
#include "sim/calibration_poses.hpp"
#include "sim/random.hpp"
#include "sim/scene.hpp"
#include "sim/sim_capture.hpp"
#include "sim/sim_devices.hpp"

namespace btfkit::sim {
namespace fs = std::filesystem;

namespace {

constexpr double kLightDistanceMm = 1e6;  // "far": irradiance constant over the target to 1e-3

// Refuses a folder that holds any part of a capture, before anything is written.
void check_new_capture_dir(const fs::path& dir) {
  for (const char* name : {"truth.json", "board.json", "photos"})
    if (fs::exists(dir / name))
      throw FileError(dir, std::string("already holds a calibration capture (") + name +
                               " exists); choose a new directory");
  if (fs::exists(dir / "session.json")) throw FileError(dir, "already holds a capture session; choose a new directory");
}

// A distant light behind the camera, on its optical axis, bright enough that the paper at the
// target's centre has the value white_level: even lighting, and the contrast a photographer
// would expose for.
PointLight light_for(const CameraPose& pose, const Eigen::Vector3d& target_centre, const SimConfig& config,
                     float paper_reflectance) {
  const Eigen::Vector3d forward = pose.R.transpose() * Eigen::Vector3d::UnitZ();
  PointLight light;
  light.position_mm = pose.centre() - kLightDistanceMm * forward;
  const Eigen::Vector3d to_light = light.position_mm - target_centre;
  const double r2 = to_light.squaredNorm(), cos_i = to_light.z() / std::sqrt(r2);
  // value = paper / pi * intensity * cos_i / r^2 * value_per_radiance
  light.intensity = config.calibration->white_level * kPi * r2 /
                    (paper_reflectance * cos_i * config.sensor.value_per_radiance());
  return light;
}

std::string photo_name(int k) {
  char name[32];
  std::snprintf(name, sizeof name, "photos/%06d.png", k);
  return name;
}

}  // namespace

Board calibration_target(const SimConfig& config) {
  if (!config.calibration) throw Error("sim config: no calibration section");
  const CalibrationCaptureConfig& c = *config.calibration;
  switch (c.target) {
    case CalibrationTargetKind::RingBoard: return make_ring_board(config.board);
    case CalibrationTargetKind::TagGrid: return make_tag_grid_board(c.grid);
    case CalibrationTargetKind::Chessboard: {
      Board b;
      b.chessboard = c.chessboard;
      b.validate();
      return b;
    }
  }
  throw Error("sim config: unknown calibration target");
}

CalibrationCaptureSummary run_calibration_capture(const SimConfig& config, const fs::path& out_dir,
                                                  const ProgressOptions& progress_options) {
  const auto start = std::chrono::steady_clock::now();
  if (!config.calibration) throw Error("sim config: no calibration section (docs/sim.md)");
  config.validate();
  const CalibrationCaptureConfig& cal = *config.calibration;
  const int threads = resolve_thread_count(config.threads);
  const CameraModel camera = config.camera.model();
  const Board board = calibration_target(config);
  // Only the ring board has a window, and through it the material; the other targets are paper.
  const BoardAppearance appearance;
  const std::unique_ptr<Scene> scene =
      cal.target == CalibrationTargetKind::RingBoard
          ? std::make_unique<Scene>(board, make_material(config.material, board.sample), appearance)
          : std::make_unique<Scene>(board, appearance);
  const RectMm sheet = scene->sheet();
  const Eigen::Vector3d sheet_centre((sheet.x0 + sheet.x1) / 2, (sheet.y0 + sheet.y1) / 2, 0);
  const std::vector<CameraPose> poses = plan_calibration_poses(camera, sheet, cal);

  check_new_capture_dir(out_dir);
  std::error_code ec;
  fs::create_directories(out_dir / "photos", ec);
  if (ec) throw FileError(out_dir, "cannot create directory: " + ec.message());
  save_board(board, out_dir / "board.json");

  CalibrationTruth truth;
  truth.camera = camera;
  truth.bit_depth = config.sensor.bit_depth;
  truth.transfer = config.sensor.transfer;
  nlohmann::json generator_config = config;
  generator_config.erase("threads");  // how fast, not what
  truth.generator = {{"program", "btfkit sim"}, {"config", generator_config}};

  ImageWriteOptions format;
  format.depth = config.sensor.bit_depth == 8 ? PixelDepth::U8 : PixelDepth::U16;
  format.transfer = config.sensor.transfer;
  format.png_compression = 1;  // noisy photos: level 1 is ~20% faster than 3, <1% larger

  SimCamera renderer(camera, config.sensor, config.camera.supersampling, config.camera.blur_sigma_px, threads);
  CalibrationCaptureSummary summary;
  summary.target = calibration_target_name(cal.target);
  Progress progress("calibration photos", long(poses.size()), "photos", progress_options);
  // A photo is encoded and stored while the next one renders (encoding is single-threaded).
  std::future<std::uint64_t> storing;
  for (size_t k = 0; k < poses.size(); ++k) {
    renderer.set_pose(*scene, poses[k]);
    const PointLight light = light_for(poses[k], sheet_centre, config, appearance.paper);
    Image photo = renderer.capture(light, hash_combine(config.seed, 0xCA1B'F000'0000ull + k));
    const std::string name = photo_name(int(k));
    if (storing.valid()) summary.bytes += storing.get(), progress.advance();
    storing = std::async(std::launch::async, [&out_dir, &format, name, photo = std::move(photo)] {
      const fs::path path = out_dir / name;
      write_atomically(path, [&](const fs::path& tmp) { save_image(photo, tmp, format); });
      return std::uint64_t(fs::file_size(path));
    });
    truth.photos.push_back({name, poses[k], plane_homography(camera, poses[k])});
  }
  if (storing.valid()) summary.bytes += storing.get(), progress.advance();
  write_json_file(out_dir / "truth.json", nlohmann::json(truth));
  fsync_path(out_dir);
  progress.finish();
  summary.photos = int(poses.size());
  summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return summary;
}

}  // namespace btfkit::sim
