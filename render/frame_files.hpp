#pragma once
// The files of a rendering: per frame a linear EXR (float) and an sRGB PNG (8-bit, for people),
// and an animation's video through OpenCV's writer (FFmpeg for .mp4, OpenCV's own Motion JPEG for
// .avi), each written under a temporary name and renamed when complete.
#include <filesystem>
#include <memory>
#include <string>

#include "core/image.hpp"

namespace btfkit::render {

struct FrameFileOptions {
  bool exr = true, png = true;
  double exposure = 1;  // PNG and video only: values are scaled by this before the sRGB curve
  void validate() const;
};

// "frame_0007"; the files are DIR/frame_0007.exr and .png. Returns the paths written.
std::vector<std::filesystem::path> write_frame(const Image& frame, const std::filesystem::path& dir, int index,
                                               const FrameFileOptions& options);

// 8-bit sRGB of a linear image, scaled by `exposure` and clipped (1 or 3 channels; others: the
// first three or the first repeated).
Image srgb8(const Image& linear, double exposure);

// An 8-bit sRGB PNG of a linear image at an exposure (atomically): the frames' and thumbnails'.
void save_png8(const Image& linear, const std::filesystem::path& path, double exposure);

class VideoFile {
 public:
  // Opens `path` (.mp4: MPEG-4 part 2 through FFmpeg; .avi: Motion JPEG) for frames of this size.
  // Throws Error naming the file when OpenCV cannot encode it here.
  VideoFile(const std::filesystem::path& path, int width, int height, double fps);
  ~VideoFile();  // an unfinished video is removed
  VideoFile(const VideoFile&) = delete;
  VideoFile& operator=(const VideoFile&) = delete;
  void add(const Image& linear, double exposure);
  void finish();  // closes and renames into place
  const std::string& codec() const { return codec_; }  // what was written, for people

 private:
  struct Writer;
  std::unique_ptr<Writer> writer_;
  std::filesystem::path path_, tmp_;
  int width_, height_;
  std::string codec_;
  bool finished_ = false;
};

}  // namespace btfkit::render
