#pragma once
// Image formation for the simulator, split at the one place that saves most work: everything that
// depends on the view only (which surface point each sub-sample sees, its normal, reflectance and
// the direction back to the eye) is found once per view (`SampleSet`); each light then only shades
// those points. Anti-aliasing is s x s stratified, jittered supersampling per pixel (a box
// filter); the jitter is a hash of the pixel, so renders are reproducible.
//
// Flat board sub-samples are summed per pixel, and shaded once at their centroid: irradiance from
// a light hundreds of mm away varies negligibly across one pixel's footprint.
//
// Vignetting depends on the ray only, so it is a weight of each sub-sample, found with the view.
//
// A sub-sample that meets a mirror sphere (sim/mirror_spheres.hpp) keeps its reflected ray; under
// a light it has the LED's radiance if that ray meets the LED's emitting sphere, else the room's.
//
// The lens blurs before the pixels integrate. For extended detail, blurring the pixel image
// instead is the same to far below what anything measures; not for an LED's highlight on a sphere,
// about a pixel across: its pixel image is locked to the grid (a highlight inside one pixel has
// that pixel's centre for centroid), and a blur after cannot move it. So `shade` with a blur
// spreads each sub-sample that sees the LED by the Gaussian integrated over each pixel's box, from
// the sub-sample's own position, and blurs the rest of the image as a pixel image.
#include <cstdint>
#include <functional>
#include <vector>

#include <Eigen/Core>

#include "core/camera_model.hpp"
#include "core/image.hpp"
#include "core/texture_frame.hpp"
#include "sim/scene.hpp"

namespace btfkit::sim {

struct PointLight {
  Eigen::Vector3d position_mm;  // sample frame
  double intensity = 1;         // radiant intensity; irradiance = intensity * cos / r^2
  const ShadowMap* shadows = nullptr;  // visibility on the material; null = unshadowed
  Eigen::Vector3f rgb{1, 1, 1};  // per-channel factor of the intensity (an LED's colour)
  // Beam pattern: the intensity falls as cos^m of the angle between the LED's axis, which points
  // at the sample centre (the origin), and the direction to the lit point. 0: isotropic.
  float beam_exponent = 0;
};

// A lens's relative illumination: cos^power of the field angle, the angle between a ray and the
// optical axis (natural vignetting: power 4). power 0: none.
struct Vignetting {
  Eigen::Vector3d axis{0, 0, -1};  // optical axis (unit), in the frame of the rays
  double power = 0;
  double at(const Eigen::Vector3d& ray) const;  // of a ray direction (any length)
};

class SampleSet {
 public:
  // Ray for sub-sample (sx, sy) of output pixel (x, y): direction from `eye` (sample frame).
  using RayFn = std::function<Eigen::Vector3d(int x, int y, double sx, double sy)>;
  SampleSet(const Scene& scene, const Eigen::Vector3d& eye, int width, int height,
            int supersampling, const RayFn& ray, int threads, const Vignetting& vignetting = {});
  // The same rays (and sub-sample jitter) meeting a perfect white Lambertian diffuser (albedo 1)
  // filling the plane z = 0, unshadowed: the white reference of a view.
  static SampleSet white_plane(const Eigen::Vector3d& eye, int width, int height, int supersampling,
                               const RayFn& ray, int threads, const Vignetting& vignetting = {});

  // Radiance image (RGB, linear) under one light, blurred by a Gaussian lens blur of sigma
  // `blur_sigma_px` (0: sharp; edges clamp).
  Image shade(const PointLight& light, double blur_sigma_px = 0) const;
  int width() const { return width_; }
  int height() const { return height_; }

 private:
  struct MaterialSample {
    Eigen::Vector3f point, normal, to_eye;
    Eigen::Vector3f diffuse;   // albedo / pi
    Eigen::Vector3f specular;  // ks (n + 8) / (8 pi)
    float shininess;
  };
  struct MirrorSample {
    Eigen::Vector3f origin, dir;  // the reflected ray: from the sphere's surface, unit
    float weight;                 // reflectance x vignetting
    std::uint32_t pixel;
    float sx, sy;                 // the sub-sample's offset from the pixel's centre, in pixels
  };
  struct Pixel {
    std::uint32_t first = 0, count = 0;  // material sub-samples
    float board_reflectance_sum = 0;     // over board sub-samples
    Eigen::Vector3f board_point{0, 0, 0};  // their centroid
  };
  // scene == nullptr: the white plane.
  SampleSet(const Scene* scene, const Eigen::Vector3d& eye, int width, int height, int supersampling,
            const RayFn& ray, int threads, const Vignetting& vignetting);
  int width_, height_, samples_per_pixel_;
  std::vector<Pixel> pixels_;
  std::vector<MaterialSample> samples_;
  std::vector<MirrorSample> mirrors_;  // in pixel order
  double led_radius_mm_ = 0, environment_ = 0;  // of the scene's mirror spheres
};

// Undistorted normalised coordinates at every pixel centre of a camera, interpolated bilinearly
// for sub-samples: the distortion is smooth, so this is exact to far below 1e-4 px, and it saves a
// Newton solve per sub-sample. Building it costs one per pixel: keep it while the model stays.
class UndistortTable {
 public:
  UndistortTable(const CameraModel& camera, int threads);
  Eigen::Vector2d at(double px, double py) const;  // distorted pixel -> undistorted normalised
  int width() const { return w_; }
  int height() const { return h_; }

 private:
  int w_, h_;
  std::vector<Eigen::Vector2d> n_;  // (w + 2) x (h + 2), one pixel of border
};

// The camera's view: sub-sample rays through the (distorted) pixel grid, vignetted as
// cos^vignetting_power of each ray's angle to the pose's optical axis.
SampleSet camera_samples(const Scene& scene, const CameraModel& camera, const CameraPose& pose,
                         int supersampling, int threads, double vignetting_power = 0);
// The same with the camera's table built already (many poses of one camera).
SampleSet camera_samples(const Scene& scene, const UndistortTable& table, const CameraPose& pose,
                         int supersampling, int threads, double vignetting_power = 0);
// The ideal rectified texture: rays from the camera centre through each texel's footprint on the
// board plane, so it is exactly what a perfect rectification of a perfect photo would give
// (vignetting: that camera's, of each ray from its centre).
SampleSet texture_samples(const Scene& scene, const Eigen::Vector3d& eye, const TextureFrame& frame,
                          int supersampling, int threads, const Vignetting& vignetting = {});
// The white reference of the same texels: a perfect white diffuser in z = 0 (SampleSet::white_plane).
SampleSet white_texture_samples(const Eigen::Vector3d& eye, const TextureFrame& frame, int supersampling,
                                int threads, const Vignetting& vignetting = {});
// The optical axis of a pose in the sample frame.
Eigen::Vector3d optical_axis(const CameraPose& pose);

// Blooming of an overexposed highlight: `fraction` of the radiance above `full_scale` (per value)
// spreads into a Gaussian halo of sigma `sigma_px` added to the image (before the sensor clips it).
// Nothing above full scale: the image is unchanged.
void add_bloom(Image& radiance, double full_scale, double sigma_px, double fraction);

// Separable Gaussian blur in place (defocus); sigma in pixels, 0 = none. Edges clamp.
void gaussian_blur(Image& image, double sigma_px);

}  // namespace btfkit::sim
