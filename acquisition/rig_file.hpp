#pragma once
// The rig file (docs/acquisition.md): what a capture runs on and what it takes. Either a
// simulated rig ("sim": a btfkit sim configuration) or a real one (cameras, dome, turntable),
// and in both cases the board and the plan. Relative paths inside (board file, .lp file) are
// relative to the rig file's folder. Unknown fields are errors naming the field.
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

#include "acquisition/capture_plan.hpp"
#include "core/board.hpp"
#include "core/camera_model.hpp"
#include "core/session.hpp"

namespace btfkit::acquisition {

struct RigCamera {
  std::string id = "cam0";
  nlohmann::json v4l2 = nlohmann::json::object();  // the V4L2 camera's options (docs/camera-v4l2.md)
  CameraModel model;                 // nominal intrinsics ("model": {...} or "model_file")
  double theta_deg = 0, phi_deg = 0;  // where the camera sits, seen from the sample centre
  double distance_mm = 450;
  int bit_depth = 16;                // of the stored frames (8 or 16; the same for every camera)
  int channels = 3;                  // 1 for the mono formats (GREY, Y10, Y12, Y16), else 3
};

struct RigDome {
  nlohmann::json gpio = nlohmann::json::object();  // the GPIO dome's options (docs/dome-gpio.md)
  std::vector<Eigen::Vector3d> leds_mm;  // rig frame, one per LED in the dome's LED order
  // One per LED, the session's light labels: the names of an lp_file, else "led<i>".
  std::vector<std::string> led_labels;
};

struct RigTurntable {
  nlohmann::json gpio = nlohmann::json::object();  // the stepper's options (docs/dome-gpio.md)
};

struct RigPlan {
  std::vector<double> exposures_us;  // empty: the sim's sensor exposure (real rigs must give it)
  int dark_frames = 0;
  std::vector<double> turntable_deg{0};  // real rigs; a sim config has its own
};

struct RigFile {
  std::filesystem::path path;
  std::string name;
  std::optional<nlohmann::json> sim;  // a simulated rig: the btfkit sim configuration
  std::vector<RigCamera> cameras;
  std::optional<RigDome> dome;
  std::optional<RigTurntable> turntable;
  std::optional<Board> board;  // real rigs: "board_file", a board.json (docs/formats.md)
  RigPlan plan;
};

// Throws FileError naming the rig file (and the field) on any problem.
RigFile read_rig_file(const std::filesystem::path& path);

// A relight light-position file (.lp): a count, then "name x y z" lines of unit directions (rig
// frame); positions are the directions times `radius_mm`. The name is the LED's (often the
// image file it lit), kept as the session's light label.
struct LpLight {
  std::string name;
  Eigen::Vector3d position_mm;
};
std::vector<LpLight> read_lp_lights(const std::filesystem::path& path, double radius_mm);
// The positions only.
std::vector<Eigen::Vector3d> read_lp_file(const std::filesystem::path& path, double radius_mm);

// LED positions from a lights.json of `btfkit calibrate lights` (docs/formats.md), in LED order:
// each LED's measured position, or for one measured by its direction only, the direction times
// `radius_mm` (which must then be positive). Every LED 0..n-1 once, each located; else FileError.
std::vector<Eigen::Vector3d> read_lights_file(const std::filesystem::path& path, double radius_mm);

// The session header and the plan of a real rig: views = turntable angles x cameras.
SessionHeader real_rig_header(const RigFile& rig);
CapturePlan real_rig_plan(const RigFile& rig);

}  // namespace btfkit::acquisition
