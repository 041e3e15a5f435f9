#include "sim/sim_config.hpp"

#include <algorithm>
#include <cmath>
#include <set>

#include <nlohmann/json.hpp>

#include "core/error.hpp"
#include "sim/config_fields.hpp"
#include "sim/random.hpp"

namespace btfkit::sim {
using nlohmann::json;

CameraModel SimCameraConfig::model() const {
  CameraModel m;
  m.width = width;
  m.height = height;
  m.fx = m.fy = focal_px > 0 ? focal_px : 3.375 * width;
  m.cx = cx >= 0 ? cx : (width - 1) / 2.0 + 3;
  m.cy = cy >= 0 ? cy : (height - 1) / 2.0 - 2;
  m.distortion = distortion;
  return m;
}

CameraModel SimCameraConfig::model_of(int index, std::uint64_t seed) const {
  CameraModel m = model();
  if (!variation.any()) return m;
  const std::uint64_t key = hash_combine(seed, 0xCA3E0000ull + std::uint64_t(index));
  auto draw = [&](int k) { return standard_normal(hash_combine(key, std::uint64_t(k))); };
  m.fx *= 1 + variation.focal_fraction * draw(1);
  m.fy *= 1 + variation.focal_fraction * draw(2);
  m.cx += variation.principal_px * draw(3);
  m.cy += variation.principal_px * draw(4);
  m.distortion.k1 += variation.k1 * draw(5);
  m.distortion.k2 += variation.k2 * draw(6);
  m.distortion.p1 += variation.p * draw(7);
  m.distortion.p2 += variation.p * draw(8);
  return m;
}

std::vector<Eigen::Vector3d> SimDomeConfig::led_factors(int count, std::uint64_t seed) const {
  std::vector<Eigen::Vector3d> f;
  for (int i = 0; i < count; ++i) {
    const std::uint64_t key = hash_combine(seed, 0x1ED00000ull + std::uint64_t(i));
    // A relative spread as a normal factor, kept positive: an LED never goes dark or negative.
    auto factor = [&](double sigma, int k) { return std::max(0.2, 1 + sigma * standard_normal(hash_combine(key, std::uint64_t(k)))); };
    const double a = factor(intensity_spread, 0) * (size_t(i) < scale.size() ? scale[size_t(i)] : 1.0);
    f.emplace_back(a * factor(colour_spread, 1), a * factor(colour_spread, 2), a * factor(colour_spread, 3));
  }
  return f;
}

std::vector<Eigen::Vector3d> SimDomeConfig::true_positions(const std::vector<Eigen::Vector3d>& nominal,
                                                           std::uint64_t seed) const {
  if (position_jitter_mm == 0) return nominal;  // exactly as drawn: no arithmetic at all
  std::vector<Eigen::Vector3d> p;
  for (size_t i = 0; i < nominal.size(); ++i) {
    const std::uint64_t key = hash_combine(seed, 0x1E770000ull + std::uint64_t(i));
    auto draw = [&](int k) { return standard_normal(hash_combine(key, std::uint64_t(k))); };
    p.push_back(nominal[i] + position_jitter_mm * Eigen::Vector3d(draw(1), draw(2), draw(3)));
  }
  return p;
}

std::vector<Eigen::Vector3d> SimSpheresConfig::default_centres(const BoardLayoutOptions& b, double r) {
  // Just outside the tag ring's middle tags on the +x and -x sides (the image's long axis in a
  // view at the normal), resting on the sheet: each covers parts of about three tags.
  const double x = b.sample_width_mm / 2 + b.gap_mm + b.tag_size_mm + r / 2;
  return {Eigen::Vector3d(x, 0, r), Eigen::Vector3d(-x, 0, r)};
}

std::vector<Eigen::Vector3d> SimSpheresConfig::centres(const BoardLayoutOptions& board) const {
  return centres_mm ? *centres_mm : default_centres(board, radius_mm);
}

std::vector<Eigen::Vector3d> SimConfig::sphere_centres() const {
  return spheres ? spheres->centres(board) : std::vector<Eigen::Vector3d>{};
}

std::vector<Eigen::Vector3d> SimDirectionsConfig::directions() const {
  return ring_directions(rings.empty() ? auto_rings(count, theta_max_deg) : rings);
}

void SimConfig::validate() const {
  camera.model().validate();
  if (camera.supersampling < 1 || camera.supersampling > 16)
    throw Error("sim config: camera.supersampling must be 1..16");
  if (camera.blur_sigma_px < 0) throw Error("sim config: camera.blur_sigma_px must be >= 0");
  if (!(camera.distance_mm > 0)) throw Error("sim config: camera.distance_mm must be positive");
  if (camera.frame_rate_hz < 0) throw Error("sim config: camera.frame_rate_hz must be >= 0");
  const SimCameraVariation& v = camera.variation;
  if (!(v.focal_fraction >= 0 && v.focal_fraction < 0.2 && v.principal_px >= 0 && v.k1 >= 0 && v.k2 >= 0 && v.p >= 0))
    throw Error("sim config: camera.variation fields must be >= 0 (focal_fraction < 0.2)");
  try {
    sensor.validate();
  } catch (const Error& e) {
    throw Error(std::string("sim config: ") + e.what());
  }
  if (views.rings.empty() && views.count < 1) throw Error("sim config: views.count must be >= 1");
  if (dome.layout.rings.empty() && dome.layout.count < 1)
    throw Error("sim config: lights.count must be >= 1");
  if (!(dome.radius_mm > 0 && dome.intensity > 0))
    throw Error("sim config: lights.radius_mm and lights.intensity must be positive");
  if (!(dome.intensity_spread >= 0 && dome.intensity_spread <= 0.5 && dome.colour_spread >= 0 && dome.colour_spread <= 0.5))
    throw Error("sim config: lights.intensity_spread and lights.colour_spread must be in [0, 0.5]");
  if (!(dome.beam_exponent >= 0 && dome.beam_exponent <= 100))
    throw Error("sim config: lights.beam_exponent must be in [0, 100]");
  if (!(camera.vignetting_power >= 0 && camera.vignetting_power <= 20))
    throw Error("sim config: camera.vignetting_power must be in [0, 20]");
  if (!(material.white_albedo > 0 && material.white_albedo <= 1))
    throw Error("sim config: material.white_albedo must be in (0, 1]");
  if (turntable_deg.empty()) throw Error("sim config: turntable_deg needs at least one angle");
  if (!(truth_texels_per_mm > 0) || truth_supersampling < 1)
    throw Error("sim config: truth.texels_per_mm and truth.supersampling must be positive");
  if (!(shadow_spacing_mm >= material.spacing_mm))
    throw Error("sim config: shadow_spacing_mm must be >= material.spacing_mm");
  bool known = false;
  for (const auto& n : material_names()) known |= n == material.name;
  if (!known) {
    std::string list;
    for (const auto& n : material_names()) list += (list.empty() ? "" : ", ") + n;
    throw Error("sim config: unknown material '" + material.name + "' (built in: " + list + ")");
  }
  if (int(dome.scale.size()) > dome.layout.count)
    throw Error("sim config: lights.scale has " + std::to_string(dome.scale.size()) + " factors for " +
                std::to_string(dome.layout.count) + " LEDs");
  for (double f : dome.scale)
    if (!(f > 0 && f <= 10)) throw Error("sim config: lights.scale factors must be in (0, 10]");
  if (!(dome.position_jitter_mm >= 0 && dome.position_jitter_mm <= 50))
    throw Error("sim config: lights.position_jitter_mm must be in [0, 50]");
  if (spheres) {
    const SimSpheresConfig& sp = *spheres;
    if (!(std::isfinite(sp.radius_mm) && sp.radius_mm > 0)) throw Error("sim config: spheres.radius_mm must be positive");
    if (!(sp.reflectance >= 0 && sp.reflectance <= 1)) throw Error("sim config: spheres.reflectance must be in [0, 1]");
    if (!(sp.led_radius_mm > 0 && sp.led_radius_mm < dome.radius_mm))
      throw Error("sim config: spheres.led_radius_mm must be positive and below lights.radius_mm");
    if (!(sp.environment >= 0 && std::isfinite(sp.environment))) throw Error("sim config: spheres.environment must be >= 0");
    if (!(sp.bloom_sigma_px >= 0 && sp.bloom_sigma_px <= 50))
      throw Error("sim config: spheres.bloom.sigma_px must be in [0, 50]");
    if (!(sp.bloom_fraction >= 0 && sp.bloom_fraction <= 1))
      throw Error("sim config: spheres.bloom.fraction must be in [0, 1]");
    const auto c = sphere_centres();
    if (c.size() > 8) throw Error("sim config: spheres.centres_mm holds at most 8 spheres");
    for (size_t i = 0; i < c.size(); ++i) {
      const std::string which = "sim config: spheres.centres_mm[" + std::to_string(i) + "]";
      if (!c[i].allFinite()) throw Error(which + " must be finite");
      // A ball lies on the board or above it, never through it.
      if (c[i].z() < sp.radius_mm - 1e-9) throw Error(which + ": z must be at least the radius (the sphere above the board plane)");
      if (c[i].norm() + sp.radius_mm >= camera.distance_mm)
        throw Error(which + ": the sphere must lie well inside the camera distance");
      for (size_t k = 0; k < i; ++k)
        if ((c[i] - c[k]).norm() < 2 * sp.radius_mm)
          throw Error(which + " overlaps sphere " + std::to_string(k));
    }
  }
  views.directions();
  dome.layout.directions();
  if (calibration) calibration->validate();
}

long SimConfig::frame_count() const {
  return long(turntable_deg.size()) * long(views.directions().size()) *
         long(dome.layout.directions().size());
}

namespace {

json rings_json(const std::vector<RingSpec>& rings) {
  json a = json::array();
  for (const auto& r : rings)
    a.push_back({{"theta_deg", r.theta_deg}, {"count", r.count}, {"phi_offset_deg", r.phi_offset_deg}});
  return a;
}

void read_rings(const json& a, std::vector<RingSpec>& rings, const std::string& where) {
  if (!a.is_array()) throw Error("sim config: " + where + " must be an array");
  rings.clear();
  for (size_t i = 0; i < a.size(); ++i) {
    RingSpec r;
    ConfigFields f(a[i], where + "[" + std::to_string(i) + "]");
    f.get("theta_deg", r.theta_deg);
    f.get("count", r.count);
    f.get("phi_offset_deg", r.phi_offset_deg);
    rings.push_back(r);
  }
}

void read_directions(ConfigFields& f, SimDirectionsConfig& d, const std::string& where) {
  f.get("count", d.count);
  f.get("theta_max_deg", d.theta_max_deg);
  if (const json* r = f.child("rings")) read_rings(*r, d.rings, where + ".rings");
}

}  // namespace

void to_json(json& j, const SimConfig& c) {
  const auto& cam = c.camera;
  const auto& s = c.sensor;
  const auto& b = c.board;
  j = {{"rig_name", c.rig_name},
       {"seed", c.seed},
       {"threads", c.threads},
       {"material", {{"name", c.material.name}, {"seed", c.material.seed},
                     {"spacing_mm", c.material.spacing_mm}, {"margin_mm", c.material.margin_mm},
                     {"top_gap_mm", c.material.top_gap_mm}, {"white_albedo", c.material.white_albedo}}},
       {"camera", {{"width", cam.width}, {"height", cam.height}, {"focal_px", cam.focal_px},
                   {"cx", cam.cx}, {"cy", cam.cy},
                   {"distortion", {{"k1", cam.distortion.k1}, {"k2", cam.distortion.k2},
                                   {"k3", cam.distortion.k3}, {"p1", cam.distortion.p1},
                                   {"p2", cam.distortion.p2}}},
                   {"supersampling", cam.supersampling}, {"blur_sigma_px", cam.blur_sigma_px},
                   {"distance_mm", cam.distance_mm}, {"pose_jitter_mm", cam.pose_jitter_mm},
                   {"pose_jitter_deg", cam.pose_jitter_deg}, {"frame_rate_hz", cam.frame_rate_hz},
                   {"vignetting_power", cam.vignetting_power},
                   {"variation", {{"focal_fraction", cam.variation.focal_fraction},
                                  {"principal_px", cam.variation.principal_px}, {"k1", cam.variation.k1},
                                  {"k2", cam.variation.k2}, {"p", cam.variation.p}}}}},
       {"sensor", {{"exposure_us", s.exposure_us}, {"gain", s.gain}, {"full_well_e", s.full_well_e},
                   {"read_noise_e", s.read_noise_e}, {"e_per_radiance_s", s.e_per_radiance_s},
                   {"noise", s.noise}, {"bit_depth", s.bit_depth},
                   {"transfer", s.transfer == Transfer::SRGB ? "srgb" : "linear"},
                   {"tone_curve", s.tone_curve.name()},
                   {"black_level", s.black_level}, {"dark_current_e_per_s", s.dark_current_e_per_s},
                   {"dark_current_spread", s.dark_current_spread}}},
       {"views", {{"count", c.views.count}, {"theta_max_deg", c.views.theta_max_deg},
                  {"rings", rings_json(c.views.rings)}}},
       {"lights", {{"count", c.dome.layout.count}, {"theta_max_deg", c.dome.layout.theta_max_deg},
                   {"rings", rings_json(c.dome.layout.rings)}, {"radius_mm", c.dome.radius_mm},
                   {"intensity", c.dome.intensity}, {"intensity_spread", c.dome.intensity_spread},
                   {"colour_spread", c.dome.colour_spread}, {"beam_exponent", c.dome.beam_exponent}}},
       {"turntable_deg", c.turntable_deg},
       {"board", {{"family", b.family}, {"sample_width_mm", b.sample_width_mm},
                  {"sample_height_mm", b.sample_height_mm}, {"tag_size_mm", b.tag_size_mm},
                  {"gap_mm", b.gap_mm}, {"min_pitch_mm", b.min_pitch_mm}, {"first_id", b.first_id}}},
       {"truth", {{"texels_per_mm", c.truth_texels_per_mm}, {"supersampling", c.truth_supersampling},
                  {"white", c.truth_white}}},
       {"shadow_spacing_mm", c.shadow_spacing_mm}};
  if (c.calibration) j["calibration"] = *c.calibration;
  if (c.noise_seed != 0) j["noise_seed"] = c.noise_seed;  // absent when unset: older sessions' headers stay the same
  // Likewise the LED jitter and the spheres: written only when used.
  if (c.dome.position_jitter_mm != 0) j["lights"]["position_jitter_mm"] = c.dome.position_jitter_mm;
  if (!c.dome.scale.empty()) j["lights"]["scale"] = c.dome.scale;
  if (c.spheres) {
    const SimSpheresConfig& sp = *c.spheres;
    json o = {{"radius_mm", sp.radius_mm}, {"reflectance", sp.reflectance}, {"led_radius_mm", sp.led_radius_mm},
              {"environment", sp.environment},
              {"bloom", {{"sigma_px", sp.bloom_sigma_px}, {"fraction", sp.bloom_fraction}}}};
    if (sp.centres_mm) {
      json a = json::array();
      for (const auto& p : *sp.centres_mm) a.push_back({p.x(), p.y(), p.z()});
      o["centres_mm"] = a;
    }
    j["spheres"] = o;
  }  // absent when unset: older sessions' headers stay the same
}

void update_from_json(SimConfig& c, const json& j) {
  ConfigFields top(j, "");
  top.get("rig_name", c.rig_name);
  top.get("seed", c.seed);
  top.get("noise_seed", c.noise_seed);
  top.get("threads", c.threads);
  top.get("turntable_deg", c.turntable_deg);
  top.get("shadow_spacing_mm", c.shadow_spacing_mm);
  if (const json* m = top.child("material")) {
    if (m->is_string()) {
      c.material.name = m->get<std::string>();
    } else {
      ConfigFields f(*m, "material");
      f.get("name", c.material.name);
      f.get("seed", c.material.seed);
      f.get("spacing_mm", c.material.spacing_mm);
      f.get("margin_mm", c.material.margin_mm);
      f.get("top_gap_mm", c.material.top_gap_mm);
      f.get("white_albedo", c.material.white_albedo);
    }
  }
  if (const json* cj = top.child("camera")) {
    ConfigFields f(*cj, "camera");
    auto& cam = c.camera;
    f.get("width", cam.width);
    f.get("height", cam.height);
    f.get("focal_px", cam.focal_px);
    f.get("cx", cam.cx);
    f.get("cy", cam.cy);
    f.get("supersampling", cam.supersampling);
    f.get("blur_sigma_px", cam.blur_sigma_px);
    f.get("distance_mm", cam.distance_mm);
    f.get("pose_jitter_mm", cam.pose_jitter_mm);
    f.get("pose_jitter_deg", cam.pose_jitter_deg);
    f.get("frame_rate_hz", cam.frame_rate_hz);
    f.get("vignetting_power", cam.vignetting_power);
    if (const json* v = f.child("variation")) {
      ConfigFields g(*v, "camera.variation");
      g.get("focal_fraction", cam.variation.focal_fraction);
      g.get("principal_px", cam.variation.principal_px);
      g.get("k1", cam.variation.k1);
      g.get("k2", cam.variation.k2);
      g.get("p", cam.variation.p);
    }
    if (const json* d = f.child("distortion")) {
      ConfigFields g(*d, "camera.distortion");
      g.get("k1", cam.distortion.k1);
      g.get("k2", cam.distortion.k2);
      g.get("k3", cam.distortion.k3);
      g.get("p1", cam.distortion.p1);
      g.get("p2", cam.distortion.p2);
    }
  }
  if (const json* sj = top.child("sensor")) {
    ConfigFields f(*sj, "sensor");
    auto& s = c.sensor;
    f.get("exposure_us", s.exposure_us);
    f.get("gain", s.gain);
    f.get("full_well_e", s.full_well_e);
    f.get("read_noise_e", s.read_noise_e);
    f.get("e_per_radiance_s", s.e_per_radiance_s);
    f.get("noise", s.noise);
    f.get("bit_depth", s.bit_depth);
    f.get("black_level", s.black_level);
    f.get("dark_current_e_per_s", s.dark_current_e_per_s);
    f.get("dark_current_spread", s.dark_current_spread);
    std::string transfer = s.transfer == Transfer::SRGB ? "srgb" : "linear";
    f.get("transfer", transfer);
    if (transfer != "linear" && transfer != "srgb")
      throw Error("sim config: sensor.transfer must be \"linear\" or \"srgb\"");
    s.transfer = transfer == "srgb" ? Transfer::SRGB : Transfer::Linear;
    std::string tone_curve = s.tone_curve.name();
    f.get("tone_curve", tone_curve);
    try {
      s.tone_curve = ToneCurve::parse(tone_curve);
    } catch (const Error& e) {
      throw Error(std::string("sim config: sensor.tone_curve: ") + e.what());
    }
  }
  if (const json* vj = top.child("views")) {
    ConfigFields f(*vj, "views");
    read_directions(f, c.views, "views");
  }
  if (const json* lj = top.child("lights")) {
    ConfigFields f(*lj, "lights");
    read_directions(f, c.dome.layout, "lights");
    f.get("radius_mm", c.dome.radius_mm);
    f.get("intensity", c.dome.intensity);
    f.get("intensity_spread", c.dome.intensity_spread);
    f.get("colour_spread", c.dome.colour_spread);
    f.get("beam_exponent", c.dome.beam_exponent);
    f.get("position_jitter_mm", c.dome.position_jitter_mm);
    f.get("scale", c.dome.scale);
  }
  if (const json* sj = top.child("spheres")) {
    if (!c.spheres) c.spheres.emplace();
    SimSpheresConfig& sp = *c.spheres;
    ConfigFields f(*sj, "spheres");
    f.get("radius_mm", sp.radius_mm);
    f.get("reflectance", sp.reflectance);
    f.get("led_radius_mm", sp.led_radius_mm);
    f.get("environment", sp.environment);
    if (const json* cj = f.child("centres_mm")) {
      if (!cj->is_array()) throw Error("sim config: spheres.centres_mm must be an array of [x, y, z]");
      std::vector<Eigen::Vector3d> centres;
      for (size_t i = 0; i < cj->size(); ++i) {
        const json& p = (*cj)[i];
        if (!(p.is_array() && p.size() == 3 && p[0].is_number() && p[1].is_number() && p[2].is_number()))
          throw Error("sim config: spheres.centres_mm[" + std::to_string(i) + "] must be [x, y, z] in mm");
        centres.emplace_back(p[0].get<double>(), p[1].get<double>(), p[2].get<double>());
      }
      sp.centres_mm = centres;
    }
    if (const json* bj = f.child("bloom")) {
      ConfigFields g(*bj, "spheres.bloom");
      g.get("sigma_px", sp.bloom_sigma_px);
      g.get("fraction", sp.bloom_fraction);
    }
  }
  if (const json* bj = top.child("board")) {
    ConfigFields f(*bj, "board");
    auto& b = c.board;
    f.get("family", b.family);
    f.get("sample_width_mm", b.sample_width_mm);
    f.get("sample_height_mm", b.sample_height_mm);
    f.get("tag_size_mm", b.tag_size_mm);
    f.get("gap_mm", b.gap_mm);
    f.get("min_pitch_mm", b.min_pitch_mm);
    f.get("first_id", b.first_id);
  }
  if (const json* cj = top.child("calibration")) {
    if (!c.calibration) c.calibration.emplace();
    update_from_json(*c.calibration, *cj);
  }
  if (const json* tj = top.child("truth")) {
    ConfigFields f(*tj, "truth");
    f.get("texels_per_mm", c.truth_texels_per_mm);
    f.get("supersampling", c.truth_supersampling);
    f.get("white", c.truth_white);
  }
}

}  // namespace btfkit::sim
