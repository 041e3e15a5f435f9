// A 1920 x 1080 V4L2 frame to btfkit's linear float Image: acquisition/pixel_formats (written by
// hand) beside OpenCV's cvtColor doing the colour part, for the question of the review (use
// cvtColor?). OpenCV's conversions work on 8- or 16-bit codes only and return codes, so its
// pipeline is cvtColor, then a table from codes to linear float (the sRGB curve for YUYV, code /
// full scale for raw Bayer), the same tables convert_frame uses. docs/dependencies.md,
// docs/benchmarks.md.
//
// Before timing, it checks (and prints) which of OpenCV's COLOR_Bayer* codes reads each V4L2
// pattern, on a mosaic of a known colour, and how far OpenCV's results are from btfkit's.
//   build/bench/bench_pixel_formats [--benchmark_filter=...]
#include <linux/videodev2.h>

#include <benchmark/benchmark.h>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <random>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

#include "acquisition/pixel_formats.hpp"
#include "core/image.hpp"

using namespace btfkit;
using namespace btfkit::acquisition;

namespace {

constexpr int kWidth = 1920, kHeight = 1080;

// A smooth scene with some texture (so that neither path sees a constant), as codes of full
// scale `max_code`, mosaiced with `tile` (0 R, 1 G, 2 B; row-major 2 x 2), 16-bit LE when wide.
std::vector<std::uint8_t> bayer_frame(const int (&tile)[4], int max_code, int w = kWidth, int h = kHeight) {
  const bool wide = max_code > 255;
  std::vector<std::uint8_t> bytes(size_t(w) * size_t(h) * (wide ? 2 : 1));
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> noise(-0.02, 0.02);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const int c = tile[(y & 1) * 2 + (x & 1)];
      const double v = 0.5 + 0.35 * std::sin(x / 40.0 + c) * std::cos(y / 30.0) + noise(rng);
      const auto code = unsigned(std::lround(std::clamp(v, 0.0, 1.0) * max_code));
      const size_t i = size_t(y) * size_t(w) + size_t(x);
      if (wide) {
        bytes[2 * i] = std::uint8_t(code & 0xff);
        bytes[2 * i + 1] = std::uint8_t(code >> 8);
      } else {
        bytes[i] = std::uint8_t(code);
      }
    }
  return bytes;
}

std::vector<std::uint8_t> yuyv_frame(int w = kWidth, int h = kHeight) {
  std::vector<std::uint8_t> bytes(size_t(w) * size_t(h) * 2);
  std::mt19937 rng(5);
  std::uniform_int_distribution<int> luma(16, 235), chroma(16, 240);
  for (size_t i = 0; i < bytes.size(); i += 2) {
    bytes[i] = std::uint8_t(luma(rng));
    bytes[i + 1] = std::uint8_t(chroma(rng));
  }
  return bytes;
}

// From OpenCV's codes (interleaved RGB, 8- or 16-bit) to an Image through a code table.
Image codes_to_image(const cv::Mat& rgb, const std::vector<float>& table) {
  Image out(rgb.cols, rgb.rows, 3);
  float* dst = out.pixels.data();
  for (int y = 0; y < rgb.rows; ++y) {
    if (rgb.depth() == CV_8U) {
      const std::uint8_t* row = rgb.ptr<std::uint8_t>(y);
      for (int i = 0; i < rgb.cols * 3; ++i) *dst++ = table[row[i]];
    } else {
      const std::uint16_t* row = rgb.ptr<std::uint16_t>(y);
      for (int i = 0; i < rgb.cols * 3; ++i) *dst++ = table[row[i]];
    }
  }
  return out;
}

std::vector<float> table_of(int max_code, int entries, bool srgb) {
  std::vector<float> t(static_cast<size_t>(entries));
  for (int c = 0; c < entries; ++c) {
    const float v = float(std::min(c, max_code)) / float(max_code);
    t[size_t(c)] = srgb ? srgb_to_linear(v) : v;
  }
  return t;
}

// OpenCV's Bayer codes name the pattern by the second row's second and third pixels, so the
// sensor pattern RGGB (V4L2 SRGGB, top-left red) is COLOR_BayerBG*. Checked in main().
int opencv_bayer_code(std::uint32_t fourcc) {
  switch (fourcc) {
    case V4L2_PIX_FMT_SRGGB8: case V4L2_PIX_FMT_SRGGB16: return cv::COLOR_BayerBG2RGB;
    case V4L2_PIX_FMT_SBGGR8: case V4L2_PIX_FMT_SBGGR16: return cv::COLOR_BayerRG2RGB;
    case V4L2_PIX_FMT_SGRBG8: case V4L2_PIX_FMT_SGRBG16: return cv::COLOR_BayerGB2RGB;
    case V4L2_PIX_FMT_SGBRG8: case V4L2_PIX_FMT_SGBRG16: return cv::COLOR_BayerGR2RGB;
    default: throw std::runtime_error("not a Bayer format");
  }
}

