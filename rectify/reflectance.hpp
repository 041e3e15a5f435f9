#pragma once
// Textures made reflectance: divided, texel by texel, by what a perfect white diffuser would read
// there under the same LED and camera (core/radiometry_model.hpp). 1 = a perfect white diffuser.
#include <string>

#include "core/image.hpp"
#include "core/radiometry_model.hpp"
#include "core/texture_frame.hpp"
#include "rectify/rectified_set.hpp"

namespace btfkit::rectify {

// What makes a texture value per microsecond: 1 / exposure for a single exposure (its context
// carries one), 1 for a merged bracket (its context has none: it is per microsecond already).
double per_us_factor(const FrameContext& context);

// Throws Error when the model cannot normalise an image of this context and camera: no LED, LED
// position or camera known, an LED or camera the model lacks, an LED more than `max_led_shift_mm`
// from where the model's white capture had it (another rig, or a moved LED), a single exposure
// without its exposure time.
void check_reflectance_input(const RadiometryModel& model, const FrameContext& context, const std::string& camera,
                             const std::string& source, double max_led_shift_mm = 2.0);

// `texture` (made per microsecond by per_us_factor) becomes reflectance. Texels where the white would be 0 (LED below the plane)
// are set to 0 and masked.
void to_reflectance(Image& texture, Image& mask, const TextureFrame& frame, const RadiometryModel& model,
                    const FrameContext& context, const std::string& camera);

}  // namespace btfkit::rectify
