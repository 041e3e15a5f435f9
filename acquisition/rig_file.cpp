#include "acquisition/rig_file.hpp"

#include <fstream>
#include <optional>
#include <sstream>

#include <Eigen/Geometry>

#include "core/direction.hpp"
#include "core/error.hpp"
#include "core/json_io.hpp"

namespace btfkit::acquisition {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// "led<i>", the label of an LED the rig file does not name (appended, not concatenated: GCC 12
// warns falsely (-Wrestrict) on "led" + std::to_string(i) at -O3).
std::string default_led_label(size_t i) {
  std::string label = "led";
  label += std::to_string(i);
  return label;
}

fs::path beside(const fs::path& rig, const std::string& file) {
  const fs::path p(file);
  return p.is_absolute() ? p : rig.parent_path() / p;
}

RigCamera read_camera(const json& j, const fs::path& rig, size_t i) {
  const std::string ctx = "cameras[" + std::to_string(i) + "]";
  check_known_fields(j, {"id", "v4l2", "model", "model_file", "theta_deg", "phi_deg", "distance_mm", "bit_depth"}, ctx);
  RigCamera c;
  c.id = json_field_or<std::string>(j, "id", "cam" + std::to_string(i), ctx);
  c.v4l2 = json_field_or<json>(j, "v4l2", json::object(), ctx);
  if (j.contains("model_file"))
    c.model = read_json_file_as<CameraModel>(beside(rig, json_field<std::string>(j, "model_file", ctx)));
  else
    c.model = json_field<CameraModel>(j, "model", ctx);
  c.theta_deg = json_field_or<double>(j, "theta_deg", 0.0, ctx);
  c.phi_deg = json_field_or<double>(j, "phi_deg", 0.0, ctx);
  c.distance_mm = json_field_or<double>(j, "distance_mm", 450.0, ctx);
  c.bit_depth = json_field_or<int>(j, "bit_depth", 16, ctx);
  if (c.bit_depth != 8 && c.bit_depth != 16) throw Error(ctx + ": bit_depth must be 8 or 16");
  const std::string format = json_field_or<std::string>(c.v4l2, "pixel_format", "", ctx + ".v4l2");
  for (const char* mono : {"GREY", "Y10", "Y12", "Y16"})
    if (format == mono) c.channels = 1;
  if (!(c.distance_mm > 0)) throw Error(ctx + ": distance_mm must be positive");
  if (!(c.theta_deg >= 0 && c.theta_deg < 90)) throw Error(ctx + ": theta_deg must be in [0, 90)");
  return c;
}

RigDome read_dome(const json& j, const fs::path& rig) {
  check_known_fields(j, {"gpio", "leds_mm", "lp_file", "lights_file", "radius_mm"}, "dome");
  if (int(j.contains("leds_mm")) + int(j.contains("lp_file")) + int(j.contains("lights_file")) > 1)
    throw Error("dome: give one of leds_mm, lp_file and lights_file");
  RigDome d;
  d.gpio = json_field_or<json>(j, "gpio", json::object(), "dome");
  // GpioDome can drive a camera trigger and read a strobe, but the capture uses neither (it
  // free-runs the camera and gates on buffer timestamps): a rig file configuring them would
  // promise hardware synchronisation that does not happen (docs/dome-gpio.md).
  if (d.gpio.is_object()) {
    if (d.gpio.contains("trigger"))
      throw Error("dome.gpio.trigger: camera trigger lines are not supported by btfkit capture, which free-runs the "
                  "camera and never pulses a trigger; remove the key");
    if (d.gpio.contains("strobe"))
      throw Error("dome.gpio.strobe: camera strobe lines are not supported by btfkit capture, which takes fresh "
                  "frames by their buffer timestamps and never waits for a strobe; remove the key");
  }
  if (j.contains("lights_file")) {
    d.leds_mm = read_lights_file(beside(rig, json_field<std::string>(j, "lights_file", "dome")),
                                 json_field_or<double>(j, "radius_mm", 0.0, "dome"));
  } else if (j.contains("lp_file")) {
    for (auto& light : read_lp_lights(beside(rig, json_field<std::string>(j, "lp_file", "dome")),
                                      json_field<double>(j, "radius_mm", "dome"))) {
      d.leds_mm.push_back(light.position_mm);
      d.led_labels.push_back(std::move(light.name));
    }
  } else {
    for (const auto& p : json_field<std::vector<std::array<double, 3>>>(j, "leds_mm", "dome")) d.leds_mm.emplace_back(p[0], p[1], p[2]);
  }
  if (d.leds_mm.empty()) throw Error("dome: no LEDs (give leds_mm or lp_file)");
  for (const auto& p : d.leds_mm)
    if (!(p.z() > 0)) throw Error("dome: every LED must be above the sample plane (z > 0 mm)");
  for (size_t i = d.led_labels.size(); i < d.leds_mm.size(); ++i) d.led_labels.push_back(default_led_label(i));
  return d;
}

}  // namespace