Image opencv_bayer(const std::vector<std::uint8_t>& bytes, std::uint32_t fourcc, bool wide, int w, int h,
                   const std::vector<float>& table) {
  const cv::Mat raw(h, w, wide ? CV_16UC1 : CV_8UC1, const_cast<std::uint8_t*>(bytes.data()));
  cv::Mat rgb;
  cv::cvtColor(raw, rgb, opencv_bayer_code(fourcc));
  return codes_to_image(rgb, table);
}

Image opencv_yuyv(const std::vector<std::uint8_t>& bytes, int w, int h, const std::vector<float>& table) {
  const cv::Mat yuyv(h, w, CV_8UC2, const_cast<std::uint8_t*>(bytes.data()));
  cv::Mat rgb;
  cv::cvtColor(yuyv, rgb, cv::COLOR_YUV2RGB_YUYV);
  return codes_to_image(rgb, table);
}

// Largest |a - b| over pixels at least `border` from the edge, in units of one code.
double max_difference(const Image& a, const Image& b, int border, int max_code) {
  double worst = 0;
  for (int y = border; y < a.height - border; ++y)
    for (int x = border; x < a.width - border; ++x)
      for (int c = 0; c < 3; ++c) worst = std::max(worst, double(std::abs(a.at(x, y, c) - b.at(x, y, c))));
  return worst * max_code;
}

// Which OpenCV code reads each V4L2 pattern, on a 6 x 4 mosaic of one colour (R 200, G 100, B 50).
void check_bayer_names() {
  struct Pattern { const char* v4l2; int tile[4]; };
  const Pattern patterns[] = {{"RGGB", {0, 1, 1, 2}}, {"BGGR", {2, 1, 1, 0}}, {"GRBG", {1, 0, 2, 1}}, {"GBRG", {1, 2, 0, 1}}};
  struct Code { const char* name; int code; };
  const Code codes[] = {{"BayerBG2RGB", cv::COLOR_BayerBG2RGB}, {"BayerGB2RGB", cv::COLOR_BayerGB2RGB},
                        {"BayerRG2RGB", cv::COLOR_BayerRG2RGB}, {"BayerGR2RGB", cv::COLOR_BayerGR2RGB}};
  const int colour[3] = {200, 100, 50};
  for (const auto& p : patterns) {
    cv::Mat raw(4, 6, CV_8UC1);
    for (int y = 0; y < 4; ++y)
      for (int x = 0; x < 6; ++x) raw.at<std::uint8_t>(y, x) = std::uint8_t(colour[p.tile[(y & 1) * 2 + (x & 1)]]);
    std::string match;
    for (const auto& c : codes) {
      cv::Mat rgb;
      cv::cvtColor(raw, rgb, c.code);
      bool ok = true;
      for (int y = 0; y < 4; ++y)
        for (int x = 0; x < 6; ++x)
          for (int k = 0; k < 3; ++k) ok = ok && rgb.at<cv::Vec3b>(y, x)[k] == colour[k];
      if (ok) match += std::string(match.empty() ? "" : ", ") + c.name;
    }
    std::fprintf(stderr, "V4L2 %s (top-left %s) is OpenCV COLOR_%s\n", p.v4l2, p.v4l2[0] == 'R' ? "red" : p.v4l2[0] == 'B' ? "blue" : "green",
                 match.empty() ? "(none)" : match.c_str());
  }
}

// How far OpenCV's conversions are from convert_frame's.
void compare_results() {
  const int w = 256, h = 128;
  const int rggb[4] = {0, 1, 1, 2};
  for (const auto& [fourcc, max_code] : {std::pair{V4L2_PIX_FMT_SRGGB8, 255}, std::pair{V4L2_PIX_FMT_SRGGB16, 65535}}) {
    const auto bytes = bayer_frame(rggb, max_code, w, h);
    const Image ours = convert_frame(bytes, PixelLayout{fourcc, w, h, 0});
    const Image theirs = opencv_bayer(bytes, fourcc, max_code > 255, w, h, table_of(max_code, max_code + 1, false));
    std::fprintf(stderr, "%s: OpenCV bilinear vs btfkit: interior (1 px in) max %.2f codes, with the border %.1f codes\n",
                 fourcc_to_string(fourcc).c_str(), max_difference(ours, theirs, 1, max_code),
                 max_difference(ours, theirs, 0, max_code));
  }
  const auto yuyv = yuyv_frame(w, h);
  const Image ours = convert_frame(yuyv, PixelLayout{V4L2_PIX_FMT_YUYV, w, h, 0}, {Transfer::Linear});
  const Image theirs = opencv_yuyv(yuyv, w, h, table_of(255, 256, false));
  std::fprintf(stderr, "YUYV: OpenCV vs btfkit (both linear-coded R'G'B'): max %.2f codes of 255\n",
               max_difference(ours, theirs, 0, 255));
  // The test's pixel (tests/acquisition/test_pixel_formats.cpp): Y 100, Cb 150, Cr 100 -> 0.208312 0.439030 0.557597.
  const std::vector<std::uint8_t> pair = {100, 150, 100, 100};
  const Image one = opencv_yuyv(pair, 2, 1, table_of(255, 256, false));
  std::fprintf(stderr, "YUYV (100, 150, 100): OpenCV %.6f %.6f %.6f, the test expects 0.208312 0.439030 0.557597 +- 1e-5\n",
               double(one.at(0, 0, 0)), double(one.at(0, 0, 1)), double(one.at(0, 0, 2)));
}

