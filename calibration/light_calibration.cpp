#include "calibration/light_calibration.hpp"

#include <cmath>
#include <cstdio>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include "core/error.hpp"
#include "core/json_io.hpp"
#include "core/parallel.hpp"
#include "rectify/rectify_image.hpp"

namespace btfkit::calibration {
using Eigen::Vector3d;

void LightCalibrationOptions::validate() const {
  spheres.validate();
  if (!(max_nominal_shift_mm > 0) || !(max_nominal_angle_deg > 0))
    throw Error("calibrate lights: the nominal tolerances must be positive");
}

LightCalibration calibrate_lights(const std::vector<LightPhoto>& photos, const Board& board, const CameraModel& camera,
                                  const LightCalibrationOptions& o, const std::map<int, Vector3d>* nominal) {
  o.validate();
  if (photos.empty()) throw Error("calibrate lights: no photos");
  camera.validate();
  LightCalibration out;
  // The median of (some of) the photos: the board lit evenly, the spheres dark, no highlights.
  std::vector<Image> sampled;
  const size_t n = std::min(photos.size(), size_t(o.spheres.median_photos));
  for (size_t k = 0; k < n; ++k) {
    const LightPhoto& p = photos[k * photos.size() / n];
    sampled.push_back(load_image(p.path, p.load));
    if (sampled.back().width != camera.width || sampled.back().height != camera.height)
      throw FileError(p.path, "is " + std::to_string(sampled.back().width) + "x" + std::to_string(sampled.back().height) +
                                  ", the camera model " + std::to_string(camera.width) + "x" + std::to_string(camera.height));
  }
  std::vector<const Image*> ptrs;
  for (const Image& im : sampled) ptrs.push_back(&im);
  const Image median = median_luminance(ptrs, o.spheres.median_photos);
  sampled.clear();
  // The board's pose, measured as rectify measures it.
  rectify::RectifyOptions ro;
  rectify::Rectifier rectifier(board, camera, {board.sample, 1.0}, ro);
  const rectify::RectifiedImage r = rectifier.rectify(median);
  if (!r.pose)
    throw Error("calibrate lights: the board's pose could not be measured on the photos' median (" +
                (r.quality.reason.empty() ? std::string("no pose") : r.quality.reason) + ")");
  out.pose = *r.pose;
  out.pose_rms_px = r.pose_rms_px;
  out.spheres = find_spheres(median, camera, out.pose, board, o.spheres);

  out.leds.resize(photos.size());
  parallel_for(photos.size(), resolve_thread_count(o.threads), [&](size_t i) {
    const LightPhoto& p = photos[i];
    LedCalibration& led = out.leds[i];
    led.led = p.led;
    led.photo = p.name;
    Image photo;
    try {
      photo = load_image(p.path, p.load);
    } catch (const std::exception& e) {
      led.notes.push_back(std::string("cannot read the photo: ") + e.what());
      return;
    }
    std::vector<Ray> rays;
    std::vector<HighlightObservation> obs;
    for (size_t k = 0; k < out.spheres.size(); ++k) {
      const Sphere& s = out.spheres[k].sphere;
      const Highlight h = find_highlight(photo, camera, out.pose, s, o.highlights);
      if (!h.note.empty()) led.notes.push_back("sphere " + std::to_string(k) + ": " + h.note);
      if (!h.found) continue;
      const auto ray = highlight_ray(camera, out.pose, s, h.pixel);
      if (!ray) {
        led.notes.push_back("sphere " + std::to_string(k) + ": the highlight is off the sphere's outline");
        continue;
      }
      rays.push_back(*ray);
      obs.push_back({&camera, out.pose, s, h.pixel});
    }
    led.highlights = int(rays.size());
    if (rays.size() >= 2) {
      try {
        const RayIntersection x = closest_point(rays);
        const LedFit fit = refine_led_position(obs, x.point);
        led.position = fit.position;
        led.direction = fit.position.normalized();
        led.residual_px = fit.rms_px;
        double sq = 0;
        for (const Ray& ray : rays) {
          const Vector3d w = fit.position - ray.origin;
          sq += (w - w.dot(ray.dir) * ray.dir).squaredNorm();
        }
        led.ray_spread_mm = std::sqrt(sq / double(rays.size()));
        led.located = true;
      } catch (const Error& e) {
        led.notes.push_back(e.what());
      }
    }
    if (!led.located && !rays.empty()) {  // one sphere: the reflected ray's direction (a far LED)
      led.direction = rays.front().dir;
      led.located = true;
    }
    if (nominal && led.located) {
      const auto it = nominal->find(p.led);
      if (it != nominal->end()) {
        const Vector3d nd = it->second.normalized();
        led.from_nominal_deg = std::atan2(nd.cross(led.direction).norm(), nd.dot(led.direction)) * 180 / M_PI;
        if (led.position) led.from_nominal_mm = (*led.position - it->second).norm();
        led.flagged = *led.from_nominal_deg > o.max_nominal_angle_deg ||
                      (led.from_nominal_mm && *led.from_nominal_mm > o.max_nominal_shift_mm);
      }
    }
  });
  for (const auto& l : out.leds) out.located += l.located, out.positions += l.position.has_value();
  return out;
}

nlohmann::json lights_json(const LightCalibration& c, double radius_mm) {
  using nlohmann::json;
  json leds = json::array();
  for (const auto& l : c.leds) {
    json j = {{"image", l.photo},
              {"led", l.led},
              {"located", l.located},
              {"position_mm", l.position ? json_vec3(*l.position) : json(nullptr)},
              {"direction", l.located ? json_vec3(l.direction) : json(nullptr)},
              {"residual_px", l.position ? json(l.residual_px) : json(nullptr)},
              {"ray_spread_mm", l.position ? json(l.ray_spread_mm) : json(nullptr)},
              {"highlights", l.highlights},
              {"from_nominal_mm", l.from_nominal_mm ? json(*l.from_nominal_mm) : json(nullptr)},
              {"from_nominal_deg", l.from_nominal_deg ? json(*l.from_nominal_deg) : json(nullptr)},
              {"flagged", l.flagged},
              {"notes", l.notes}};
    leds.push_back(j);
  }
  json spheres = json::array();
  for (const auto& s : c.spheres)
    spheres.push_back({{"centre_mm", json_vec3(s.sphere.centre)}, {"radius_mm", radius_mm},
                       {"silhouette_rms_px", s.silhouette_rms_px}, {"edge_points", s.edge_points}});
  return {{"format", "btfkit-lights"}, {"version", 1}, {"frame", "sample"}, {"leds", leds}, {"spheres", spheres},
          {"camera_pose", c.pose}, {"pose_rms_px", c.pose_rms_px}, {"located", c.located}, {"positions", c.positions}};
}

std::string lights_lp(const LightCalibration& c) {
  std::string out;
  long n = 0;
  for (const auto& l : c.leds) n += l.located;
  out += std::to_string(n) + "\n";
  for (const auto& l : c.leds) {
    if (!l.located) continue;
    char buf[512];
    std::snprintf(buf, sizeof buf, "%s %.9f %.9f %.9f\n", l.photo.c_str(), l.direction.x(), l.direction.y(), l.direction.z());
    out += buf;
  }
  return out;
}

}  // namespace btfkit::calibration
