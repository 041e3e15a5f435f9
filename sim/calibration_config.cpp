#include "sim/calibration_config.hpp"

#include <cmath>

#include <nlohmann/json.hpp>

#include "core/error.hpp"
#include "sim/config_fields.hpp"

namespace btfkit::sim {
using nlohmann::json;

std::string calibration_target_name(CalibrationTargetKind kind) {
  switch (kind) {
    case CalibrationTargetKind::RingBoard: return "board";
    case CalibrationTargetKind::Chessboard: return "chessboard";
    case CalibrationTargetKind::TagGrid: return "grid";
  }
  return "?";
}

CalibrationTargetKind parse_calibration_target(const std::string& name) {
  for (auto k : {CalibrationTargetKind::RingBoard, CalibrationTargetKind::Chessboard, CalibrationTargetKind::TagGrid})
    if (calibration_target_name(k) == name) return k;
  throw Error("sim config: calibration.target must be \"board\", \"chessboard\" or \"grid\" (got \"" + name + "\")");
}

void CalibrationCaptureConfig::validate() const {
  auto fail = [](const std::string& field, const std::string& what) {
    throw Error("sim config: calibration." + field + " " + what);
  };
  if (photos < 1 || photos > 100000) fail("photos", "must be 1..100000");
  if (!(tilt_max_deg >= 0 && tilt_max_deg <= 70)) fail("tilt_max_deg", "must be 0..70");
  if (!(roll_max_deg >= 0 && roll_max_deg <= 180)) fail("roll_max_deg", "must be 0..180");
  if (!distance_mm.empty() &&
      (distance_mm.size() != 2 || !(distance_mm[0] > 0 && distance_mm[0] <= distance_mm[1] && std::isfinite(distance_mm[1]))))
    fail("distance_mm", "must be [near, far] with 0 < near <= far (or [] for automatic)");
  if (!(margin_px >= 0 && std::isfinite(margin_px))) fail("margin_px", "must be >= 0");
  if (!(white_level > 0 && white_level <= 1)) fail("white_level", "must be in (0, 1]");
  try {
    if (target == CalibrationTargetKind::Chessboard) {
      Board b;
      b.chessboard = chessboard;
      b.validate();
    } else if (target == CalibrationTargetKind::TagGrid) {
      make_tag_grid_board(grid);
    }
  } catch (const Error& e) {
    fail(target == CalibrationTargetKind::Chessboard ? "chessboard" : "grid", std::string("is not a target: ") + e.what());
  }
}

void update_from_json(CalibrationCaptureConfig& c, const json& j) {
  ConfigFields f(j, "calibration");
  f.get("photos", c.photos);
  std::string target = calibration_target_name(c.target);
  f.get("target", target);
  c.target = parse_calibration_target(target);
  f.get("tilt_max_deg", c.tilt_max_deg);
  f.get("roll_max_deg", c.roll_max_deg);
  f.get("distance_mm", c.distance_mm);
  f.get("margin_px", c.margin_px);
  f.get("white_level", c.white_level);
  f.get("seed", c.seed);
  if (const json* cj = f.child("chessboard")) {
    ConfigFields g(*cj, "calibration.chessboard");
    g.get("columns", c.chessboard.columns);
    g.get("rows", c.chessboard.rows);
    g.get("square_mm", c.chessboard.square_mm);
  }
  if (const json* gj = f.child("grid")) {
    ConfigFields g(*gj, "calibration.grid");
    g.get("columns", c.grid.columns);
    g.get("rows", c.grid.rows);
    g.get("tag_size_mm", c.grid.tag_size_mm);
    g.get("gap_mm", c.grid.gap_mm);
    g.get("family", c.grid.family);
    g.get("first_id", c.grid.first_id);
  }
}

void to_json(json& j, const CalibrationCaptureConfig& c) {
  j = {{"photos", c.photos},
       {"target", calibration_target_name(c.target)},
       {"chessboard", {{"columns", c.chessboard.columns}, {"rows", c.chessboard.rows}, {"square_mm", c.chessboard.square_mm}}},
       {"grid", {{"columns", c.grid.columns}, {"rows", c.grid.rows}, {"tag_size_mm", c.grid.tag_size_mm},
                 {"gap_mm", c.grid.gap_mm}, {"family", c.grid.family}, {"first_id", c.grid.first_id}}},
       {"tilt_max_deg", c.tilt_max_deg},
       {"roll_max_deg", c.roll_max_deg},
       {"distance_mm", c.distance_mm},
       {"margin_px", c.margin_px},
       {"white_level", c.white_level},
       {"seed", c.seed}};
}

}  // namespace btfkit::sim
