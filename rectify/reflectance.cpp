#include "rectify/reflectance.hpp"

#include <cstdio>

#include "core/camera_model.hpp"
#include "core/error.hpp"

namespace btfkit::rectify {

double per_us_factor(const FrameContext& c) { return c.exposure_us ? 1 / *c.exposure_us : 1.0; }

void check_reflectance_input(const RadiometryModel& model, const FrameContext& c, const std::string& camera,
                             const std::string& source, double max_led_shift_mm) {
  if (!c.light || *c.light < 0 || !c.light_pos_mm)
    throw Error("rectify --radiometry: " + source + " has no LED or LED position (only session frames can be normalised)");
  const RadiometryModel::Led* led = model.led(*c.light);
  if (!led) throw Error("rectify --radiometry: " + source + " is lit by LED " + std::to_string(*c.light) +
                        ", which the radiometric calibration does not have");
  if (!model.camera(camera))
    throw Error("rectify --radiometry: " + source + " was taken by camera '" + camera +
                "', which the radiometric calibration does not have");
  if (c.exposure_us && !(*c.exposure_us > 0)) throw Error("rectify --radiometry: " + source + " records no exposure time");
  const Eigen::Vector3d rig = turntable_rig_to_sample(c.turntable_deg.value_or(0)).transpose() * *c.light_pos_mm;
  const double shift = (rig - led->position_mm).norm();
  if (shift > max_led_shift_mm) {
    char buf[160];
    std::snprintf(buf, sizeof buf, " is %.1f mm from where the white capture had it (another rig, or a moved LED?)", shift);
    throw Error("rectify --radiometry: LED " + std::to_string(*c.light) + " of " + source + buf);
  }
}

void to_reflectance(Image& texture, Image& mask, const TextureFrame& frame, const RadiometryModel& model,
                    const FrameContext& c, const std::string& camera) {
  const double scale = per_us_factor(c);
  for (int y = 0; y < texture.height; ++y)
    for (int x = 0; x < texture.width; ++x) {
      const Eigen::Vector3d w = model.white(*c.light, camera, *c.light_pos_mm, c.turntable_deg.value_or(0),
                                            frame.mm_from_texel(x, y));
      for (int ch = 0; ch < texture.channels; ++ch) {
        const double white = w[std::min(ch, 2)];
        float& v = texture.at(x, y, ch);
        if (white > 0) {
          v = float(v * scale / white);
        } else {
          v = 0;
          mask.at(x, y) = 0;
        }
      }
    }
}

}  // namespace btfkit::rectify