std::vector<Eigen::Vector3d> read_lp_file(const fs::path& path, double radius_mm) {
  std::vector<Eigen::Vector3d> out;
  for (const auto& light : read_lp_lights(path, radius_mm)) out.push_back(light.position_mm);
  return out;
}

std::vector<LpLight> read_lp_lights(const fs::path& path, double radius_mm) {
  if (!(radius_mm > 0)) throw FileError(path, "the dome radius (radius_mm) must be positive");
  std::ifstream in(path);
  if (!in) throw FileError(path, "cannot open the light-position file");
  std::string line;
  long count = -1, line_no = 0;
  std::vector<LpLight> out;
  while (std::getline(in, line)) {
    ++line_no;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    std::istringstream ss(line);
    if (count < 0) {
      if (!(ss >> count) || count < 1) throw FileError(path, "the first line must be the number of lights", line_no);
      continue;
    }
    std::string name;
    double x = 0, y = 0, z = 0;
    if (!(ss >> name >> x >> y >> z)) throw FileError(path, "expected 'name x y z'", line_no);
    const Eigen::Vector3d d(x, y, z);
    if (std::abs(d.norm() - 1) > 1e-3 || !(z > 0))
      throw FileError(path, "the direction is not a unit vector above the plane", line_no);
    out.push_back({name, radius_mm * d.normalized()});
  }
  if (count < 0) throw FileError(path, "empty light-position file");
  if (long(out.size()) != count)
    throw FileError(path, "says " + std::to_string(count) + " lights but lists " + std::to_string(out.size()));
  return out;
}

std::vector<Eigen::Vector3d> read_lights_file(const fs::path& path, double radius_mm) {
  const json j = read_json_file(path);
  if (json_field_or<std::string>(j, "format", "", path.string()) != "btfkit-lights")
    throw FileError(path, "is not a btfkit-lights file (btfkit calibrate lights writes them)");
  const json leds = json_field<json>(j, "leds", path.string());
  if (!leds.is_array() || leds.empty() || leds.size() > 100000) throw FileError(path, "'leds' must list 1 to 100000 LEDs");
  std::vector<std::optional<Eigen::Vector3d>> by_led(leds.size());
  for (size_t i = 0; i < leds.size(); ++i) {
    const std::string ctx = "leds[" + std::to_string(i) + "]";
    try {
      const long led = json_field<long>(leds[i], "led", ctx);
      if (led < 0 || led >= long(leds.size()))
        throw Error(ctx + ": led " + std::to_string(led) + " is not in 0.." + std::to_string(leds.size() - 1) +
                    " (one entry per LED of the dome)");
      if (by_led[size_t(led)]) throw Error(ctx + ": LED " + std::to_string(led) + " is listed twice");
      if (!json_field_or<bool>(leds[i], "located", true, ctx))
        throw Error(ctx + ": LED " + std::to_string(led) + " was not located (" + leds[i].value("image", "") +
                    "): calibrate it again, or give the dome's leds_mm");
      Eigen::Vector3d p;
      if (leds[i].contains("position_mm") && !leds[i]["position_mm"].is_null()) {
        p = json_vec3_field(leds[i], "position_mm", ctx);
      } else {
        if (!(radius_mm > 0))
          throw Error(ctx + ": LED " + std::to_string(led) + " has a direction only: give the dome's radius_mm");
        const Eigen::Vector3d d = json_vec3_field(leds[i], "direction", ctx);
        if (std::abs(d.norm() - 1) > 1e-3) throw Error(ctx + ": the direction is not a unit vector");
        p = radius_mm * d.normalized();
      }
      if (!p.allFinite() || !(p.z() > 0)) throw Error(ctx + ": the LED is not above the sample plane");
      by_led[size_t(led)] = p;
    } catch (const FileError&) {
      throw;
    } catch (const Error& e) {
      throw FileError(path, e.what());
    }
  }
  std::vector<Eigen::Vector3d> out;
  for (const auto& p : by_led) out.push_back(*p);  // all set: as many distinct indices as entries
  return out;
}

