#pragma once
// An in-process fake of V4L2 capture devices at the system-call boundary (V4l2Syscalls), for
// testing the V4L2 camera without hardware. It follows what the kernel documents for a
// single-planar capture device with vb2 MMAP streaming (linux/videodev2.h, the V4L2 spec, and
// uvcvideo where the spec leaves room):
//
//  - ioctls check type, memory, indices and order: S_FMT / REQBUFS while another file handle owns
//    the queue or buffers exist -> EBUSY; QBUF of a queued buffer -> EINVAL; DQBUF before
//    STREAMON -> EINVAL; REQBUFS(0) while buffers are mapped -> EBUSY; unknown ioctl -> ENOTTY.
//  - S_FMT picks the nearest supported size (uvcvideo's area metric) and falls back to the first
//    format for an unknown fourcc; REQBUFS clamps the count to [min_buffers, max_buffers].
//  - mmap returns real memory at the offsets QUERYBUF reports; MAP_SHARED is required.
//  - Simulated time: nothing happens by itself. The clock advances only in advance_ns() and in
//    poll() (which jumps to the next frame completion, or by the whole timeout), so tests are
//    fast and exact. Frame k's slot starts at stream start + k * interval (whole microseconds, as
//    buffer timestamps are) and the frame completes one interval later. By default the frame is
//    exposed over its whole slot; with `rolling_readout_ns` >= 0 it is a rolling shutter: rows are
//    read out over the last rolling_readout_ns before completion, each exposed for the exposure
//    control's time before it is read, so the first row's exposure starts readout + exposure
//    before completion (possibly before the slot: exposure overlaps the previous readout).
//    Buffers carry `timestamp_flags` (CLOCK_MONOTONIC and the timestamp source) as the kernel
//    sets them, and the stamp follows the source: V4L2_BUF_FLAG_TSTAMP_SRC_SOE stamps the start
//    of the first row's exposure, V4L2_BUF_FLAG_TSTAMP_SRC_EOF the completion (end of frame).
//    A frame that completes while no buffer is queued is lost but still consumes a sequence
//    number (as uvcvideo does).
//  - Controls take effect with the latency of a real sensor: exposure and gain written at time t
//    apply to frames whose slot starts at or after t + exposure_delay_frames intervals.
//  - Integer controls are clamped to their range and step; menus out of range -> ERANGE; the
//    absolute exposure is inactive (EACCES) unless auto exposure is V4L2_EXPOSURE_MANUAL.
//  - Frame contents show the scene: by default every luma byte is the scene value (0-255) at the
//    start of the frame's exposure and, for GREY, byte 1 holds the exposure control value (low 8
//    bits), byte 2 the gain value and the last byte the scene at the end of the exposure.
//
// Fault injection: the camera pipeline delays the scene or the exposure by N frames, a stale
// frame (timestamp before a change) is completed at once, the next N frames are dropped
// (sequence gap), the next N frames carry V4L2_BUF_FLAG_ERROR, poll wakes up with nothing to
// dequeue, the device stalls (poll times out), the device vanishes (ENODEV from then on).
#include <fcntl.h>
#include <linux/videodev2.h>
#include <poll.h>
#include <sys/mman.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <deque>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "acquisition/v4l2_camera.hpp"
#include "acquisition/v4l2_syscalls.hpp"

