// The radiometric model: the white it predicts against the closed form written out here, its
// file round trip, and hostile files.
#include <catch2/catch.hpp>

#include <cmath>

#include <nlohmann/json.hpp>

#include "core/error.hpp"
#include "core/radiometry_model.hpp"

using namespace btfkit;
using Catch::Matchers::Contains;

namespace {

RadiometryModel two_by_one() {
  RadiometryModel m;
  m.degree = 2;
  m.scale_mm = 40;
  m.white_albedo = 0.99;
  m.leds = {{3, {0, 0, 300}, {2e-3, 1.5e-3, 1e-3}, {0.01, -0.02, 0.03, 0.0, -0.01}},
            {5, {200, 0, 200}, {1e-3, 1e-3, 1e-3}, {0, 0, 0, 0, 0}}};
  m.cameras = {{"cam0", {1.1, 1.0, 0.9}, {-0.005, 0.004, 0.0, 0.02, 0.0}}};
  return m;
}

}  // namespace

TEST_CASE("radiometry model: monomials in order x, y, x^2, xy, y^2, ...", "[core][radiometry]") {
  REQUIRE(RadiometryModel::terms(2) == 5);
  REQUIRE(RadiometryModel::terms(3) == 9);
  double m[9];
  RadiometryModel::monomials(2, 3, 3, m);
  const double expected[9] = {2, 3, 4, 6, 9, 8, 12, 18, 27};
  for (int k = 0; k < 9; ++k) CHECK(m[k] == expected[k]);
}

TEST_CASE("radiometry model: the white is A B exp(F + G) cos / r^2, fields in the rig frame", "[core][radiometry]") {
  const RadiometryModel m = two_by_one();
  // The sample turned by 90 degrees: the sample-frame point (10, 0) is the rig-frame point (0, 10).
  const double turn = 90;
  const Eigen::Vector2d p(10, 0);
  const Eigen::Vector3d light(0, 0, 300);  // straight above (turntable applied: still above)
  const Eigen::Vector3d w = m.white(3, "cam0", light, turn, p);
  const double qx = 0, qy = 10.0 / 40;
  const double F = 0.01 * qx - 0.02 * qy + 0.03 * qx * qx + 0.0 * qx * qy - 0.01 * qy * qy;
  const double G = -0.005 * qx + 0.004 * qy + 0.0 + 0.02 * qx * qy + 0.0;
  const double r2 = 10.0 * 10 + 300.0 * 300, cos_i = 300 / std::sqrt(r2);
  const double geometric = cos_i / r2 * std::exp(F + G);
  CHECK(w[0] == Approx(2e-3 * 1.1 * geometric).epsilon(1e-12));
  CHECK(w[1] == Approx(1.5e-3 * 1.0 * geometric).epsilon(1e-12));
  CHECK(w[2] == Approx(1e-3 * 0.9 * geometric).epsilon(1e-12));
  // An LED below the plane lights nothing.
  CHECK(near_field_factor({0, 0, -5}, {0, 0}) == 0);
  CHECK(near_field_factor({0, 0, 300}, {0, 0}) == Approx(1.0 / (300.0 * 300)));
  CHECK_THROWS_WITH(m.white(4, "cam0", light, 0, p), Contains("no LED 4"));
  CHECK_THROWS_WITH(m.white(3, "cam7", light, 0, p), Contains("no camera 'cam7'"));
}

TEST_CASE("radiometry model: the file round trip, and bad files refused with what is wrong", "[core][radiometry]") {
  const RadiometryModel m = two_by_one();
  const nlohmann::json j = m;
  const RadiometryModel back = j.get<RadiometryModel>();
  CHECK(nlohmann::json(back) == j);
  const Eigen::Vector3d a = m.white(5, "cam0", {200, 0, 200}, 30, {5, -7});
  CHECK(back.white(5, "cam0", {200, 0, 200}, 30, {5, -7}) == a);

  nlohmann::json bad = j;
  bad["leds"][0]["field"] = {1.0, 2.0};
  CHECK_THROWS_WITH(bad.get<RadiometryModel>(), Contains("LED 3 has 2 field coefficients, degree 2 needs 5"));
  bad = j;
  bad["cameras"][0]["rgb"] = {1.0, -1.0, 1.0};
  CHECK_THROWS_WITH(bad.get<RadiometryModel>(), Contains("camera 'cam0' needs a positive response"));
  bad = j;
  bad["format"] = "btfkit-calibration";
  CHECK_THROWS_WITH(bad.get<RadiometryModel>(), Contains("btfkit-radiometry"));
  bad = j;
  bad["degree"] = 40;
  CHECK_THROWS_WITH(bad.get<RadiometryModel>(), Contains("degree must be in 0..6"));
  bad = j;
  bad.erase("leds");
  CHECK_THROWS_WITH(bad.get<RadiometryModel>(), Contains("missing field 'leds'"));
}