RigFile read_rig_file(const fs::path& path) {
  const json j = read_json_file(path);
  RigFile r;
  r.path = path;
  try {
    check_known_fields(j, {"name", "sim", "cameras", "dome", "turntable", "board_file", "plan"}, "rig");
    r.name = json_field_or<std::string>(j, "name", path.stem().string(), "rig");
    if (j.contains("plan")) {
      const json& p = j["plan"];
      check_known_fields(p, {"exposures_us", "dark_frames", "turntable_deg"}, "plan");
      r.plan.exposures_us = json_field_or<std::vector<double>>(p, "exposures_us", {}, "plan");
      r.plan.dark_frames = json_field_or<int>(p, "dark_frames", 0, "plan");
      r.plan.turntable_deg = json_field_or<std::vector<double>>(p, "turntable_deg", {0.0}, "plan");
      if (r.plan.dark_frames < 0) throw Error("plan: dark_frames must be >= 0");
      for (double e : r.plan.exposures_us)
        if (!(e > 0)) throw Error("plan: every exposure must be positive");
    }
    if (j.contains("sim")) {
      for (const char* k : {"cameras", "dome", "turntable", "board_file"})
        if (j.contains(k)) throw Error(std::string("a simulated rig ('sim') takes its '") + k + "' from the sim configuration");
      if (j.contains("plan") && j["plan"].contains("turntable_deg"))
        throw Error("plan: a simulated rig takes turntable_deg from the sim configuration");
      r.sim = j["sim"];
      return r;
    }
    const json cams = json_field<json>(j, "cameras", "rig");
    if (!cams.is_array() || cams.empty()) throw Error("cameras: give at least one camera");
    for (size_t i = 0; i < cams.size(); ++i) r.cameras.push_back(read_camera(cams[i], path, i));
    for (size_t a = 0; a < r.cameras.size(); ++a)
      for (size_t b = a + 1; b < r.cameras.size(); ++b) {
        if (r.cameras[a].id == r.cameras[b].id) throw Error("cameras: the id '" + r.cameras[a].id + "' is used twice");
        if (r.cameras[a].bit_depth != r.cameras[b].bit_depth) throw Error("cameras: every camera must store the same bit_depth");
      }
    r.dome = read_dome(json_field<json>(j, "dome", "rig"), path);
    if (j.contains("turntable")) {
      check_known_fields(j["turntable"], {"gpio"}, "turntable");
      r.turntable = RigTurntable{json_field<json>(j["turntable"], "gpio", "turntable")};
    }
    r.board = load_board(beside(path, json_field<std::string>(j, "board_file", "rig")));
    if (r.plan.exposures_us.empty()) throw Error("plan: a real rig needs exposures_us (the exposure bracket)");
    for (double deg : r.plan.turntable_deg)
      if (deg != 0 && !r.turntable) throw Error("plan: turntable_deg turns the sample but the rig has no turntable");
  } catch (const FileError&) {
    throw;
  } catch (const std::exception& e) {
    throw FileError(path, e.what());
  }
  return r;
}

SessionHeader real_rig_header(const RigFile& rig) {
  SessionHeader h;
  h.rig_name = rig.name;
  for (const auto& c : rig.cameras) h.cameras.push_back({c.id, c.model, c.bit_depth, Transfer::Linear, c.channels});
  for (size_t i = 0; i < rig.dome->leds_mm.size(); ++i)
    h.lights.push_back({int(i), i < rig.dome->led_labels.size() ? rig.dome->led_labels[i] : default_led_label(i),
                        rig.dome->leds_mm[i]});
  for (double deg : rig.plan.turntable_deg)
    for (const auto& c : rig.cameras) {
      SessionView v;
      v.index = int(h.views.size());
      v.camera = c.id;
      v.turntable_deg = deg;
      const Eigen::Vector3d dir = direction_from_spherical({deg_to_rad(c.theta_deg), deg_to_rad(c.phi_deg)});
      v.pose = nominal_view_pose(dir, c.distance_mm, deg);
      h.views.push_back(v);
    }
  const CapturePlan plan = real_rig_plan(rig);
  h.planned_frames = plan.frame_count();
  h.generator = {{"program", "btfkit capture"},
                 {"plan", {{"exposures_us", plan.exposures_us}, {"dark_frames", plan.dark_frames}, {"turntable_deg", rig.plan.turntable_deg}}}};
  return h;
}

CapturePlan real_rig_plan(const RigFile& rig) {
  CapturePlan p;
  for (double deg : rig.plan.turntable_deg)
    for (int c = 0; c < int(rig.cameras.size()); ++c) p.views.push_back({c, deg});
  p.lights = int(rig.dome->leds_mm.size());
  p.exposures_us = rig.plan.exposures_us;
  p.dark_frames = rig.plan.dark_frames;
  return p;
}

}  // namespace btfkit::acquisition