namespace btfkit::test {

struct FakeControl {
  std::string name;
  std::uint32_t type = V4L2_CTRL_TYPE_INTEGER;
  std::int32_t minimum = 0, maximum = 0, step = 1, default_value = 0;
  std::uint32_t flags = 0;
  std::int32_t value = 0;
};

struct FakeFormat {
  std::uint32_t fourcc = 0;
  std::string description;
  std::vector<std::pair<std::uint32_t, std::uint32_t>> sizes;  // discrete width x height
};

// What the device offers. The defaults resemble a small UVC webcam.
struct FakeDeviceConfig {
  std::string card = "Fake UVC Camera", driver = "uvcvideo", bus_info = "usb-0000:00:14.0-1";
  std::uint32_t device_caps = V4L2_CAP_VIDEO_CAPTURE | V4L2_CAP_STREAMING;
  std::vector<FakeFormat> formats = {
      {V4L2_PIX_FMT_GREY, "8-bit Greyscale", {{64, 48}, {160, 120}, {320, 240}}},
      {V4L2_PIX_FMT_YUYV, "YUYV 4:2:2", {{64, 48}, {160, 120}, {320, 240}}},
      {V4L2_PIX_FMT_H264, "H.264", {{320, 240}}},
  };
  std::vector<v4l2_fract> intervals = {{1, 30}, {1, 25}, {1, 10}, {1, 2}, {1, 1}, {2, 1}};  // every size
  v4l2_fract default_interval{1, 25};
  bool timeperframe = true;  // G_PARM/S_PARM supported
  std::uint32_t min_buffers = 2, max_buffers = 8;
  std::uint32_t timestamp_flags = V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC | V4L2_BUF_FLAG_TSTAMP_SRC_SOE;
  // < 0: each frame is exposed over its whole slot. >= 0: a rolling shutter reading its rows out
  // over this many ns before the frame completes (see the file comment).
  std::int64_t rolling_readout_ns = -1;
  std::map<std::uint32_t, FakeControl> controls = {
      {V4L2_CID_BRIGHTNESS, {"Brightness", V4L2_CTRL_TYPE_INTEGER, -64, 64, 1, 0, 0, 0}},
      {V4L2_CID_AUTO_WHITE_BALANCE, {"White Balance, Automatic", V4L2_CTRL_TYPE_BOOLEAN, 0, 1, 1, 1, 0, 1}},
      {V4L2_CID_GAIN, {"Gain", V4L2_CTRL_TYPE_INTEGER, 0, 255, 1, 32, 0, 32}},
      {V4L2_CID_EXPOSURE_AUTO, {"Auto Exposure", V4L2_CTRL_TYPE_MENU, 0, 3, 1, V4L2_EXPOSURE_APERTURE_PRIORITY, 0,
                                V4L2_EXPOSURE_APERTURE_PRIORITY}},
      {V4L2_CID_EXPOSURE_ABSOLUTE, {"Exposure Time, Absolute", V4L2_CTRL_TYPE_INTEGER, 1, 2500, 1, 156, 0, 156}},
      {V4L2_CID_EXPOSURE_AUTO_PRIORITY, {"Exposure, Dynamic Framerate", V4L2_CTRL_TYPE_BOOLEAN, 0, 1, 1, 0, 0, 1}},
  };
};

struct FakeFrameInfo {
  std::uint32_t fourcc = 0, width = 0, height = 0, bytes_per_line = 0, sequence = 0;
  int scene = 0;       // the scene at the start of the frame's exposure (its first row)
  int scene_last = 0;  // the scene at the end of its exposure (the last row)
  std::int32_t exposure = 0, gain = 0;  // control values the frame was exposed with
};
using FakeFrameWriter = std::function<void(const FakeFrameInfo&, std::span<std::uint8_t>)>;

inline void default_frame_writer(const FakeFrameInfo& info, std::span<std::uint8_t> bytes) {
  const auto scene = std::uint8_t(info.scene);
  if (info.fourcc == V4L2_PIX_FMT_YUYV) {
    for (size_t i = 0; i < bytes.size(); ++i) bytes[i] = i % 2 == 0 ? scene : 128;
    return;
  }
  std::fill(bytes.begin(), bytes.end(), scene);
  if (info.fourcc == V4L2_PIX_FMT_GREY && bytes.size() >= 3) {
    bytes[1] = std::uint8_t(info.exposure & 0xff);
    bytes[2] = std::uint8_t(info.gain & 0xff);
    // The last pixel shows what the last row saw (a rolling shutter's rows see different times).
    if (bytes.size() >= 4) bytes[bytes.size() - 1] = std::uint8_t(info.scene_last);
  }
}

class FakeV4l2Device {
 public:
  explicit FakeV4l2Device(FakeDeviceConfig config) : config_(std::move(config)) {
    const FakeFormat& first = config_.formats.front();
    set_format(first.fourcc, first.sizes.front().first, first.sizes.front().second);
    interval_ = config_.default_interval;
  }

  // --- test controls ---
  std::int64_t now_ns() const { return now_ns_; }
  // Lets simulated time pass; frames complete into queued buffers (or are lost) on the way.
  void advance_ns(std::int64_t ns) {
    now_ns_ += ns;
    produce_until(now_ns_);
  }
  // The light changes now; frames starting from now on show it.
  void set_scene(int scene) { scene_history_.emplace_back(now_ns_, scene); }
  int scene_at(std::int64_t t) const { return value_at(scene_history_, t, 0); }
  // The camera's pipeline: the scene / the exposure a frame shows is the one of `n` frames earlier.
  void set_scene_delay_frames(int n) { scene_delay_frames_ = n; }
  void set_exposure_delay_frames(int n) { exposure_delay_frames_ = n; }
  // Completes a frame at once into the first queued buffer, stamped `timestamp_ns` and showing
  // the scene of that time (a frame the device held back). Takes the next sequence number.
  bool inject_stale_frame(std::int64_t timestamp_ns) {
    if (!streaming_ || queued_.empty()) return false;
    deliver(timestamp_ns, next_sequence_++, 0, timestamp_ns);
    return true;
  }
  void drop_next_frames(int n) { drop_next_ += n; }        // sequence gap
  void corrupt_next_frames(int n) { corrupt_next_ += n; }  // V4L2_BUF_FLAG_ERROR
  void spurious_wakeups(int n) { spurious_ += n; }         // poll readable, DQBUF EAGAIN
  void stall() { stalled_ = true; }                         // no more frames: poll times out
  void vanish() { vanished_ = true; }                       // unplugged: ENODEV from now on
  void set_frame_writer(FakeFrameWriter writer) { writer_ = std::move(writer); }

