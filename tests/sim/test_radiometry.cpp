// The simulator's radiometric non-idealities against closed forms computed here from the truth's
// own parameters: dark frames (black level, dark current and its fixed pattern per camera), LEDs
// of differing RGB intensity with a cos^m beam, cos^n vignetting, and the white reference.
#include <algorithm>
#include <cmath>
#include <string>
#include <map>
#include <vector>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "core/direction.hpp"
#include "core/session.hpp"
#include "sim/sim_capture.hpp"
#include "support/sim_fixture.hpp"
#include "truth/ground_truth.hpp"

using namespace btfkit;
using Eigen::Vector3d;

namespace {

struct Moments {
  double mean = 0, var = 0;
};
Moments moments(const std::vector<double>& v) {
  Moments m;
  for (double x : v) m.mean += x / double(v.size());
  for (double x : v) m.var += (x - m.mean) * (x - m.mean) / double(v.size() - 1);
  return m;
}
double correlation(const Image& a, const Image& b) {
  std::vector<double> x(a.pixels.begin(), a.pixels.end()), y(b.pixels.begin(), b.pixels.end());
  const Moments mx = moments(x), my = moments(y);
  double c = 0;
  for (size_t k = 0; k < x.size(); ++k) c += (x[k] - mx.mean) * (y[k] - my.mean) / double(x.size() - 1);
  return c / std::sqrt(mx.var * my.var);
}

// What a Lambertian surface of albedo `albedo` at `p` gives, in frame units without black and
// dark current, lit by the frame's LED (its true RGB factor, beam cos^m about the axis towards the
// origin, 1/r^2, cos of incidence on z) and seen along `ray` from the true camera (cos^n).
double lambert_value(const sim::SimConfig& c, const truth::GroundTruth& g, const truth::FrameTruth& t, int led, int ch,
                     const Vector3d& p, const Vector3d& ray, double albedo) {
  const double nominal = c.dome.intensity * kPi * c.dome.radius_mm * c.dome.radius_mm;
  const double rgb = g.header.extra.at("led_intensity_rgb").at(size_t(led)).at(size_t(ch)).get<double>();
  const Vector3d L = t.light_pos_mm;
  const Vector3d w = (L - p).normalized();
  const double r2 = (L - p).squaredNorm();
  const double cos_beam = w.dot(L.normalized());  // the axis points from the LED at the origin
  const Vector3d axis = t.pose.R.transpose() * Vector3d::UnitZ();
  const double cos_field = axis.dot(ray.normalized());
  return c.sensor.value_per_radiance() * albedo / kPi * nominal * rgb * std::pow(cos_beam, c.dome.beam_exponent) *
         w.z() / r2 * std::pow(cos_field, c.camera.vignetting_power);
}

// A close camera with a wide view of the window, and a small dome with narrow-beam LEDs, so that
// vignetting and the beam pattern vary by several percent over the sample.
sim::SimConfig white_config() {
  sim::SimConfig c = test::small_sim_config();
  c.material.name = "white";
  c.material.white_albedo = 0.9;
  c.camera.width = 320;
  c.camera.height = 240;
  c.camera.focal_px = 220;
  c.camera.distance_mm = 80;
  c.camera.blur_sigma_px = 0;
  c.camera.supersampling = 4;
  c.camera.vignetting_power = 4;
  c.views = {1, 0, {}};
  c.dome.layout = {3, 50, {}};
  c.dome.radius_mm = 150;
  c.dome.beam_exponent = 8;
  c.dome.intensity_spread = 0.1;
  c.dome.colour_spread = 0.05;
  c.sensor.noise = false;
  c.sensor.black_level = 0.01;
  c.sensor.dark_current_e_per_s = 1000;
  c.sensor.dark_current_spread = 0.5;
  c.truth_white = true;
  c.truth_texels_per_mm = 4;  // texels about a pixel's footprint, finely sampled
  c.truth_supersampling = 4;
  return c;
}

bool inside(const RectMm& r, const Vector3d& p, double margin) {
  return p.x() > r.x0 + margin && p.x() < r.x1 - margin && p.y() > r.y0 + margin && p.y() < r.y1 - margin;
}

}  // namespace

