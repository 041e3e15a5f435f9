#include "render/frame_files.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>

#include "core/atomic_file.hpp"
#include "core/error.hpp"

namespace btfkit::render {

void FrameFileOptions::validate() const {
  if (!exr && !png) throw Error("render: no frame format chosen (exr, png or both)");
  if (!(exposure > 0 && std::isfinite(exposure))) throw Error("render: the exposure must be positive");
}

Image srgb8(const Image& linear, double exposure) {
  const int out_channels = linear.channels >= 3 ? 3 : 1;
  Image out(linear.width, linear.height, out_channels);
  for (size_t p = 0; p < size_t(linear.width) * size_t(linear.height); ++p)
    for (int c = 0; c < out_channels; ++c) {
      const float v = std::clamp(float(exposure) * linear.pixels[p * size_t(linear.channels) + size_t(c)], 0.0f, 1.0f);
      // Quantised here, so the PNG and the video carry the same 8-bit values.
      out.pixels[p * size_t(out_channels) + size_t(c)] = std::round(linear_to_srgb(v) * 255.0f) / 255.0f;
    }
  return out;
}

void save_png8(const Image& linear, const std::filesystem::path& path, double exposure) {
  // srgb8 quantises after the curve; save_image applies the curve itself, so it is given the
  // linear values of those 8-bit codes, which it maps back to the same codes.
  Image s = srgb8(linear, exposure);
  for (float& v : s.pixels) v = srgb_to_linear(v);
  ImageWriteOptions w;
  w.depth = PixelDepth::U8;
  w.transfer = Transfer::SRGB;
  write_atomically(path, [&](const std::filesystem::path& tmp) { save_image(s, tmp, w); });
}

std::vector<std::filesystem::path> write_frame(const Image& frame, const std::filesystem::path& dir, int index,
                                               const FrameFileOptions& o) {
  o.validate();
  char stem[32];
  std::snprintf(stem, sizeof stem, "frame_%04d", index);
  std::vector<std::filesystem::path> written;
  if (o.exr) {
    const std::filesystem::path p = dir / (std::string(stem) + ".exr");
    ImageWriteOptions w;
    w.depth = PixelDepth::Float;
    w.transfer = Transfer::Linear;
    write_atomically(p, [&](const std::filesystem::path& tmp) { save_image(frame, tmp, w); });
    written.push_back(p);
  }
  if (o.png) {
    const std::filesystem::path p = dir / (std::string(stem) + ".png");
    save_png8(frame, p, o.exposure);
    written.push_back(p);
  }
  return written;
}

struct VideoFile::Writer {
  cv::VideoWriter video;
};

VideoFile::VideoFile(const std::filesystem::path& path, int width, int height, double fps)
    : writer_(std::make_unique<Writer>()), path_(path), tmp_(temporary_sibling(path)), width_(width), height_(height) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char ch) { return char(std::tolower(ch)); });
  bool opened = false;
  if (ext == ".mp4") {
    opened = writer_->video.open(tmp_.string(), cv::CAP_FFMPEG, cv::VideoWriter::fourcc('m', 'p', '4', 'v'), fps,
                                 cv::Size(width, height));
    codec_ = "MPEG-4 part 2 in MP4 (OpenCV with FFmpeg)";
  } else if (ext == ".avi") {
    opened = writer_->video.open(tmp_.string(), cv::CAP_OPENCV_MJPEG, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), fps,
                                 cv::Size(width, height));
    codec_ = "Motion JPEG in AVI (OpenCV's own writer)";
  } else {
    throw Error("render: --video must end in .mp4 or .avi, not '" + path.string() + "'");
  }
  if (!opened) {
    std::error_code ec;
    std::filesystem::remove(tmp_, ec);
    throw FileError(path, "OpenCV cannot write this video here (" + codec_ + " unavailable); the frames are written");
  }
}

VideoFile::~VideoFile() {
  if (finished_) return;
  writer_->video.release();
  std::error_code ec;
  std::filesystem::remove(tmp_, ec);
}

void VideoFile::add(const Image& linear, double exposure) {
  if (linear.width != width_ || linear.height != height_) throw Error("render: a video frame of another size");
  const Image s = srgb8(linear, exposure);
  cv::Mat bgr(height_, width_, CV_8UC3);
  for (int y = 0; y < height_; ++y)
    for (int x = 0; x < width_; ++x) {
      auto* px = bgr.ptr<unsigned char>(y) + 3 * x;
      for (int c = 0; c < 3; ++c) px[2 - c] = (unsigned char)std::lround(s.at(x, y, s.channels == 3 ? c : 0) * 255.0f);
    }
  writer_->video.write(bgr);
}

void VideoFile::finish() {
  writer_->video.release();
  fsync_path(tmp_);
  std::error_code ec;
  std::filesystem::rename(tmp_, path_, ec);
  if (ec) throw FileError(path_, "cannot rename the finished video into place: " + ec.message());
  finished_ = true;
}

}  // namespace btfkit::render