void BM_Yuyv_Btfkit(benchmark::State& state) {
  const auto bytes = yuyv_frame();
  for (auto _ : state) benchmark::DoNotOptimize(convert_frame(bytes, PixelLayout{V4L2_PIX_FMT_YUYV, kWidth, kHeight, 0}));
}
// The same with Transfer::Linear: without the sRGB curve's pow per sample.
void BM_Yuyv_Btfkit_Linear(benchmark::State& state) {
  const auto bytes = yuyv_frame();
  for (auto _ : state)
    benchmark::DoNotOptimize(convert_frame(bytes, PixelLayout{V4L2_PIX_FMT_YUYV, kWidth, kHeight, 0}, {Transfer::Linear}));
}
void BM_Yuyv_OpenCV(benchmark::State& state) {
  const auto bytes = yuyv_frame();
  const auto table = table_of(255, 256, true);  // YUYV's default curve: sRGB
  for (auto _ : state) benchmark::DoNotOptimize(opencv_yuyv(bytes, kWidth, kHeight, table));
}
void BM_Yuyv_OpenCV_CvtColorOnly(benchmark::State& state) {
  const auto bytes = yuyv_frame();
  const cv::Mat yuyv(kHeight, kWidth, CV_8UC2, const_cast<std::uint8_t*>(bytes.data()));
  cv::Mat rgb;
  for (auto _ : state) {
    cv::cvtColor(yuyv, rgb, cv::COLOR_YUV2RGB_YUYV);
    benchmark::DoNotOptimize(rgb.data);
  }
}

// Arg: 8 or 16 bits, RGGB.
void BM_Bayer_Btfkit(benchmark::State& state) {
  const bool wide = state.range(0) == 16;
  const int rggb[4] = {0, 1, 1, 2};
  const auto bytes = bayer_frame(rggb, wide ? 65535 : 255);
  const PixelLayout layout{wide ? V4L2_PIX_FMT_SRGGB16 : V4L2_PIX_FMT_SRGGB8, kWidth, kHeight, 0};
  for (auto _ : state) benchmark::DoNotOptimize(convert_frame(bytes, layout));
}
void BM_Bayer_OpenCV(benchmark::State& state) {
  const bool wide = state.range(0) == 16;
  const int rggb[4] = {0, 1, 1, 2};
  const auto bytes = bayer_frame(rggb, wide ? 65535 : 255);
  const auto table = wide ? table_of(65535, 65536, false) : table_of(255, 256, false);
  for (auto _ : state)
    benchmark::DoNotOptimize(opencv_bayer(bytes, wide ? V4L2_PIX_FMT_SRGGB16 : V4L2_PIX_FMT_SRGGB8, wide, kWidth, kHeight, table));
}
void BM_Bayer_OpenCV_CvtColorOnly(benchmark::State& state) {
  const bool wide = state.range(0) == 16;
  const int rggb[4] = {0, 1, 1, 2};
  const auto bytes = bayer_frame(rggb, wide ? 65535 : 255);
  const cv::Mat raw(kHeight, kWidth, wide ? CV_16UC1 : CV_8UC1, const_cast<std::uint8_t*>(bytes.data()));
  cv::Mat rgb;
  for (auto _ : state) {
    cv::cvtColor(raw, rgb, cv::COLOR_BayerBG2RGB);
    benchmark::DoNotOptimize(rgb.data);
  }
}

BENCHMARK(BM_Yuyv_Btfkit)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Yuyv_Btfkit_Linear)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Yuyv_OpenCV)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Yuyv_OpenCV_CvtColorOnly)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Bayer_Btfkit)->Arg(8)->Arg(16)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Bayer_OpenCV)->Arg(8)->Arg(16)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Bayer_OpenCV_CvtColorOnly)->Arg(8)->Arg(16)->Unit(benchmark::kMillisecond);

}  // namespace

int main(int argc, char** argv) {
  cv::setNumThreads(1);  // convert_frame is one thread; OpenCV's parallel_for would use both cores
  check_bayer_names();
  compare_results();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