  // --- what the test can inspect ---
  const std::vector<std::string>& calls() const { return calls_; }
  // Index of the first call equal to `entry`, or -1.
  long first_call(const std::string& entry) const {
    const auto it = std::find(calls_.begin(), calls_.end(), entry);
    return it == calls_.end() ? -1 : long(it - calls_.begin());
  }
  long count_calls(const std::string& entry) const { return long(std::count(calls_.begin(), calls_.end(), entry)); }
  static std::string s_ctrl_entry(std::uint32_t id, std::int32_t value) {
    return "VIDIOC_S_CTRL " + std::to_string(id) + "=" + std::to_string(value);
  }
  std::int32_t control(std::uint32_t id) const { return config_.controls.at(id).value; }
  bool streaming() const { return streaming_; }
  int open_file_handles() const { return int(open_fds_.size()); }
  int mapped_buffers() const {
    int n = 0;
    for (const auto& b : buffers_) n += b->mapped;
    for (const auto& b : orphans_) n += b->mapped;
    return n;
  }
  std::uint32_t width() const { return format_.width; }
  std::uint32_t height() const { return format_.height; }
  std::uint32_t pixel_format() const { return format_.pixelformat; }
  const FakeDeviceConfig& config() const { return config_; }
  FakeDeviceConfig& config() { return config_; }
  std::uint32_t next_sequence() const { return next_sequence_; }
  // Start time of the next frame the device will expose (CLOCK_MONOTONIC ns).
  std::int64_t next_frame_start_ns() const { return frame_start_ns(next_frame_); }
  std::int64_t frame_interval_ns() const {
    return std::int64_t(interval_.numerator) * 1'000'000'000 / std::int64_t(interval_.denominator);
  }

  // --- the kernel side (called by FakeV4l2) ---
  int open(int fd, int flags) {
    if (vanished_) return fail(ENOENT);
    if ((flags & O_ACCMODE) != O_RDWR && (flags & O_ACCMODE) != O_RDONLY) return fail(EINVAL);
    open_fds_.insert(fd);
    nonblocking_[fd] = (flags & O_NONBLOCK) != 0;
    calls_.push_back("open");
    return fd;
  }
  void close(int fd) {
    calls_.push_back("close");
    open_fds_.erase(fd);
    if (owner_ == fd) {  // the queue is released; mappings stay valid until munmap, as in the kernel
      streaming_ = false;
      for (auto& b : buffers_)
        if (b->mapped) orphans_.push_back(std::move(b));
      buffers_.clear();
      queued_.clear();
      done_.clear();
      owner_ = -1;
    }
  }
  int ioctl(int fd, unsigned long request, void* arg) {
    calls_.push_back(request == VIDIOC_S_CTRL ? s_ctrl_entry(static_cast<v4l2_control*>(arg)->id,
                                                             static_cast<v4l2_control*>(arg)->value)
                                              : ioctl_name(request));
    if (vanished_) return fail(ENODEV);
    switch (request) {
      case VIDIOC_QUERYCAP: return querycap(*static_cast<v4l2_capability*>(arg));
      case VIDIOC_ENUM_FMT: return enum_fmt(*static_cast<v4l2_fmtdesc*>(arg));
      case VIDIOC_G_FMT: return g_fmt(*static_cast<v4l2_format*>(arg));
      case VIDIOC_TRY_FMT: return try_fmt(*static_cast<v4l2_format*>(arg));
      case VIDIOC_S_FMT: return s_fmt(fd, *static_cast<v4l2_format*>(arg));
      case VIDIOC_ENUM_FRAMESIZES: return enum_framesizes(*static_cast<v4l2_frmsizeenum*>(arg));
      case VIDIOC_ENUM_FRAMEINTERVALS: return enum_frameintervals(*static_cast<v4l2_frmivalenum*>(arg));
      case VIDIOC_G_PARM: return g_parm(*static_cast<v4l2_streamparm*>(arg));
      case VIDIOC_S_PARM: return s_parm(fd, *static_cast<v4l2_streamparm*>(arg));
      case VIDIOC_QUERYCTRL: return queryctrl(*static_cast<v4l2_queryctrl*>(arg));
      case VIDIOC_G_CTRL: return g_ctrl(*static_cast<v4l2_control*>(arg));
      case VIDIOC_S_CTRL: return s_ctrl(*static_cast<v4l2_control*>(arg));
      case VIDIOC_REQBUFS: return reqbufs(fd, *static_cast<v4l2_requestbuffers*>(arg));
      case VIDIOC_QUERYBUF: return querybuf(*static_cast<v4l2_buffer*>(arg));
      case VIDIOC_QBUF: return qbuf(fd, *static_cast<v4l2_buffer*>(arg));
      case VIDIOC_DQBUF: return dqbuf(fd, *static_cast<v4l2_buffer*>(arg));
      case VIDIOC_STREAMON: return streamon(fd, *static_cast<int*>(arg));
      case VIDIOC_STREAMOFF: return streamoff(fd, *static_cast<int*>(arg));
      default: return fail(ENOTTY);
    }
  }
  void* mmap(size_t length, int prot, int flags, off_t offset) {
    calls_.push_back("mmap");
    if (vanished_) return mmap_fail(ENODEV);
    if (!(flags & MAP_SHARED) || !(prot & PROT_READ)) return mmap_fail(EINVAL);
    for (auto& b : buffers_) {
      if (off_t(b->offset) != offset) continue;
      if (length > b->memory.size()) return mmap_fail(EINVAL);
      ++b->mapped;
      return b->memory.data();
    }
    return mmap_fail(EINVAL);
  }
  // True when `address` is one of this device's mappings.
  bool munmap(void* address) {
    for (auto* list : {&buffers_, &orphans_}) {
      for (auto& b : *list) {
        if (b->memory.data() != address || b->mapped == 0) continue;
        --b->mapped;
        calls_.push_back("munmap");
        return true;
      }
    }
    return false;
  }
  // revents for a poll that may wait `timeout_ms` (negative: forever) of simulated time.
  short poll(int timeout_ms) {
    calls_.push_back("poll");
    if (vanished_) return POLLERR | POLLHUP;
    if (!streaming_) return POLLERR;
    if (spurious_ > 0) {
      --spurious_;
      return POLLIN;
    }
    const std::int64_t deadline =
        timeout_ms < 0 ? std::numeric_limits<std::int64_t>::max() : now_ns_ + std::int64_t(timeout_ms) * 1'000'000;
    while (done_.empty() && !stalled_ && !queued_.empty() && frame_start_ns(next_frame_ + 1) <= deadline) {
      now_ns_ = frame_start_ns(next_frame_ + 1);
      produce_until(now_ns_);
    }
    if (!done_.empty()) return POLLIN;
    if (timeout_ms < 0) return 0;  // would block forever: the caller sees a timeout
    now_ns_ = deadline;
    produce_until(now_ns_);
    return done_.empty() ? 0 : POLLIN;
  }

