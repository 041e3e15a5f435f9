#pragma once
// The radiometric calibration of a rig (`btfkit calibrate radiometry`, docs/radiometry.md): what a
// perfect white diffuser (albedo 1) would read at any point of the sample under each LED, seen by
// each camera, in value per microsecond of exposure. A texture divided by it is a reflectance
// factor: 1 for a perfect white diffuser, pi times the BRDF for any other surface.
//
// Per channel c, at a point p of the sample plane (sample frame, mm):
//   W_c(p) = A_lc * B_kc * exp(F_l(q) + G_k(q)) * cos_i(p) / r(p)^2
// l the LED, k the camera; r and cos_i from the LED's position to p (the near-field fall-off,
// exact); q the point in the rig frame (the turntable's rotation undone), divided by scale_mm;
// F_l and G_k polynomials of degree 1..degree in q (no constant term: that is A and B): the LED's
// beam over the sample, and the camera's vignetting, both fixed in the rig frame. Only the product
// is determined by a white capture; how it splits between LED and camera is a convention
// (docs/radiometry.md).
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json_fwd.hpp>

namespace btfkit {

struct RadiometryModel {
  struct Led {
    int index = 0;
    Eigen::Vector3d position_mm{0, 0, 0};  // rig frame, as the white session recorded it
    Eigen::Vector3d rgb{1, 1, 1};          // A: intensity and colour (value per us at 1 mm, white)
    std::vector<double> field;             // F: one coefficient per monomial
  };
  struct Camera {
    std::string id;
    Eigen::Vector3d rgb{1, 1, 1};  // B: response to white, per channel (geometric mean over cameras 1)
    std::vector<double> field;     // G
  };
  int degree = 2;
  double scale_mm = 1;
  double white_albedo = 1;  // of the tile it was fitted from
  std::vector<Led> leds;
  std::vector<Camera> cameras;

  // Monomials q_x^a q_y^b with 1 <= a + b <= degree, in order of a + b, then b.
  static int terms(int degree) { return (degree + 1) * (degree + 2) / 2 - 1; }
  static void monomials(double qx, double qy, int degree, double* out);

  const Led* led(int index) const;                 // null if the model has no such LED
  const Camera* camera(const std::string& id) const;
  // W at `point_mm` (sample plane) for LED `led` at `light_pos_mm` (sample frame, turntable
  // applied) seen by `camera`, the sample turned by `turntable_deg`. Throws Error for an LED or
  // camera the model does not have.
  Eigen::Vector3d white(int led, const std::string& camera, const Eigen::Vector3d& light_pos_mm,
                        double turntable_deg, const Eigen::Vector2d& point_mm) const;
  void validate() const;  // throws Error: sizes of the fields, non-positive intensities
};

void to_json(nlohmann::json& j, const RadiometryModel& m);
void from_json(const nlohmann::json& j, RadiometryModel& m);

// The near-field factor cos_i / r^2 of an LED at `light_pos_mm` for the point (x, y, 0); 0 when
// the LED is below the plane.
double near_field_factor(const Eigen::Vector3d& light_pos_mm, const Eigen::Vector2d& point_mm);

}  // namespace btfkit
