// The files of a rendering: linear EXR frames, 8-bit sRGB PNGs, videos OpenCV can read back, and
// the report's thumbnails.
#include <catch2/catch.hpp>

#include <opencv2/videoio.hpp>

#include "render/frame_files.hpp"
#include "render/thumbnail.hpp"
#include "support/temp_dir.hpp"

using namespace btfkit;
using namespace btfkit::render;

namespace {
Image ramp(int w, int h) {
  Image img(w, h, 3);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      for (int c = 0; c < 3; ++c) img.at(x, y, c) = float(x + y * w) / float(w * h) * (c + 1) / 2.0f;
  return img;
}
}  // namespace

TEST_CASE("frames: the EXR keeps the floats, the PNG is their sRGB to 8 bits", "[render][files]") {
  test::TempDir dir("render-frames");
  const Image img = ramp(40, 30);
  FrameFileOptions o;
  o.exposure = 2;
  const auto written = write_frame(img, dir.path, 7, o);
  REQUIRE(written.size() == 2);
  CHECK(written[0].filename() == "frame_0007.exr");
  const Image exr = load_image(written[0]);
  CHECK(exr.pixels == img.pixels);
  const Image png = load_image(written[1]);  // decoded through the sRGB curve it is tagged with
  double worst = 0;
  for (size_t k = 0; k < img.pixels.size(); ++k) {
    const double want = std::round(linear_to_srgb(std::min(1.0f, 2 * img.pixels[k])) * 255.0) / 255.0;
    worst = std::max(worst, std::abs(double(linear_to_srgb(png.pixels[k])) - want));
  }
  CHECK(worst < 1e-6);
  o.exr = o.png = false;
  CHECK_THROWS_WITH(write_frame(img, dir.path, 0, o), Catch::Contains("no frame format chosen"));
}

TEST_CASE("videos: OpenCV reads back as many frames as were written, of the size written", "[render][files]") {
  test::TempDir dir("render-video");
  const char* name = GENERATE("v.avi", "v.mp4");
  const auto path = dir.path / name;
  {
    VideoFile v(path, 64, 48, 10);
    for (int f = 0; f < 5; ++f) v.add(ramp(64, 48), 1 + f);
    CHECK_FALSE(std::filesystem::exists(path));  // only once finished
    v.finish();
    INFO(v.codec());
  }
  cv::VideoCapture cap(path.string());
  REQUIRE(cap.isOpened());
  int frames = 0;
  cv::Mat m;
  while (cap.read(m)) {
    ++frames;
    CHECK(m.cols == 64);
    CHECK(m.rows == 48);
  }
  CHECK(frames == 5);
  // An unfinished video leaves nothing behind; a name OpenCV cannot encode is refused.
  { VideoFile v(dir.path / "unfinished.avi", 64, 48, 10); }
  CHECK(std::distance(std::filesystem::directory_iterator(dir.path), std::filesystem::directory_iterator()) == 1);
  CHECK_THROWS_WITH(VideoFile(dir.path / "x.webm", 64, 48, 10), Catch::Contains("must end in .mp4 or .avi"));
}

TEST_CASE("thumbnails average whole pixels, and the exposure puts the bright values near full scale", "[render][files]") {
  Image img(6, 4, 1);
  for (int y = 0; y < 4; ++y)
    for (int x = 0; x < 6; ++x) img.at(x, y) = float(x + 10 * y);
  const Image t = thumbnail(img, 3);  // 6x4 -> 3x2: 2x2 blocks
  REQUIRE(t.width == 3);
  REQUIRE(t.height == 2);
  CHECK(t.at(0, 0) == Approx((0 + 1 + 10 + 11) / 4.0));
  CHECK(t.at(2, 1) == Approx((24 + 25 + 34 + 35) / 4.0));
  CHECK(thumbnail(img, 100).pixels == img.pixels);  // never enlarged
  Image bright(10, 10, 1, 0.5f);
  CHECK(auto_exposure({&bright}) == Approx(1.8));
  Image black(10, 10, 1, 0.0f);
  CHECK(auto_exposure({&black}) == 1);
  CHECK_THROWS_WITH(thumbnail(Image(), 10), Catch::Contains("empty"));
}