 private:
  struct Buffer {
    std::uint32_t index = 0, offset = 0;
    std::vector<std::uint8_t> memory;
    int mapped = 0;
    enum class State { Dequeued, Queued, Done } state = State::Dequeued;
    std::uint32_t sequence = 0, flags = 0, bytesused = 0;
    std::int64_t timestamp_ns = 0;
  };

  static int fail(int err) {
    errno = err;
    return -1;
  }
  static void* mmap_fail(int err) {
    errno = err;
    return MAP_FAILED;
  }
  static std::string ioctl_name(unsigned long request) {
    switch (request) {
      case VIDIOC_QUERYCAP: return "VIDIOC_QUERYCAP";
      case VIDIOC_ENUM_FMT: return "VIDIOC_ENUM_FMT";
      case VIDIOC_G_FMT: return "VIDIOC_G_FMT";
      case VIDIOC_TRY_FMT: return "VIDIOC_TRY_FMT";
      case VIDIOC_S_FMT: return "VIDIOC_S_FMT";
      case VIDIOC_ENUM_FRAMESIZES: return "VIDIOC_ENUM_FRAMESIZES";
      case VIDIOC_ENUM_FRAMEINTERVALS: return "VIDIOC_ENUM_FRAMEINTERVALS";
      case VIDIOC_G_PARM: return "VIDIOC_G_PARM";
      case VIDIOC_S_PARM: return "VIDIOC_S_PARM";
      case VIDIOC_QUERYCTRL: return "VIDIOC_QUERYCTRL";
      case VIDIOC_G_CTRL: return "VIDIOC_G_CTRL";
      case VIDIOC_REQBUFS: return "VIDIOC_REQBUFS";
      case VIDIOC_QUERYBUF: return "VIDIOC_QUERYBUF";
      case VIDIOC_QBUF: return "VIDIOC_QBUF";
      case VIDIOC_DQBUF: return "VIDIOC_DQBUF";
      case VIDIOC_STREAMON: return "VIDIOC_STREAMON";
      case VIDIOC_STREAMOFF: return "VIDIOC_STREAMOFF";
      default: return "ioctl " + std::to_string(request);
    }
  }
  static int value_at(const std::vector<std::pair<std::int64_t, int>>& history, std::int64_t t, int initial) {
    int value = initial;
    for (const auto& [when, v] : history)
      if (when <= t) value = v;
    return value;
  }
  template <size_t N>
  static void copy_name(__u8 (&field)[N], const std::string& text) {
    std::memset(field, 0, N);
    std::memcpy(field, text.data(), std::min(text.size(), N - 1));
  }
  static std::uint32_t bytes_per_pixel(std::uint32_t fourcc) {
    return fourcc == V4L2_PIX_FMT_YUYV ? 2 : fourcc == V4L2_PIX_FMT_GREY ? 1 : 0;
  }
  const FakeFormat* find_format(std::uint32_t fourcc) const {
    for (const auto& f : config_.formats)
      if (f.fourcc == fourcc) return &f;
    return nullptr;
  }
  bool owned_by_other(int fd) const { return owner_ >= 0 && owner_ != fd; }
  bool busy() const { return !buffers_.empty(); }

