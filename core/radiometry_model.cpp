#include "core/radiometry_model.hpp"

#include <cmath>

#include <nlohmann/json.hpp>

#include "core/camera_model.hpp"
#include "core/error.hpp"
#include "core/json_io.hpp"

namespace btfkit {
using nlohmann::json;

void RadiometryModel::monomials(double qx, double qy, int degree, double* out) {
  int k = 0;
  for (int d = 1; d <= degree; ++d)
    for (int b = 0; b <= d; ++b) out[k++] = std::pow(qx, d - b) * std::pow(qy, b);
}

const RadiometryModel::Led* RadiometryModel::led(int index) const {
  for (const auto& l : leds)
    if (l.index == index) return &l;
  return nullptr;
}

const RadiometryModel::Camera* RadiometryModel::camera(const std::string& id) const {
  for (const auto& c : cameras)
    if (c.id == id) return &c;
  return nullptr;
}

double near_field_factor(const Eigen::Vector3d& light_pos_mm, const Eigen::Vector2d& p) {
  const Eigen::Vector3d d = light_pos_mm - Eigen::Vector3d(p.x(), p.y(), 0);
  const double r2 = d.squaredNorm();
  if (!(d.z() > 0) || !(r2 > 0)) return 0;
  return d.z() / (r2 * std::sqrt(r2));
}

Eigen::Vector3d RadiometryModel::white(int led_index, const std::string& camera_id, const Eigen::Vector3d& light_pos_mm,
                                       double turntable_deg, const Eigen::Vector2d& point_mm) const {
  const Led* l = led(led_index);
  if (!l) throw Error("radiometry: no LED " + std::to_string(led_index) + " in the radiometric calibration");
  const Camera* c = camera(camera_id);
  if (!c) throw Error("radiometry: no camera '" + camera_id + "' in the radiometric calibration");
  const Eigen::Vector3d q = turntable_rig_to_sample(turntable_deg).transpose() *
                            Eigen::Vector3d(point_mm.x(), point_mm.y(), 0) / scale_mm;
  const int n = terms(degree);
  double m[64];
  monomials(q.x(), q.y(), degree, m);
  double e = 0;
  for (int k = 0; k < n; ++k) e += m[k] * (l->field[size_t(k)] + c->field[size_t(k)]);
  return l->rgb.cwiseProduct(c->rgb) * (std::exp(e) * near_field_factor(light_pos_mm, point_mm));
}

void RadiometryModel::validate() const {
  if (degree < 0 || degree > 6) throw Error("radiometry: degree must be in 0..6");
  if (!(scale_mm > 0) || !std::isfinite(scale_mm)) throw Error("radiometry: scale_mm must be positive");
  if (!(white_albedo > 0 && white_albedo <= 1.5)) throw Error("radiometry: white_albedo must be in (0, 1.5]");
  const size_t n = size_t(terms(degree));
  for (const auto& l : leds) {
    if (l.field.size() != n)
      throw Error("radiometry: LED " + std::to_string(l.index) + " has " + std::to_string(l.field.size()) +
                  " field coefficients, degree " + std::to_string(degree) + " needs " + std::to_string(n));
    if (!(l.rgb.minCoeff() > 0) || !l.rgb.allFinite() || !l.position_mm.allFinite())
      throw Error("radiometry: LED " + std::to_string(l.index) + " needs a positive intensity and a position");
  }
  for (const auto& c : cameras) {
    if (c.field.size() != n)
      throw Error("radiometry: camera '" + c.id + "' has " + std::to_string(c.field.size()) +
                  " field coefficients, degree " + std::to_string(degree) + " needs " + std::to_string(n));
    if (!(c.rgb.minCoeff() > 0) || !c.rgb.allFinite()) throw Error("radiometry: camera '" + c.id + "' needs a positive response");
  }
  for (const auto& l : leds)
    for (double v : l.field)
      if (!std::isfinite(v)) throw Error("radiometry: LED " + std::to_string(l.index) + " has a non-finite field");
  for (const auto& c : cameras)
    for (double v : c.field)
      if (!std::isfinite(v)) throw Error("radiometry: camera '" + c.id + "' has a non-finite field");
}

void to_json(json& j, const RadiometryModel& m) {
  json leds = json::array(), cameras = json::array();
  for (const auto& l : m.leds)
    leds.push_back({{"index", l.index}, {"position_mm", json_vec3(l.position_mm)}, {"rgb", json_vec3(l.rgb)},
                    {"field", l.field}});
  for (const auto& c : m.cameras) cameras.push_back({{"id", c.id}, {"rgb", json_vec3(c.rgb)}, {"field", c.field}});
  j = {{"format", "btfkit-radiometry"}, {"version", 1},     {"units", "value_per_us"},
       {"degree", m.degree},            {"scale_mm", m.scale_mm}, {"white_albedo", m.white_albedo},
       {"leds", leds},                  {"cameras", cameras}};
}

void from_json(const json& j, RadiometryModel& m) {
  const std::string ctx = "radiometry";
  if (json_field<std::string>(j, "format", ctx) != "btfkit-radiometry")
    throw Error("radiometry: 'format' is not \"btfkit-radiometry\"");
  if (json_field<int>(j, "version", ctx) != 1) throw Error("radiometry: unsupported version (this btfkit reads 1)");
  m.degree = json_field<int>(j, "degree", ctx);
  m.scale_mm = json_field<double>(j, "scale_mm", ctx);
  m.white_albedo = json_field<double>(j, "white_albedo", ctx);
  m.leds.clear();
  m.cameras.clear();
  const json leds = json_field<json>(j, "leds", ctx), cameras = json_field<json>(j, "cameras", ctx);
  if (!leds.is_array() || !cameras.is_array()) throw Error("radiometry: 'leds' and 'cameras' must be arrays");
  if (leds.size() > 100000 || cameras.size() > 10000) throw Error("radiometry: implausibly many LEDs or cameras");
  for (const auto& l : leds)
    m.leds.push_back({json_field<int>(l, "index", "radiometry LED"), json_vec3_field(l, "position_mm", "radiometry LED"),
                      json_vec3_field(l, "rgb", "radiometry LED"), json_field<std::vector<double>>(l, "field", "radiometry LED")});
  for (const auto& c : cameras)
    m.cameras.push_back({json_field<std::string>(c, "id", "radiometry camera"), json_vec3_field(c, "rgb", "radiometry camera"),
                         json_field<std::vector<double>>(c, "field", "radiometry camera")});
  m.validate();
}

}  // namespace btfkit
