#pragma once
// Animations: the light, the camera or both turning about the vertical axis through the shape's
// centre, one full turn over the frames (frame k of n at 360 k / n degrees). `Both` turns the
// light the other way, so light and view sweep past each other twice per turn.
#include <string>
#include <utility>

#include "render/renderer.hpp"

namespace btfkit::render {

enum class Orbit { None, Light, View, Both };
Orbit parse_orbit(const std::string& name);  // "none", "light", "view", "both"; throws Error

std::pair<CameraSpec, LightSpec> orbit_frame(const CameraSpec& camera, const LightSpec& light,
                                             const Eigen::Vector3d& centre, Orbit orbit, int frame, int frames);

}  // namespace btfkit::render
