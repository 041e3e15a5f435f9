#include "core/camera_model.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <string_view>

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <nlohmann/json.hpp>

#include "core/direction.hpp"
#include "core/error.hpp"
#include "core/image.hpp"

namespace btfkit {

namespace {

// Messages are built by appending only: GCC 12 at -O3 warns falsely (-Wrestrict, GCC bug 105329)
// on "literal" + std::string temporaries, and warnings are errors.
std::string to_text(double v) {
  char buf[32];
  const auto end = std::to_chars(buf, buf + sizeof buf, v).ptr;  // shortest round-trip form
  return std::string(buf, end);
}
std::string to_text(int v) { return std::to_string(v); }
std::string_view to_text(std::string_view s) { return s; }

template <typename... Parts>
std::string message(const Parts&... parts) {
  std::string s;
  ((s += to_text(parts)), ...);
  return s;
}

// A value and its derivatives with respect to the undistorted point (x, y): forward-mode
// automatic differentiation of distort_normalized, exact, and small enough to stay in registers.
// Eigen's AutoDiffScalar builds expression templates: in the sanitizer build, rectify's "fewer
// usable tags" test took 127 s with it, 24 s with this. Constants convert implicitly, with zero
// derivatives.
struct Dual {
  double v = 0, dx = 0, dy = 0;
  Dual(double value = 0) : v(value) {}  // implicit: the formula's constants
  Dual(double value, double ddx, double ddy) : v(value), dx(ddx), dy(ddy) {}
};
Dual operator+(const Dual& a, const Dual& b) { return {a.v + b.v, a.dx + b.dx, a.dy + b.dy}; }
Dual operator*(const Dual& a, const Dual& b) { return {a.v * b.v, a.dx * b.v + a.v * b.dx, a.dy * b.v + a.v * b.dy}; }
Dual operator/(const Dual& a, const Dual& b) {
  const double q = a.v / b.v;
  return {q, (a.dx - q * b.dx) / b.v, (a.dy - q * b.dy) / b.v};
}

// Field access for from_json: every failure names the object and the field.
const nlohmann::json& require_field(const nlohmann::json& j, const char* object, const char* key,
                                    const std::string& path) {
  if (!j.is_object()) throw Error(message(object, ": expected a JSON object"));
  const auto it = j.find(key);
  if (it == j.end()) throw Error(message(object, ": missing field '", path, "'"));
  return *it;
}

double number_field(const nlohmann::json& j, const char* object, const char* key,
                    const std::string& prefix = "") {
  const std::string path = prefix + key;
  const nlohmann::json& v = require_field(j, object, key, path);
  if (!v.is_number()) throw Error(message(object, ": field '", path, "' must be a number"));
  return v.get<double>();
}

int int_field(const nlohmann::json& j, const char* object, const char* key) {
  const nlohmann::json& v = require_field(j, object, key, key);
  const std::string bad = message(object, ": field '", key, "' must be an integer");
  if (!v.is_number_integer()) throw Error(bad);
  // get<int>() would silently wrap out-of-range values, so check in 64 bits first.
  constexpr std::int64_t lo = std::numeric_limits<int>::min(), hi = std::numeric_limits<int>::max();
  const bool in_range = v.is_number_unsigned()
                            ? v.get<std::uint64_t>() <= static_cast<std::uint64_t>(hi)
                            : v.get<std::int64_t>() >= lo && v.get<std::int64_t>() <= hi;
  if (!in_range) throw Error(message(bad, " within the range of int"));
  return v.get<int>();
}

Eigen::Vector3d vector3_from_json(const nlohmann::json& v, const std::string& where) {
  if (!v.is_array() || v.size() != 3) throw Error(message(where, " must be an array of 3 numbers"));
  Eigen::Vector3d out;
  for (int i = 0; i < 3; ++i) {
    if (!v[i].is_number()) throw Error(message(where, " must be an array of 3 numbers"));
    out[i] = v[i].get<double>();
  }
  return out;
}

}  // namespace

Distortion Distortion::from_opencv_order(const double* c, int n) {
  if (n != 4 && n != 5 && n != 8) throw Error(message("distortion: ", n, " coefficients (OpenCV takes 4, 5 or 8)"));
  Distortion d;
  d.k1 = c[0], d.k2 = c[1], d.p1 = c[2], d.p2 = c[3];
  if (n >= 5) d.k3 = c[4];
  if (n == 8) d.k4 = c[5], d.k5 = c[6], d.k6 = c[7];
  return d;
}

Eigen::Matrix3d CameraModel::K() const {
  Eigen::Matrix3d k;
  k << fx, 0, cx,  //
      0, fy, cy,   //
      0, 0, 1;
  return k;
}

Eigen::Vector2d CameraModel::distort(const Eigen::Vector2d& undistorted) const {
  const std::array<double, 8> d = distortion.opencv_order();
  Eigen::Vector2d out;
  distort_normalized<double>(d.data(), undistorted.x(), undistorted.y(), out.x(), out.y());
  return out;
}

Eigen::Vector2d CameraModel::distort(const Eigen::Vector2d& undistorted, Eigen::Matrix2d& jacobian) const {
  // The coefficients stay plain doubles: only the derivatives with respect to (x, y) are wanted.
  const std::array<double, 8> d = distortion.opencv_order();
  const Dual x(undistorted.x(), 1, 0), y(undistorted.y(), 0, 1);
  Dual xd, yd;
  distort_normalized(d.data(), x, y, xd, yd);
  jacobian << xd.dx, xd.dy, yd.dx, yd.dy;
  return {xd.v, yd.v};
}

Eigen::Vector2d CameraModel::undistort(const Eigen::Vector2d& distorted) const {
  // Distortion is a small perturbation of the identity, so the distorted point is a good start.
  return undistort(distorted, distorted);
}

Eigen::Vector2d CameraModel::undistort(const Eigen::Vector2d& distorted, const Eigen::Vector2d& start) const {
  if (!distorted.allFinite()) throw Error("undistort: point is not finite");
  if (distortion.is_zero()) return distorted;
  constexpr int kMaxIterations = 50;
  // Absolute in normalised coordinates (which are O(1) over an image), relative beyond that.
  const double tolerance = 1e-14 * std::max(1.0, distorted.norm());
  Eigen::Vector2d u = start.allFinite() ? start : distorted;
  Eigen::Matrix2d jacobian;
  bool converged = false;
  for (int i = 0; i < kMaxIterations && !converged; ++i) {
    const Eigen::Vector2d residual = distort(u, jacobian) - distorted;
    if (residual.norm() <= tolerance) {
      converged = true;
      break;
    }
    if (!(std::abs(jacobian.determinant()) > 1e-300)) break;  // singular or NaN
    const Eigen::Vector2d step = jacobian.inverse() * residual;
    u -= step;
    if (!u.allFinite()) break;
    // At the rounding floor the residual can stall just above tolerance; a negligible step means
    // Newton has converged all the same.
    converged = step.norm() <= tolerance;
  }
  // Formatted only on failure: undistort runs per pixel when maps are built.
  auto where = [&] { return message("(", distorted.x(), ", ", distorted.y(), ")"); };
  if (!converged) {
    throw Error(message("undistort: Newton iteration did not converge for normalised point ", where(),
                        "; is the distortion monotone there?"));
  }
  // The Jacobian is symmetric; where it is not positive definite the model has folded over
  // (e.g. strong barrel distortion past its maximum radius), so this root is not the ray that
  // formed the pixel even though it distorts onto it.
  if (!(jacobian(0, 0) > 0 && jacobian.determinant() > 0)) {
    throw Error(message("undistort: normalised point ", where(),
                        " lies beyond the fold of the distortion model"));
  }
  return u;
}

Eigen::Vector2d CameraModel::project(const Eigen::Vector3d& p_camera) const {
  if (!(p_camera.z() > 0)) {
    throw Error(message("project: point is not in front of the camera (z = ", p_camera.z(), ")"));
  }
  const Eigen::Vector2d n(p_camera.x() / p_camera.z(), p_camera.y() / p_camera.z());
  return pixel_from_normalized(distort(n));
}

Eigen::Vector3d CameraModel::unproject(const Eigen::Vector2d& pixel) const {
  const Eigen::Vector2d n = undistort(normalized_from_pixel(pixel));
  return {n.x(), n.y(), 1.0};
}

Eigen::Vector2d CameraModel::pixel_from_normalized(const Eigen::Vector2d& n) const {
  return {fx * n.x() + cx, fy * n.y() + cy};
}

Eigen::Vector2d CameraModel::normalized_from_pixel(const Eigen::Vector2d& px) const {
  return {(px.x() - cx) / fx, (px.y() - cy) / fy};
}

void CameraModel::validate() const {
  if (width <= 0 || height <= 0) {
    throw Error(message("camera: image size must be positive (got ", width, "x", height, ")"));
  }
  if (std::uint64_t(width) * std::uint64_t(height) > max_image_pixels())
    throw Error(message("camera: ", width, "x", height, " pixels is more than the ", std::to_string(max_image_pixels()),
                        " an image may have (BTFKIT_MAX_IMAGE_PIXELS raises the limit)"));
  const auto check_finite = [](double v, const char* name) {
    if (!std::isfinite(v)) throw Error(message("camera: ", name, " is not finite"));
  };
  check_finite(fx, "fx");
  check_finite(fy, "fy");
  check_finite(cx, "cx");
  check_finite(cy, "cy");
  check_finite(distortion.k1, "distortion.k1");
  check_finite(distortion.k2, "distortion.k2");
  check_finite(distortion.k3, "distortion.k3");
  check_finite(distortion.p1, "distortion.p1");
  check_finite(distortion.p2, "distortion.p2");
  check_finite(distortion.k4, "distortion.k4");
  check_finite(distortion.k5, "distortion.k5");
  check_finite(distortion.k6, "distortion.k6");
  if (fx <= 0 || fy <= 0) {
    throw Error(
        message("camera: focal lengths must be positive (got fx = ", fx, ", fy = ", fy, ")"));
  }
}

Eigen::Matrix3d turntable_rig_to_sample(double turntable_deg) {
  return Eigen::AngleAxisd(-deg_to_rad(turntable_deg), Eigen::Vector3d::UnitZ()).toRotationMatrix();
}

CameraPose nominal_view_pose(const Eigen::Vector3d& dir, double distance_mm, double turntable_deg) {
  const Eigen::Matrix3d to_sample = turntable_rig_to_sample(turntable_deg);
  const Eigen::Vector3d up = dir.z() > 0.9999 ? Eigen::Vector3d(to_sample * Eigen::Vector3d::UnitY()) : Eigen::Vector3d::UnitZ();
  return CameraPose::look_at(to_sample * (distance_mm * dir), Eigen::Vector3d::Zero(), up);
}

CameraPose CameraPose::look_at(const Eigen::Vector3d& centre, const Eigen::Vector3d& target,
                               const Eigen::Vector3d& up) {
  if (!centre.allFinite() || !target.allFinite()) {
    throw Error("look_at: centre and target must be finite");
  }
  const Eigen::Vector3d z = checked_direction(target - centre, "look_at: viewing direction");
  const Eigen::Vector3d u = checked_direction(up, "look_at: up");
  // Image y points down, so the camera's y axis is -up made orthogonal to z; then x = y × z, i.e.
  // x = normalize(z × up), gives a right-handed frame.
  const Eigen::Vector3d side = z.cross(u);
  const double sin_angle = side.norm();
  if (sin_angle < 1e-9) throw Error("look_at: up is parallel to the viewing direction");
  const Eigen::Vector3d x = side / sin_angle;
  const Eigen::Vector3d y = z.cross(x);
  CameraPose pose;
  pose.R.row(0) = x.transpose();
  pose.R.row(1) = y.transpose();
  pose.R.row(2) = z.transpose();
  pose.t = -pose.R * centre;
  return pose;
}

void to_json(nlohmann::json& j, const CameraModel& c) {
  j = nlohmann::json{{"width", c.width},
                     {"height", c.height},
                     {"fx", c.fx},
                     {"fy", c.fy},
                     {"cx", c.cx},
                     {"cy", c.cy},
                     {"distortion",
                      {{"k1", c.distortion.k1},
                       {"k2", c.distortion.k2},
                       {"k3", c.distortion.k3},
                       {"p1", c.distortion.p1},
                       {"p2", c.distortion.p2}}}};
  if (c.distortion.is_rational()) {
    j["distortion"]["k4"] = c.distortion.k4;
    j["distortion"]["k5"] = c.distortion.k5;
    j["distortion"]["k6"] = c.distortion.k6;
  }
}

void from_json(const nlohmann::json& j, CameraModel& c) {
  constexpr const char* kObject = "camera";
  // Fill a copy so that `c` is untouched when the input is rejected.
  CameraModel m;
  m.width = int_field(j, kObject, "width");
  m.height = int_field(j, kObject, "height");
  m.fx = number_field(j, kObject, "fx");
  m.fy = number_field(j, kObject, "fy");
  m.cx = number_field(j, kObject, "cx");
  m.cy = number_field(j, kObject, "cy");
  const nlohmann::json& d = require_field(j, kObject, "distortion", "distortion");
  if (!d.is_object()) throw Error("camera: field 'distortion' must be an object");
  m.distortion.k1 = number_field(d, kObject, "k1", "distortion.");
  m.distortion.k2 = number_field(d, kObject, "k2", "distortion.");
  m.distortion.k3 = number_field(d, kObject, "k3", "distortion.");
  m.distortion.p1 = number_field(d, kObject, "p1", "distortion.");
  m.distortion.p2 = number_field(d, kObject, "p2", "distortion.");
  for (auto [key, field] : {std::pair{"k4", &Distortion::k4}, {"k5", &Distortion::k5}, {"k6", &Distortion::k6}})
    if (d.contains(key)) m.distortion.*field = number_field(d, kObject, key, "distortion.");
  m.validate();
  c = m;
}

void to_json(nlohmann::json& j, const CameraPose& p) {
  nlohmann::json rows = nlohmann::json::array();
  for (int r = 0; r < 3; ++r) rows.push_back({p.R(r, 0), p.R(r, 1), p.R(r, 2)});
  j = nlohmann::json{{"R", rows}, {"t", {p.t.x(), p.t.y(), p.t.z()}}};
}

void from_json(const nlohmann::json& j, CameraPose& p) {
  constexpr const char* kObject = "pose";
  const nlohmann::json& rows = require_field(j, kObject, "R", "R");
  if (!rows.is_array() || rows.size() != 3) {
    throw Error("pose: field 'R' must be an array of 3 rows of 3 numbers");
  }
  CameraPose pose;
  for (int r = 0; r < 3; ++r) {
    const Eigen::Vector3d row = vector3_from_json(rows[r], message("pose: field 'R' row ", r));
    pose.R.row(r) = row.transpose();
  }
  pose.t = vector3_from_json(require_field(j, kObject, "t", "t"), "pose: field 't'");
  if (!pose.t.allFinite()) throw Error("pose: field 't' is not finite");
  // Poses we write are exact to the last bit; 1e-6 also admits rotations typed with ~6 decimals.
  const double orthogonality = (pose.R.transpose() * pose.R - Eigen::Matrix3d::Identity())
                                   .cwiseAbs()
                                   .maxCoeff();
  if (!(orthogonality <= 1e-6) || !(pose.R.determinant() > 0)) {
    throw Error("pose: field 'R' is not a rotation matrix (orthonormal with determinant +1)");
  }
  p = pose;
}

}  // namespace btfkit
