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
  if (!(min_lit_fraction >= 0 && min_lit_fraction < 1)) throw Error("calibrate lights: min_lit_fraction must be in [0, 1)");
  if (!(highlight_sigma_px > 0) || !(max_position_sigma_mm > 0))
    throw Error("calibrate lights: highlight_sigma_px and max_position_sigma_mm must be positive");
}

LightCalibration calibrate_lights(const std::vector<LightPhoto>& photos, const Board& board, const CameraModel& camera,
                                  const LightCalibrationOptions& o, const std::map<int, Vector3d>* nominal) {
  o.validate();
  if (photos.empty()) throw Error("calibrate lights: no photos");
  camera.validate();
  LightCalibration out;
  // The median of (some of) the photos: the board lit evenly, the spheres dark, no highlights.
  // A photo that cannot be read, or is not the camera's size, is left out here and reported below.
  auto load = [&](const LightPhoto& p) {
    Image im = p.prepare ? p.prepare() : load_image(p.path, p.load);
    if (im.width != camera.width || im.height != camera.height)
      throw Error("the photo is " + std::to_string(im.width) + "x" + std::to_string(im.height) + ", the camera model " +
                  std::to_string(camera.width) + "x" + std::to_string(camera.height));
    return im;
  };
  // The photos read for the median are kept for their own turn below (a merged bracket is costly).
  std::vector<std::optional<Image>> read(photos.size());
  std::vector<const Image*> ptrs;
  const size_t n = std::min(photos.size(), size_t(o.spheres.median_photos));
  for (size_t k = 0; k < n; ++k) {
    const size_t i = k * photos.size() / n;
    try {
      read[i] = load(photos[i]);
      ptrs.push_back(&*read[i]);
    } catch (const std::exception&) {
    }
  }
  if (ptrs.empty()) throw Error("calibrate lights: none of the photos can be read (" + photos.front().path.string() + ", ...)");
  const Image median = median_luminance(ptrs, o.spheres.median_photos);
  // The board's pose, measured as rectify measures it.
  rectify::RectifyOptions ro;
  rectify::Rectifier rectifier(board, camera, {board.sample, 1.0}, ro);
  const rectify::RectifiedImage r = rectifier.rectify(median);
  if (!r.pose)
    throw Error("calibrate lights: the board's pose could not be measured on the photos' median (" +
                (r.quality.reason.empty() ? std::string("no pose") : r.quality.reason) + ")");
  out.pose = *r.pose;
  out.pose_rms_px = r.pose_rms_px;
  out.spheres = find_spheres(median, camera, out.pose, board, o.spheres, &out.spheres_left_out);
  if (out.spheres.empty()) {
    std::string why;
    for (const std::string& w : out.spheres_left_out) why += (why.empty() ? "" : "; ") + w;
    throw Error("calibrate lights: no sphere could be measured: " + why);
  }
  // Each sphere's disc against its ring in the median: a photo where it is much less dark had the
  // sphere moved or taken away.
  const double median_level = lit_level(median);
  std::vector<double> median_contrast;
  for (const auto& f : out.spheres) median_contrast.push_back(disc_contrast(median, camera, out.pose, f.sphere));

  out.leds.resize(photos.size());
  parallel_for(photos.size(), resolve_thread_count(o.threads), [&](size_t i) {
    const LightPhoto& p = photos[i];
    LedCalibration& led = out.leds[i];
    led.led = p.led;
    led.photo = p.name;
    Image photo;
    try {
      photo = read[i] ? std::move(*read[i]) : load(p);
      read[i].reset();
    } catch (const std::exception& e) {
      led.notes.push_back(std::string("cannot read the photo: ") + e.what());
      return;
    }
    if (!(lit_level(photo) >= o.min_lit_fraction * median_level)) {
      led.notes.push_back("the photo is dark (nothing lit: a dark frame, or the LED did not fire?)");
      return;
    }
    led.highlight_px.resize(out.spheres.size());
    std::vector<Ray> rays;
    std::vector<HighlightObservation> obs;
    for (size_t k = 0; k < out.spheres.size(); ++k) {
      const Sphere& s = out.spheres[k].sphere;
      const std::string which = "sphere " + std::to_string(k) + ": ";
      const double contrast = disc_contrast(photo, camera, out.pose, s);
      if (std::isfinite(median_contrast[k]) && !(contrast <= 0.5 * (median_contrast[k] + 1))) {
        led.notes.push_back(which + "not in this photo (its disc is as bright as the board around it: moved or "
                            "taken away?); left out");
        continue;
      }
      const Highlight h = find_highlight(photo, camera, out.pose, s, o.highlights);
      if (h.found && h.blobs > 1) {
        led.notes.push_back(which + std::to_string(h.blobs) +
                            " highlights (two lights on, or a reflection of something bright?); left out");
        continue;
      }
      if (!h.note.empty()) led.notes.push_back(which + h.note);
      if (!h.found) continue;
      const auto ray = highlight_ray(camera, out.pose, s, h.pixel);
      if (!ray) {
        led.notes.push_back("sphere " + std::to_string(k) + ": the highlight is off the sphere's outline");
        continue;
      }
      rays.push_back(*ray);
      obs.push_back({&camera, out.pose, s, h.pixel});
      led.highlight_px[k] = h.pixel;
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
        led.position_sigma_mm = fit.mm_per_px * o.highlight_sigma_px;
        if (!(led.position_sigma_mm <= o.max_position_sigma_mm)) {
          led.flagged = true;
          char buf[320];
          std::snprintf(buf, sizeof buf,
                        "the position is poorly determined (+-%.0f mm for %.2g px of highlight error): the LED is "
                        "nearly in line with the spheres (add a sphere off their line); its direction is sound",
                        std::min(led.position_sigma_mm, 1e6), o.highlight_sigma_px);
          led.notes.push_back(buf);
        }
        led.located = true;
      } catch (const Error& e) {
        led.notes.push_back(e.what());
      }
    }
    const auto it = nominal ? nominal->find(p.led) : std::map<int, Vector3d>::const_iterator{};
    const bool has_nominal = nominal && it != nominal->end();
    if (!led.located && !rays.empty()) {
      // One ray: the LED lies along it. At the nominal distance from the sample centre when the rig
      // gives one (the ray starts on the sphere, off the centre); else the ray's own direction
      // (right for an LED far away compared with the sphere's offset).
      const Ray& ray = rays.front();
      led.direction = ray.dir;
      if (has_nominal) {
        const double b = ray.origin.dot(ray.dir), c = ray.origin.squaredNorm() - it->second.squaredNorm();
        if (b * b - c >= 0 && -b + std::sqrt(b * b - c) > 0)
          led.direction = (ray.origin + (-b + std::sqrt(b * b - c)) * ray.dir).normalized();
      }
      led.located = true;
    }
    if (has_nominal && led.located) {
      const Vector3d nd = it->second.normalized();
      led.from_nominal_deg = std::atan2(nd.cross(led.direction).norm(), nd.dot(led.direction)) * 180 / M_PI;
      if (led.position) led.from_nominal_mm = (*led.position - it->second).norm();
      if (*led.from_nominal_deg > o.max_nominal_angle_deg || (led.from_nominal_mm && *led.from_nominal_mm > o.max_nominal_shift_mm)) {
        led.flagged = true;
        led.notes.push_back("far from its nominal position (a wrong rig file, or an LED that moved?)");
      }
    }
  });
  for (const auto& l : out.leds) out.located += l.located, out.positions += l.position.has_value();
  return out;
}