  // The kernel adjusts, never refuses: unknown fourcc -> the first format, size -> the nearest.
  v4l2_pix_format adjusted(const v4l2_pix_format& wanted) const {
    const FakeFormat* format = find_format(wanted.pixelformat);
    if (!format) format = &config_.formats.front();
    std::pair<std::uint32_t, std::uint32_t> best = format->sizes.front();
    std::uint64_t best_distance = std::numeric_limits<std::uint64_t>::max();
    for (const auto& [w, h] : format->sizes) {  // uvcvideo: the area not shared by both rectangles
      const std::uint64_t common = std::uint64_t(std::min(w, wanted.width)) * std::min(h, wanted.height);
      const std::uint64_t distance = std::uint64_t(w) * h + std::uint64_t(wanted.width) * wanted.height - 2 * common;
      if (distance < best_distance) {
        best_distance = distance;
        best = {w, h};
      }
    }
    v4l2_pix_format result{};
    result.pixelformat = format->fourcc;
    result.width = best.first;
    result.height = best.second;
    result.field = V4L2_FIELD_NONE;
    result.bytesperline = bytes_per_pixel(format->fourcc) * best.first;
    result.sizeimage = result.bytesperline ? result.bytesperline * best.second : best.first * best.second * 2;
    result.colorspace = V4L2_COLORSPACE_SRGB;
    return result;
  }
  void set_format(std::uint32_t fourcc, std::uint32_t w, std::uint32_t h) {
    v4l2_pix_format wanted{};
    wanted.pixelformat = fourcc;
    wanted.width = w;
    wanted.height = h;
    format_ = adjusted(wanted);
  }

