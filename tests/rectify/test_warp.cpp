// The footprint warp against a closed form: a linear image's mean over a texel's footprint is its
// value at the footprint's centre, whatever the view.
#include <catch2/catch.hpp>

#include "rectify/warp.hpp"

using namespace btfkit;
using namespace btfkit::rectify;

TEST_CASE("warp: a linear image comes back as its value at each texel's centre", "[rectify][warp]") {
  Image photo(400, 300, 3);
  for (int y = 0; y < 300; ++y)
    for (int x = 0; x < 400; ++x) {
      photo.at(x, y, 0) = float(0.001 * x + 0.0005 * y);
      photo.at(x, y, 1) = float(0.3);
      photo.at(x, y, 2) = float(0.002 * y);
    }
  const TextureFrame frame{{-10, -10, 10, 10}, 2};  // 40 x 40 texels
  // A foreshortened, rotated, perspective view: texels cover ~1.7 px one way and ~3.4 px the other.
  Eigen::Matrix3d H;
  H << 3.0, 1.5, 200, -3.0, 6.0, 150, 1e-3, 5e-4, 1;
  const WarpResult w = warp_to_texture(photo, H, nullptr, frame);
  REQUIRE(w.texture.width == 40);
  REQUIRE(w.valid_fraction == 1.0);
  double worst = 0;
  for (int r = 0; r < 40; ++r)
    for (int c = 0; c < 40; ++c) {
      const Eigen::Vector2d mm = frame.mm_from_texel(c, r);
      const Eigen::Vector3d p = H * Eigen::Vector3d(mm.x(), mm.y(), 1);
      const double x = p.x() / p.z(), y = p.y() / p.z();
      worst = std::max({worst, std::abs(w.texture.at(c, r, 0) - (0.001 * x + 0.0005 * y)),
                        std::abs(w.texture.at(c, r, 1) - 0.3), std::abs(w.texture.at(c, r, 2) - 0.002 * y)});
    }
  // Under perspective the footprint's centroid is not exactly the centre's image: the bound
  // allows for that second-order term.
  CHECK(worst < 1e-5);
}

TEST_CASE("warp: texels outside the photo are invalid, saturated ones masked", "[rectify][warp]") {
  Image photo(100, 100, 1, 0.5f);
  for (int y = 0; y < 100; ++y)
    for (int x = 40; x < 100; ++x) photo.at(x, y) = 1.0f;  // clipped strip on the right
  const TextureFrame frame{{-10, -10, 10, 10}, 1};           // 20 x 20 texels
  Eigen::Matrix3d H;  // 1 mm = 4 px, the sample's left half falls off the photo's left edge
  H << 4, 0, 20, 0, -4, 50, 0, 0, 1;
  const WarpResult w = warp_to_texture(photo, H, nullptr, frame);
  int outside = 0, clipped = 0, valid = 0;
  for (int r = 0; r < 20; ++r)
    for (int c = 0; c < 20; ++c) {
      const double x_px = 20 + 4 * (-10 + c + 0.5);  // footprint: x_px +- 2
      if (x_px - 2 < 0) {
        CHECK(w.mask.at(c, r) == 0);
        ++outside;
      } else if (x_px - 2 >= 40) {
        CHECK(w.mask.at(c, r) == 0);
        ++clipped;
      } else if (x_px - 2 > 0.5 && x_px + 2 < 38) {
        CHECK(w.mask.at(c, r) == 1);
        CHECK(w.texture.at(c, r) == Approx(0.5));
        ++valid;
      }
    }
  CHECK(outside > 0);
  CHECK(clipped > 0);
  CHECK(valid > 0);
  CHECK(w.clipped_texels > 0);
  CHECK(w.inside_fraction > w.valid_fraction);
}

TEST_CASE("warp: a merged photo's own validity replaces the value threshold", "[rectify][warp]") {
  // Radiance per microsecond: values far from [0, 1], some above the 0.999 threshold on purpose.
  Image photo(100, 100, 1, 2.5f);
  Image valid(100, 100, 1, 1.0f);
  for (int y = 0; y < 100; ++y)
    for (int x = 60; x < 100; ++x) valid.at(x, y) = 0;  // clipped in every exposure, right strip
  const TextureFrame frame{{-10, -10, 10, 10}, 1};
  Eigen::Matrix3d H;  // 1 mm = 4 px, the sample spans x 10..90 px
  H << 4, 0, 50, 0, -4, 50, 0, 0, 1;
  const WarpResult w = warp_to_texture(photo, H, nullptr, frame, {}, &valid);
  for (int r = 0; r < 20; ++r)
    for (int c = 0; c < 20; ++c) {
      const double x_px = 50 + 4 * (-10 + c + 0.5);  // footprint x_px +- 2, bilinear taps 1 px further
      if (x_px + 3 <= 60) {
        CHECK(w.mask.at(c, r) == 1);
        CHECK(w.texture.at(c, r) == Approx(2.5));
      } else if (x_px - 2 >= 60) {
        CHECK(w.mask.at(c, r) == 0);
      }
    }
  CHECK(w.clipped_texels == 20 * 8);  // columns from x = 58 px: 8 of 20 touch the strip
  // Without it, every texel is "saturated" by the threshold: the reason the validity exists.
  CHECK(warp_to_texture(photo, H, nullptr, frame).clipped_texels == 400);
  Image wrong(50, 50, 1, 1.0f);
  CHECK_THROWS_WITH(warp_to_texture(photo, H, nullptr, frame, {}, &wrong), Catch::Matchers::Contains("validity"));
}