TEST_CASE("radiometry: dark frames hold the black level and dark current, Poisson, with a pattern fixed per camera", "[sim][radiometry][dark]") {
  test::TempDir dir("radiometry-dark");
  sim::SimConfig c = test::small_sim_config();
  c.camera.width = 160;
  c.camera.height = 120;
  c.views = {2, 30, {}};  // two cameras
  c.dome.layout = {1, 0, {}};
  c.turntable_deg = {0, 90};  // each camera again, at another angle
  c.sensor.black_level = 0.01;
  c.sensor.dark_current_e_per_s = 1000;
  c.sensor.dark_current_spread = 0.5;
  sim::SimRunOptions run;
  run.exposures_us = {5000, 20000};
  run.dark_frames = 2;
  sim::run_sim_capture(c, dir / "s", {.enabled = false}, run);
  const Session s = read_session(dir / "s");
  const truth::GroundTruth truth = truth::read_ground_truth(dir / "s");
  // dark[view][exposure] = the view's dark frames, in order.
  std::map<int, std::map<double, std::vector<Image>>> dark;
  for (const auto& f : s.frames)
    if (f.light < 0) {
      dark[f.view][f.exposure_us].push_back(load_image(s.dir / f.file));
      const Image ideal = load_image(truth.dir / truth.frame(f.frame).texture_file);
      CHECK(*std::max_element(ideal.pixels.begin(), ideal.pixels.end()) == 0.0f);  // a perfect dark subtraction leaves 0
      CHECK(truth.frame(f.frame).white_file.empty());
    }
  REQUIRE(dark.size() == 4);
  const double value_per_e = c.sensor.gain / c.sensor.full_well_e, sigma = c.sensor.dark_current_spread;
  const double read_var = c.sensor.read_noise_e * c.sensor.read_noise_e;
  std::map<double, double> same_camera;  // the closed-form correlation of two frames of a camera
  for (double exposure_us : run.exposures_us) {
    sim::SensorConfig sensor = c.sensor;
    sensor.exposure_us = exposure_us;
    const double d = c.sensor.dark_current_e_per_s * exposure_us * 1e-6;  // mean dark electrons
    const Image& a = dark[0][exposure_us].at(0);
    const Image& b = dark[0][exposure_us].at(1);
    const double n = double(a.pixels.size());
    // Mean: black + dark current; its scatter over pixels holds the pattern's variance too.
    const double pattern_var = d * d * (std::exp(sigma * sigma) - 1), noise_var = d + read_var;
    std::vector<double> va(a.pixels.begin(), a.pixels.end()), diff;
    for (size_t k = 0; k < a.pixels.size(); ++k) diff.push_back(double(a.pixels[k]) - b.pixels[k]);
    const Moments ma = moments(va), md = moments(diff);
    INFO("exposure " << exposure_us << " us: mean " << ma.mean << ", expected " << sensor.dark_value());
    CHECK(std::abs(ma.mean - sensor.dark_value()) < 4 * value_per_e * std::sqrt((pattern_var + noise_var) / n));
    CHECK(ma.var / (value_per_e * value_per_e) == Approx(pattern_var + noise_var).epsilon(0.03));
    // Two dark frames of one camera: the pattern cancels, the dark electrons' shot noise does not.
    CHECK(md.var / 2 / (value_per_e * value_per_e) == Approx(noise_var).epsilon(0.03));
    // The same pattern in every frame of a camera (other angle too), another in the other camera.
    const double same = same_camera[exposure_us] = pattern_var / (pattern_var + noise_var);
    CHECK(correlation(a, b) == Approx(same).margin(0.02));
    CHECK(correlation(a, dark[2][exposure_us].at(0)) == Approx(same).margin(0.02));  // view 2: camera 0 at 90 degrees
    CHECK(std::abs(correlation(a, dark[1][exposure_us].at(0))) < 0.02);
    CHECK(std::abs(correlation(a, dark[3][exposure_us].at(0))) < 0.02);
  }
  // The pattern does not depend on the exposure: the 5 ms and 20 ms frames share it (the
  // correlation of the same pattern under the two exposures' noise).
  CHECK(correlation(dark[0][5000].at(0), dark[0][20000].at(0)) ==
        Approx(std::sqrt(same_camera[5000] * same_camera[20000])).margin(0.02));
  for (const char* key : {"led_intensity_rgb", "beam_exponent", "black_level", "dark_current_e_per_s",
                          "dark_current_spread", "vignetting_power", "value_per_radiance"})
    CHECK(truth.header.extra.contains(key));
  CHECK(truth.header.extra.at("black_level") == c.sensor.black_level);
  CHECK(truth.header.extra.at("dark_current_e_per_s") == c.sensor.dark_current_e_per_s);
  CHECK(truth.header.extra.at("dark_current_spread") == c.sensor.dark_current_spread);
  CHECK_FALSE(truth.header.extra.contains("white_albedo"));  // pebbles
}

