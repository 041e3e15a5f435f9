#include "render/animation.hpp"

#include <Eigen/Geometry>

#include "core/direction.hpp"
#include "core/error.hpp"

namespace btfkit::render {

Orbit parse_orbit(const std::string& name) {
  if (name == "none") return Orbit::None;
  if (name == "light") return Orbit::Light;
  if (name == "view") return Orbit::View;
  if (name == "both") return Orbit::Both;
  throw Error("render: --orbit must be none, light, view or both, not '" + name + "'");
}

std::pair<CameraSpec, LightSpec> orbit_frame(const CameraSpec& camera, const LightSpec& light,
                                             const Eigen::Vector3d& centre, Orbit orbit, int frame, int frames) {
  if (frames < 1 || frame < 0 || frame >= frames) throw Error("render: frame index out of range");
  const double angle = 2 * kPi * frame / frames;
  const Eigen::Matrix3d turn = Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  CameraSpec c = camera;
  LightSpec l = light;
  if (orbit == Orbit::View || orbit == Orbit::Both) {
    c.eye = centre + turn * (camera.eye - centre);
    c.target = centre + turn * (camera.target - centre);
    c.up = turn * camera.up;
  }
  if (orbit == Orbit::Light || orbit == Orbit::Both) {
    const Eigen::Matrix3d t = orbit == Orbit::Both ? Eigen::Matrix3d(turn.transpose()) : turn;
    l.direction = t * light.direction;
    l.position = centre + t * (light.position - centre);
  }
  return {c, l};
}

}  // namespace btfkit::render
