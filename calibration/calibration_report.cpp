#include "calibration/calibration_report.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "core/json_io.hpp"
#include "core/session.hpp"
#include "core/xml_text.hpp"

namespace btfkit::calibration {
using nlohmann::json;
namespace {

json number_or_null(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

json pose_json(const CameraPose& p) { return json(p); }

}  // namespace

const char* lens_model_name(LensModel m) { return m == LensModel::OpenCV8 ? "opencv8" : "opencv5"; }

json calibration_report_json(const CameraCalibration& c, const CameraCalibrationOptions& o) {
  json photos = json::array();
  int used = 0;
  for (const auto& p : c.photos) {
    json j = {{"name", p.name}, {"used", p.used}, {"note", p.note}, {"corners", p.corners}, {"decoded", p.decoded}};
    if (p.used) {
      ++used;
      j["rms_px"] = p.rms_px;
      j["worst_px"] = p.worst_px;
      j["worst_id"] = p.worst_id;
      j["tilt_deg"] = p.tilt_deg;
      j["pose"] = pose_json(p.pose);
    }
    photos.push_back(j);
  }
  json parameters = json::array();
  for (const auto& p : c.parameters)
    parameters.push_back({{"name", p.name}, {"value", p.value}, {"sigma", number_or_null(p.sigma)}, {"fixed", p.fixed}});
  json uncertainty = json::array();
  for (const auto& u : c.uncertainty)
    uncertainty.push_back({{"where", u.where}, {"pixel", {u.pixel.x(), u.pixel.y()}}, {"sigma_px", number_or_null(u.sigma_px)}});
  json outliers = json::array();
  for (const auto& x : c.outliers)
    outliers.push_back({{"photo", x.photo}, {"id", x.id}, {"pixel", {x.pixel.x(), x.pixel.y()}}, {"residual_px", x.residual_px}});
  const CrossValidationReport& cv = c.cross_validation;
  json cross = {{"done", cv.done}};
  if (cv.done) {
    cross.update({{"photos", {cv.photos_a, cv.photos_b}},
                  {"max_difference_px", number_or_null(cv.max_difference_px)},
                  {"rms_difference_px", number_or_null(cv.rms_difference_px)},
                  {"predicted_rms_px", number_or_null(cv.predicted_rms_px)},
                  {"camera_a", cv.camera_a},
                  {"camera_b", cv.camera_b}});
  } else {
    cross["why_not"] = cv.why_not;
  }
  json opencv = {{"done", c.opencv.done}};
  if (c.opencv.done) {
    opencv.update({{"camera", c.opencv.camera}, {"rms_px", c.opencv.rms_px}, {"sigma", c.opencv.sigma}});
  } else if (!c.opencv.error.empty()) {
    opencv["error"] = c.opencv.error;
  }
  return {{"format", "btfkit-calibration"},
          {"version", 1},
          {"created_utc", utc_timestamp()},
          {"model", lens_model_name(o.model)},
          {"fix_aspect", o.fix_aspect},
          {"fix_principal_point", o.fix_principal_point},
          {"photos_given", c.photos.size()},
          {"photos_used", used},
          {"corner_rounds", c.rounds},
          {"initial", {{"method", c.initial.method}, {"fx", c.initial.fx}, {"fy", c.initial.fy}, {"cx", c.initial.cx}, {"cy", c.initial.cy}}},
          {"rms_px", c.bundle.rms_px},
          {"sigma0_px", c.bundle.sigma0_px},
          {"converged", c.bundle.converged},
          {"solver", c.bundle.report},
          {"parameters", parameters},
          {"projection_uncertainty", {{"points", uncertainty}, {"max_px", c.uncertainty_max_px}}},
          {"coverage", {{"cells_fraction", c.coverage}, {"reach", c.corner_reach}}},
          {"cross_validation", cross},
          {"opencv", opencv},
          {"outliers", outliers},
          {"photos", photos}};
}

json camera_file_json(const CameraCalibration& c, const CameraCalibrationOptions& o) {
  json j = c.camera;
  j["calibration"] = calibration_report_json(c, o);
  return j;
}

std::string residual_plot_svg(const CameraCalibration& c, double scale) {
  const int w = c.camera.width, h = c.camera.height;
  std::vector<double> lengths;
  for (const auto& p : c.photos)
    for (const auto& r : p.residuals) lengths.push_back(r.norm());
  if (scale <= 0) {
    double p95 = 0;
    if (!lengths.empty()) {
      const size_t k = size_t(0.95 * double(lengths.size() - 1));
      std::nth_element(lengths.begin(), lengths.begin() + long(k), lengths.end());
      p95 = lengths[k];
    }
    scale = p95 > 0 ? 0.02 * w / p95 : 1;
  }
  std::string s;
  char buf[256];
  std::snprintf(buf, sizeof buf,
                "<svg xmlns=\"http://www.w3.org/2000/svg\" viewBox=\"-20 -40 %d %d\" width=\"%d\" height=\"%d\">\n", w + 40,
                h + 60, std::min(w + 40, 1200), int(std::min(w + 40, 1200) * double(h + 60) / (w + 40)));
  s += buf;
  std::snprintf(buf, sizeof buf,
                "<rect x=\"0\" y=\"0\" width=\"%d\" height=\"%d\" fill=\"#f8f8f8\" stroke=\"#444\"/>\n"
                "<text x=\"0\" y=\"-12\" font-family=\"sans-serif\" font-size=\"%d\">reprojection residuals x%.0f "
                "(RMS %.4f px); colour: photo</text>\n",
                w, h, std::max(12, w / 60), scale, c.bundle.rms_px);
  s += buf;
  int index = 0;
  for (const auto& p : c.photos) {
    if (!p.used) continue;
    const int hue = (index++ * 137) % 360;  // neighbouring photos far apart on the colour wheel
    std::snprintf(buf, sizeof buf, "<g stroke=\"hsl(%d,70%%,40%%)\" stroke-width=\"%.1f\"><title>%s</title>\n", hue,
                  std::max(1.0, w / 800.0), xml_escape(p.name).c_str());
    s += buf;
    for (size_t k = 0; k < p.pixels.size(); ++k) {
      const Eigen::Vector2d a = p.pixels[k], b = a + scale * p.residuals[k];
      std::snprintf(buf, sizeof buf, "<line x1=\"%.1f\" y1=\"%.1f\" x2=\"%.1f\" y2=\"%.1f\"/>\n", a.x(), a.y(), b.x(), b.y());
      s += buf;
    }
    s += "</g>\n";
  }
  s += "</svg>\n";
  return s;
}

}  // namespace btfkit::calibration