TEST_CASE("radiometry: LED factors scatter by the configured relative spreads, positive, per LED", "[sim][radiometry][leds]") {
  sim::SimDomeConfig d;
  CHECK(d.led_factors(5, 1) == std::vector<Eigen::Vector3d>(5, Eigen::Vector3d::Ones()));
  d.scale = {1, 0.02};  // a dim LED: exactly its factor, the others untouched
  CHECK(d.led_factors(3, 1) == std::vector<Eigen::Vector3d>{Eigen::Vector3d::Ones(), Eigen::Vector3d::Constant(0.02), Eigen::Vector3d::Ones()});
  d.scale.clear();
  d.intensity_spread = 0.1;
  d.colour_spread = 0.03;
  const auto f = d.led_factors(2000, 7);
  CHECK(f == d.led_factors(2000, 7));
  CHECK(f != d.led_factors(2000, 8));
  std::vector<double> green, red_over_green;
  for (const auto& x : f) {
    CHECK(x.minCoeff() > 0);
    green.push_back(x.y());
    red_over_green.push_back(x.x() / x.y());
  }
  // A channel: (1 + 0.1 z)(1 + 0.03 z'), sd sqrt(1.01 * 1.0009 - 1); a ratio of channels only the colour.
  const Moments g = moments(green), rg = moments(red_over_green);
  CHECK(g.mean == Approx(1).margin(0.01));
  CHECK(std::sqrt(g.var) == Approx(std::sqrt(1.01 * 1.0009 - 1)).epsilon(0.06));
  CHECK(std::sqrt(rg.var) == Approx(0.03 * std::sqrt(2)).epsilon(0.08));
}

TEST_CASE("radiometry: a white scene's photo and truth follow the closed form of LED colour, beam, 1/r^2 and vignetting", "[sim][radiometry][white]") {
  test::TempDir dir("radiometry-white");
  const sim::SimConfig c = white_config();
  sim::SimRunOptions run;
  run.dark_frames = 1;
  sim::run_sim_capture(c, dir / "s", {.enabled = false}, run);
  const Session s = read_session(dir / "s");
  const truth::GroundTruth truth = truth::read_ground_truth(dir / "s");
  const nlohmann::json& x = truth.header.extra;
  CHECK(x.at("white_albedo") == c.material.white_albedo);
  CHECK(x.at("beam_exponent") == c.dome.beam_exponent);
  CHECK(x.at("vignetting_power") == c.camera.vignetting_power);
  REQUIRE(x.at("led_intensity_rgb").size() == 3);
  CHECK(x.at("led_intensity_rgb").at(0) != x.at("led_intensity_rgb").at(1));  // the LEDs differ
  const double albedo = c.material.white_albedo, surface_z = -c.material.top_gap_mm;
  const CameraModel& cam = truth.header.camera;
  const TextureFrame& tf = truth.header.texture;
  Image dark;
  for (const auto& f : s.frames)
    if (f.light < 0) dark = load_image(s.dir / f.file);
  REQUIRE(dark.width == c.camera.width);
  int lit = 0;
  for (const auto& f : s.frames) {
    if (f.light < 0) continue;
    ++lit;
    const truth::FrameTruth& t = truth.frame(f.frame);
    REQUIRE(t.white_file == "white/" + std::string(6 - std::to_string(f.frame).size(), '0') + std::to_string(f.frame) + ".exr");
    const Image ideal = load_image(truth.dir / t.texture_file), white = load_image(truth.dir / t.white_file);
    const Image photo = load_image(s.dir / f.file);
    const Vector3d eye = t.pose.centre();
    // The truth: the white reference is the closed form at every texel (albedo 1 in z = 0), and
    // the white material reads its albedo against it, away from the window's edge (where the
    // sheet shadows it).
    double worst_white = 0, worst_ratio = 0;
    int texels = 0;
    for (int row = 0; row < tf.height(); ++row)
      for (int col = 0; col < tf.width(); ++col) {
        const Eigen::Vector2d mm = tf.mm_from_texel(col, row);
        const Vector3d p(mm.x(), mm.y(), 0);
        if (!inside(tf.rect, p, 1.0)) continue;
        ++texels;
        for (int ch = 0; ch < 3; ++ch) {
          const double expected = lambert_value(c, truth, t, f.light, ch, p, p - eye, 1.0);
          worst_white = std::max(worst_white, std::abs(white.at(col, row, ch) / expected - 1));
          worst_ratio = std::max(worst_ratio, std::abs(ideal.at(col, row, ch) / white.at(col, row, ch) / albedo - 1));
        }
      }
    // The photo, dark frame subtracted: the closed form at the point each pixel's centre ray meets.
    double worst_photo = 0, largest_vignetting = 0;
    int pixels = 0;
    const Eigen::Matrix3d Rt = t.pose.R.transpose();
    for (int j = 0; j < photo.height; ++j)
      for (int i = 0; i < photo.width; ++i) {
        const Eigen::Vector2d n = cam.undistort(cam.normalized_from_pixel(Eigen::Vector2d(i, j)));
        const Vector3d ray = Rt * Vector3d(n.x(), n.y(), 1);
        const Vector3d p = eye + (surface_z - eye.z()) / ray.z() * ray;
        if (!inside(tf.rect, p, 1.0)) continue;
        ++pixels;
        const double cos_field = 1 / std::sqrt(1 + n.squaredNorm());
        largest_vignetting = std::max(largest_vignetting, 1 - std::pow(cos_field, c.camera.vignetting_power));
        for (int ch = 0; ch < 3; ++ch) {
          const double expected = lambert_value(c, truth, t, f.light, ch, p, ray, albedo);
          worst_photo = std::max(worst_photo, std::abs((photo.at(i, j, ch) - dark.at(i, j, ch)) / expected - 1));
        }
      }
    INFO("LED " << f.light << ": white truth within " << worst_white << ", ideal/white within " << worst_ratio
                << " of the albedo, photo within " << worst_photo << " over " << pixels << " px; vignetting up to "
                << largest_vignetting);
    REQUIRE(texels > 1000);
    REQUIRE(pixels > 5000);
    CHECK(largest_vignetting > 0.08);  // the check below would see a missing cos^4
    CHECK(worst_white < 1e-3);
    CHECK(worst_ratio < 1e-3);
    CHECK(worst_photo < 2e-3);
  }
  CHECK(lit == 3);
}