SessionLightPhotos session_light_photos(const Session& session, int view, const SessionMergeOptions& merge) {
  SessionLightPhotos out;
  for (const auto& f : session.frames)
    if (view < 0 && f.light >= 0) view = f.view;
  out.view = view;
  const SessionInputs in = session_inputs(session, merge);
  for (const rectify::BatchInput& b : in.inputs) {
    const rectify::FrameContext& c = b.context;
    if (!c.view || *c.view != view || !c.light || *c.light < 0 || out.nominal.count(*c.light)) continue;
    LightPhoto p{b.path, b.source, *c.light, b.load, {}};
    if (b.prepare) {
      p.prepare = [prepare = b.prepare] { return prepare().photo; };
      out.brackets += b.sources.is_array() && b.sources.size() > 1;
    }
    out.photos.push_back(std::move(p));
    out.nominal[*c.light] = c.light_pos_mm ? *c.light_pos_mm : Vector3d::Zero();
    out.camera = b.camera;
  }
  if (out.photos.empty()) throw Error("calibrate lights: the session has no lit frame of view " + std::to_string(view));
  return out;
}

nlohmann::json lights_json(const LightCalibration& c, double radius_mm) {
  using nlohmann::json;
  json leds = json::array();
  for (const auto& l : c.leds) {
    json highlights = json::array();
    for (const auto& h : l.highlight_px) highlights.push_back(h ? json::array({h->x(), h->y()}) : json(nullptr));
    json j = {{"image", l.photo},
              {"led", l.led},
              {"located", l.located},
              {"position_mm", l.position ? json_vec3(*l.position) : json(nullptr)},
              {"direction", l.located ? json_vec3(l.direction) : json(nullptr)},
              {"residual_px", l.position ? json(l.residual_px) : json(nullptr)},
              {"ray_spread_mm", l.position ? json(l.ray_spread_mm) : json(nullptr)},
              {"position_sigma_mm", l.position ? json(l.position_sigma_mm) : json(nullptr)},
              {"highlights", l.highlights},
              {"highlights_px", highlights},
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
          {"spheres_left_out", c.spheres_left_out}, {"camera_pose", c.pose}, {"pose_rms_px", c.pose_rms_px},
          {"located", c.located}, {"positions", c.positions}};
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