  int querycap(v4l2_capability& cap) const {
    cap = v4l2_capability{};
    copy_name(cap.driver, config_.driver);
    copy_name(cap.card, config_.card);
    copy_name(cap.bus_info, config_.bus_info);
    cap.version = 0x060100;
    cap.device_caps = config_.device_caps;
    cap.capabilities = config_.device_caps | V4L2_CAP_DEVICE_CAPS | V4L2_CAP_META_CAPTURE;
    return 0;
  }
  int enum_fmt(v4l2_fmtdesc& desc) const {
    if (desc.type != V4L2_BUF_TYPE_VIDEO_CAPTURE || desc.index >= config_.formats.size()) return fail(EINVAL);
    const FakeFormat& f = config_.formats[desc.index];
    const std::uint32_t index = desc.index;
    desc = v4l2_fmtdesc{};
    desc.index = index;
    desc.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    desc.pixelformat = f.fourcc;
    desc.flags = bytes_per_pixel(f.fourcc) ? 0 : V4L2_FMT_FLAG_COMPRESSED;
    copy_name(desc.description, f.description);
    return 0;
  }
  int g_fmt(v4l2_format& format) const {
    if (format.type != V4L2_BUF_TYPE_VIDEO_CAPTURE) return fail(EINVAL);
    format.fmt.pix = format_;
    return 0;
  }
  int try_fmt(v4l2_format& format) const {
    if (format.type != V4L2_BUF_TYPE_VIDEO_CAPTURE) return fail(EINVAL);
    format.fmt.pix = adjusted(format.fmt.pix);
    return 0;
  }
  int s_fmt(int fd, v4l2_format& format) {
    if (format.type != V4L2_BUF_TYPE_VIDEO_CAPTURE) return fail(EINVAL);
    if (owned_by_other(fd) || busy()) return fail(EBUSY);  // vb2_is_busy
    format_ = adjusted(format.fmt.pix);
    format.fmt.pix = format_;
    return 0;
  }
  int enum_framesizes(v4l2_frmsizeenum& size) const {
    const FakeFormat* f = find_format(size.pixel_format);
    if (!f || size.index >= f->sizes.size()) return fail(EINVAL);
    size.type = V4L2_FRMSIZE_TYPE_DISCRETE;
    size.discrete.width = f->sizes[size.index].first;
    size.discrete.height = f->sizes[size.index].second;
    return 0;
  }
  int enum_frameintervals(v4l2_frmivalenum& interval) const {
    const FakeFormat* f = find_format(interval.pixel_format);
    if (!f || interval.index >= config_.intervals.size()) return fail(EINVAL);
    const auto size = std::make_pair(interval.width, interval.height);
    if (std::find(f->sizes.begin(), f->sizes.end(), size) == f->sizes.end()) return fail(EINVAL);
    interval.type = V4L2_FRMIVAL_TYPE_DISCRETE;
    interval.discrete = config_.intervals[interval.index];
    return 0;
  }
  int g_parm(v4l2_streamparm& parm) const {
    if (!config_.timeperframe) return fail(ENOTTY);
    if (parm.type != V4L2_BUF_TYPE_VIDEO_CAPTURE) return fail(EINVAL);
    parm.parm.capture = v4l2_captureparm{};
    parm.parm.capture.capability = V4L2_CAP_TIMEPERFRAME;
    parm.parm.capture.timeperframe = interval_;
    parm.parm.capture.readbuffers = 0;
    return 0;
  }
  int s_parm(int fd, v4l2_streamparm& parm) {
    if (!config_.timeperframe) return fail(ENOTTY);
    if (parm.type != V4L2_BUF_TYPE_VIDEO_CAPTURE) return fail(EINVAL);
    if (owned_by_other(fd) || streaming_) return fail(EBUSY);  // uvcvideo refuses while streaming
    const v4l2_fract wanted = parm.parm.capture.timeperframe;
    v4l2_fract best = config_.default_interval;
    if (wanted.numerator != 0 && wanted.denominator != 0) {
      const double seconds = double(wanted.numerator) / wanted.denominator;
      double best_distance = std::numeric_limits<double>::max();
      for (const auto& candidate : config_.intervals) {
        const double distance = std::abs(double(candidate.numerator) / candidate.denominator - seconds);
        if (distance < best_distance) {
          best_distance = distance;
          best = candidate;
        }
      }
    }
    interval_ = best;
    return g_parm(parm);
  }
  int queryctrl(v4l2_queryctrl& query) const {
    const std::uint32_t next_flags = V4L2_CTRL_FLAG_NEXT_CTRL | V4L2_CTRL_FLAG_NEXT_COMPOUND;
    std::map<std::uint32_t, FakeControl>::const_iterator it;
    if (query.id & next_flags) {
      it = config_.controls.upper_bound(query.id & ~next_flags);
    } else {
      it = config_.controls.find(query.id);
    }
    if (it == config_.controls.end()) return fail(EINVAL);
    const FakeControl& c = it->second;
    query = v4l2_queryctrl{};
    query.id = it->first;
    query.type = c.type;
    copy_name(query.name, c.name);
    query.minimum = c.minimum;
    query.maximum = c.maximum;
    query.step = c.step;
    query.default_value = c.default_value;
    query.flags = c.flags | (it->first == V4L2_CID_EXPOSURE_ABSOLUTE && !manual_exposure() ? V4L2_CTRL_FLAG_INACTIVE : 0);
    return 0;
  }
  bool manual_exposure() const {
    const auto it = config_.controls.find(V4L2_CID_EXPOSURE_AUTO);
    return it == config_.controls.end() || it->second.value == V4L2_EXPOSURE_MANUAL;
  }
  int g_ctrl(v4l2_control& control) const {
    const auto it = config_.controls.find(control.id);
    if (it == config_.controls.end()) return fail(EINVAL);
    control.value = it->second.value;
    return 0;
  }
  int s_ctrl(v4l2_control& control) {
    const auto it = config_.controls.find(control.id);
    if (it == config_.controls.end()) return fail(EINVAL);
    FakeControl& c = it->second;
    if (c.flags & (V4L2_CTRL_FLAG_READ_ONLY | V4L2_CTRL_FLAG_DISABLED)) return fail(EACCES);
    if (control.id == V4L2_CID_EXPOSURE_ABSOLUTE && !manual_exposure()) return fail(EACCES);  // inactive
    std::int32_t value = control.value;
    if (c.type == V4L2_CTRL_TYPE_MENU || c.type == V4L2_CTRL_TYPE_BOOLEAN) {
      if (value < c.minimum || value > c.maximum) return fail(ERANGE);
    } else {  // integer: rounded to the step and clamped, as v4l2-ctrls does
      value = std::clamp(value, c.minimum, c.maximum);
      const std::int32_t step = std::max(c.step, 1);
      value = c.minimum + (value - c.minimum + step / 2) / step * step;
      if (value > c.maximum) value -= step;
    }
    c.value = value;
    control.value = value;
    if (control.id == V4L2_CID_EXPOSURE_ABSOLUTE) exposure_history_.emplace_back(now_ns_, value);
    if (control.id == V4L2_CID_GAIN) gain_history_.emplace_back(now_ns_, value);
    return 0;
  }
  int reqbufs(int fd, v4l2_requestbuffers& request) {
    if (request.type != V4L2_BUF_TYPE_VIDEO_CAPTURE || request.memory != V4L2_MEMORY_MMAP) return fail(EINVAL);
    if (owned_by_other(fd) || streaming_) return fail(EBUSY);
    if (mapped_buffers() > 0) return fail(EBUSY);  // buffers in use cannot be freed or reallocated
    buffers_.clear();
    queued_.clear();
    done_.clear();
    if (request.count == 0) {
      owner_ = -1;
      return 0;
    }
    request.count = std::clamp(request.count, config_.min_buffers, config_.max_buffers);
    const std::uint32_t page = 4096;
    const std::uint32_t stride = (format_.sizeimage + page - 1) / page * page;
    for (std::uint32_t i = 0; i < request.count; ++i) {
      auto b = std::make_unique<Buffer>();
      b->index = i;
      b->offset = i * stride;
      b->memory.assign(format_.sizeimage, 0);
      buffers_.push_back(std::move(b));
    }
    owner_ = fd;
    request.capabilities = V4L2_BUF_CAP_SUPPORTS_MMAP;
    return 0;
  }
  void fill(const Buffer& b, v4l2_buffer& out) const {
    out.index = b.index;
    out.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    out.memory = V4L2_MEMORY_MMAP;
    out.length = std::uint32_t(b.memory.size());
    out.m.offset = b.offset;
    out.bytesused = b.bytesused;
    out.field = V4L2_FIELD_NONE;
    out.sequence = b.sequence;
    out.timestamp.tv_sec = b.timestamp_ns / 1'000'000'000;
    out.timestamp.tv_usec = (b.timestamp_ns % 1'000'000'000) / 1000;
    out.flags = config_.timestamp_flags | b.flags | (b.mapped ? V4L2_BUF_FLAG_MAPPED : 0) |
                (b.state == Buffer::State::Queued ? V4L2_BUF_FLAG_QUEUED : 0) |
                (b.state == Buffer::State::Done ? V4L2_BUF_FLAG_DONE : 0);
  }
  int querybuf(v4l2_buffer& buffer) const {
    if (buffer.type != V4L2_BUF_TYPE_VIDEO_CAPTURE || buffer.index >= buffers_.size()) return fail(EINVAL);
    fill(*buffers_[buffer.index], buffer);
    return 0;
  }
  int qbuf(int fd, v4l2_buffer& buffer) {
    if (owned_by_other(fd)) return fail(EBUSY);
    if (buffer.type != V4L2_BUF_TYPE_VIDEO_CAPTURE || buffer.memory != V4L2_MEMORY_MMAP ||
        buffer.index >= buffers_.size())
      return fail(EINVAL);
    Buffer& b = *buffers_[buffer.index];
    if (b.state != Buffer::State::Dequeued) return fail(EINVAL);
    b.state = Buffer::State::Queued;
    queued_.push_back(b.index);
    fill(b, buffer);
    return 0;
  }
  int dqbuf(int fd, v4l2_buffer& buffer) {
    if (owned_by_other(fd)) return fail(EBUSY);
    if (buffer.type != V4L2_BUF_TYPE_VIDEO_CAPTURE || buffer.memory != V4L2_MEMORY_MMAP) return fail(EINVAL);
    if (!streaming_) return fail(EINVAL);
    if (done_.empty()) {
      if (nonblocking_[fd]) return fail(EAGAIN);
      if (poll(-1) != POLLIN) return fail(EIO);  // a blocking wait that would never end
    }
    Buffer& b = *buffers_[done_.front()];
    done_.pop_front();
    b.state = Buffer::State::Dequeued;
    fill(b, buffer);
    return 0;
  }
  int streamon(int fd, int type) {
    if (type != V4L2_BUF_TYPE_VIDEO_CAPTURE) return fail(EINVAL);
    if (owned_by_other(fd)) return fail(EBUSY);
    if (buffers_.empty()) return fail(EINVAL);
    if (streaming_) return 0;
    streaming_ = true;
    stream_start_us_ = (now_ns_ + 999) / 1000;
    stream_interval_ = interval_;
    next_frame_ = 0;
    return 0;
  }
  int streamoff(int fd, int type) {
    if (type != V4L2_BUF_TYPE_VIDEO_CAPTURE) return fail(EINVAL);
    if (owned_by_other(fd)) return fail(EBUSY);
    streaming_ = false;
    for (auto& b : buffers_) b->state = Buffer::State::Dequeued;
    queued_.clear();
    done_.clear();
    return 0;
  }

  // Start of frame k in whole microseconds, as ns.
  std::int64_t frame_start_ns(std::int64_t k) const {
    const std::int64_t us = stream_start_us_ + k * std::int64_t(stream_interval_.numerator) * 1'000'000 /
                                                   std::int64_t(stream_interval_.denominator);
    return us * 1000;
  }
  // Completes every frame that has ended by time t.
  void produce_until(std::int64_t t) {
    while (streaming_ && !stalled_ && frame_start_ns(next_frame_ + 1) <= t) {
      const std::int64_t start = frame_start_ns(next_frame_);
      const std::uint32_t sequence = next_sequence_++;
      ++next_frame_;
      if (drop_next_ > 0) {
        --drop_next_;
        continue;
      }
      if (queued_.empty()) continue;  // no buffer: the frame is lost
      std::uint32_t flags = 0;
      if (corrupt_next_ > 0) {
        --corrupt_next_;
        flags = V4L2_BUF_FLAG_ERROR;
      }
      deliver(start, sequence, flags);
    }
  }
  // Completes the frame of the slot starting at `slot_ns` into the first queued buffer.
  // `injected_stamp`: a held-back frame, exposed at and stamped with that time.
  void deliver(std::int64_t slot_ns, std::uint32_t sequence, std::uint32_t flags,
               std::optional<std::int64_t> injected_stamp = std::nullopt) {
    Buffer& b = *buffers_[queued_.front()];
    queued_.pop_front();
    const std::int64_t period = frame_interval_ns();
    FakeFrameInfo info;
    info.fourcc = format_.pixelformat;
    info.width = format_.width;
    info.height = format_.height;
    info.bytes_per_line = format_.bytesperline;
    info.sequence = sequence;
    // Controls are latched at the slot's start (minus the pipeline's latency).
    const std::int64_t latched_at = slot_ns - exposure_delay_frames_ * period;
    info.exposure = value_at(exposure_history_, latched_at, initial_control(V4L2_CID_EXPOSURE_ABSOLUTE));
    info.gain = value_at(gain_history_, latched_at, initial_control(V4L2_CID_GAIN));
    // The exposure of the first row begins at `begin`, that of the last row ends at `end`.
    std::int64_t begin = slot_ns, end = slot_ns + period;
    if (!injected_stamp && config_.rolling_readout_ns >= 0)
      begin = end - config_.rolling_readout_ns - std::int64_t(info.exposure) * 100'000;
    info.scene = scene_at(begin - scene_delay_frames_ * period);
    info.scene_last = config_.rolling_readout_ns >= 0 ? scene_at(end - 1 - scene_delay_frames_ * period) : info.scene;
    writer_(info, std::span<std::uint8_t>(b.memory.data(), format_.sizeimage));
    b.bytesused = format_.sizeimage;
    b.sequence = sequence;
    const bool start_of_exposure =
        (config_.timestamp_flags & V4L2_BUF_FLAG_TSTAMP_SRC_MASK) == V4L2_BUF_FLAG_TSTAMP_SRC_SOE;
    b.timestamp_ns = injected_stamp ? *injected_stamp : start_of_exposure ? begin : end;
    b.flags = flags;
    b.state = Buffer::State::Done;
    done_.push_back(b.index);
  }
  std::int32_t initial_control(std::uint32_t id) const {
    const auto it = config_.controls.find(id);
    return it == config_.controls.end() ? 0 : it->second.default_value;
  }

  FakeDeviceConfig config_;
  v4l2_pix_format format_{};
  v4l2_fract interval_{1, 25}, stream_interval_{1, 25};
  std::set<int> open_fds_;
  std::map<int, bool> nonblocking_;
  int owner_ = -1;
  std::vector<std::unique_ptr<Buffer>> buffers_, orphans_;
  std::deque<std::uint32_t> queued_, done_;
  bool streaming_ = false, stalled_ = false, vanished_ = false;
  std::int64_t now_ns_ = 1'000'000'000'000;  // simulated CLOCK_MONOTONIC (1000 s after boot)
  std::int64_t stream_start_us_ = 0, next_frame_ = 0;
  std::uint32_t next_sequence_ = 0;
  int drop_next_ = 0, corrupt_next_ = 0, spurious_ = 0;
  int scene_delay_frames_ = 0, exposure_delay_frames_ = 0;
  std::vector<std::pair<std::int64_t, int>> scene_history_, exposure_history_, gain_history_;
  FakeFrameWriter writer_ = default_frame_writer;
  std::vector<std::string> calls_;
};

// The fake kernel: device nodes by path, file descriptors, and the V4l2Syscalls the camera calls.
class FakeV4l2 : public acquisition::V4l2Syscalls {
 public:
  FakeV4l2Device& add_device(const std::string& path, FakeDeviceConfig config = {}) {
    auto& slot = devices_[path];
    slot = std::make_unique<FakeV4l2Device>(std::move(config));
    return *slot;
  }
  FakeV4l2Device& device(const std::string& path) { return *devices_.at(path); }