TEST_CASE("radiometry: a textured material's ideal texture is what the dark-subtracted photo shows, vignetting and LED included", "[sim][radiometry][truth]") {
  // The camera's pixels and the texel rays are independent paths; with vignetting of up to 20%
  // over the window and LEDs 10% apart, an ideal texture missing either would be off on average.
  test::TempDir dir("radiometry-pebbles");
  sim::SimConfig c = white_config();
  c.material.name = "pebbles";
  c.truth_white = false;
  c.truth_texels_per_mm = 2;  // a texel covers ~2.7 px: both are averages over similar areas
  c.truth_supersampling = 3;
  sim::SimRunOptions run;
  run.dark_frames = 1;
  sim::run_sim_capture(c, dir / "s", {.enabled = false}, run);
  const Session s = read_session(dir / "s");
  const truth::GroundTruth truth = truth::read_ground_truth(dir / "s");
  const CameraModel& cam = truth.header.camera;
  const TextureFrame& tf = truth.header.texture;
  Image dark;
  for (const auto& f : s.frames)
    if (f.light < 0) dark = load_image(s.dir / f.file);
  for (const auto& f : s.frames) {
    if (f.light < 0) continue;
    const truth::FrameTruth& t = truth.frame(f.frame);
    CHECK(t.white_file.empty());
    const Image photo = load_image(s.dir / f.file), tex = load_image(truth.dir / t.texture_file);
    double sum_abs = 0, sum_photo = 0, sum = 0;
    for (int r = 2; r < tex.height - 2; ++r)
      for (int col = 2; col < tex.width - 2; ++col) {
        const Eigen::Vector2d mm = tf.mm_from_texel(col, r);
        const Vector3d u = t.homography * Vector3d(mm.x(), mm.y(), 1);
        const Eigen::Vector2d px = cam.pixel_from_normalized(
            cam.distort(cam.normalized_from_pixel(Eigen::Vector2d(u.x() / u.z(), u.y() / u.z()))));
        const int i = int(std::floor(px.x())), j = int(std::floor(px.y()));
        const double fx = px.x() - i, fy = px.y() - j;
        for (int ch = 0; ch < 3; ++ch) {
          auto v = [&](int a, int b) { return double(photo.at(a, b, ch)) - dark.at(a, b, ch); };
          const double p = (v(i, j) * (1 - fx) + v(i + 1, j) * fx) * (1 - fy) + (v(i, j + 1) * (1 - fx) + v(i + 1, j + 1) * fx) * fy;
          sum_abs += std::abs(p - tex.at(col, r, ch));
          sum_photo += p;
          sum += tex.at(col, r, ch);
        }
      }
    INFO("LED " << f.light << ": mean |photo - ideal| / mean ideal = " << sum_abs / sum << ", photo / ideal on average "
                << sum_photo / sum);
    CHECK(sum_abs / sum < 0.05);
    CHECK(sum_photo / sum == Approx(1).margin(0.01));
  }
}
