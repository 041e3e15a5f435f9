#pragma once
// Warping a photo into the texture frame with one resampling: the map texel -> board mm ->
// undistorted pixel (H) -> distorted pixel (the lens) is evaluated at texel corners, and each
// texel is the mean of the photo over its footprint, sampled (bilinearly) on a grid that is
// as fine along each axis as that axis's footprint is long. At a grazing view a texel covers many
// pixels in one direction and few in the other; the sample grid follows, so the result neither
// aliases nor blurs more than the footprint requires.
#include <Eigen/Core>

#include "core/camera_model.hpp"
#include "core/image.hpp"
#include "core/texture_frame.hpp"

namespace btfkit::rectify {

struct WarpOptions {
  double sample_spacing_px = 2.0; // footprint samples this far apart (bilinear taps span 2 px,
                                  // so the footprint is still covered without gaps)
  int max_samples_per_axis = 16;  // footprint sampling limit per texel axis
  float saturation = 0.999f;      // photo values at or above this are clipped: texel invalid
  int threads = 1;                // rows in parallel
};

struct WarpResult {
  Image texture;           // photo channels, linear float
  Image mask;              // 1 channel: 1 valid, 0 where the footprint left the photo, lies past
                           // the lens model's fold (rectify/lens_fold.hpp), or was clipped
  double valid_fraction = 0;   // texels marked valid
  double inside_fraction = 0;  // texels whose footprint lies inside the photo (valid or clipped;
                               // past the fold is not inside)
  long clipped_texels = 0;     // inside, but invalid because the photo was saturated there
};

// H maps board mm to undistorted pixels; camera may be null (no distortion). `valid`, when given,
// is the photo's own 1-channel validity (a merged bracket: 0 where every exposure clipped; its
// values are radiance, not a fraction of full scale): a texel whose footprint touches an invalid
// pixel is clipped, and it replaces the saturation threshold.
WarpResult warp_to_texture(const Image& photo, const Eigen::Matrix3d& H, const CameraModel* camera,
                           const TextureFrame& frame, const WarpOptions& options = {},
                           const Image* valid = nullptr);

}  // namespace btfkit::rectify