  int open(const char* path, int flags) override {
    const auto it = devices_.find(path);
    if (it == devices_.end()) {
      errno = ENOENT;
      return -1;
    }
    const int fd = next_fd_;
    if (it->second->open(fd, flags) < 0) return -1;
    ++next_fd_;
    fds_[fd] = it->second.get();
    return fd;
  }
  int close(int fd) override {
    FakeV4l2Device* device = find(fd);
    if (!device) return -1;
    device->close(fd);
    fds_.erase(fd);
    return 0;
  }
  int ioctl(int fd, unsigned long request, void* arg) override {
    FakeV4l2Device* device = find(fd);
    return device ? device->ioctl(fd, request, arg) : -1;
  }
  void* mmap(void* /*addr*/, size_t length, int prot, int flags, int fd, off_t offset) override {
    FakeV4l2Device* device = find(fd);
    return device ? device->mmap(length, prot, flags, offset) : MAP_FAILED;
  }
  int munmap(void* addr, size_t /*length*/) override {
    for (auto& [path, device] : devices_)
      if (device->munmap(addr)) return 0;
    errno = EINVAL;
    return -1;
  }
  // The devices' simulated CLOCK_MONOTONIC (they start equal; the latest one if they drifted apart).
  std::int64_t monotonic_ns() override {
    std::int64_t now = 0;
    for (const auto& [path, device] : devices_) now = std::max(now, device->now_ns());
    return now;
  }
  int poll(pollfd* fds, nfds_t nfds, int timeout_ms) override {
    if (nfds != 1) {  // the camera polls one descriptor
      errno = EINVAL;
      return -1;
    }
    FakeV4l2Device* device = fds_.count(fds[0].fd) ? fds_[fds[0].fd] : nullptr;
    if (!device) {
      fds[0].revents = POLLNVAL;
      return 1;
    }
    fds[0].revents = device->poll(timeout_ms);
    return fds[0].revents ? 1 : 0;
  }

 private:
  FakeV4l2Device* find(int fd) {
    const auto it = fds_.find(fd);
    if (it == fds_.end()) {
      errno = EBADF;
      return nullptr;
    }
    return it->second;
  }

  std::map<std::string, std::unique_ptr<FakeV4l2Device>> devices_;
  std::map<int, FakeV4l2Device*> fds_;
  int next_fd_ = 100;
};

// The fake's default frame interval, 1/25 s.
inline constexpr std::int64_t kPeriodNs = 40'000'000;

// GREY 64 x 48 at 1/25 s, decoded linearly so that pixel (0, 0) * 255 is the fake's scene value
// and pixel (1, 0) * 255 the exposure control value the frame was exposed with.
inline acquisition::V4l2CameraOptions grey_options() {
  acquisition::V4l2CameraOptions options;
  options.device = "/dev/video0";
  options.pixel_format = "GREY";
  options.width = 64;
  options.height = 48;
  options.frame_interval_s = 0.04;
  options.exposure_us = 10'000;
  options.transfer = Transfer::Linear;
  return options;
}

}  // namespace btfkit::test
