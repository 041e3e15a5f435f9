#pragma once
// A V4L2 (Video4Linux2) capture device as a btfkit Camera: single-planar video capture with
// memory-mapped streaming I/O, manual exposure and gain, and fresh frames after a change.
// docs/camera-v4l2.md describes the ioctl sequence, the freshness rule and the error messages.
#include <climits>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "acquisition/camera.hpp"
#include "acquisition/pixel_formats.hpp"
#include "acquisition/v4l2_syscalls.hpp"

namespace btfkit::acquisition {

// Where device nodes and their sysfs entries are (changed only by tests).
struct V4l2ScanOptions {
  std::filesystem::path dev_dir = "/dev";                      // video<N> nodes
  std::filesystem::path sysfs_dir = "/sys/class/video4linux";  // <node>/device/../serial (USB serial)
};

struct V4l2CameraOptions {
  std::string id;                     // name in records; "": the USB serial, else bus_info, else the path
  std::string device = "/dev/video0";  // used when no match_* is set
  // Pick the device by substrings instead (every non-empty one must match; exactly one capture
  // device may match): of VIDIOC_QUERYCAP's card and bus_info, and of the USB serial from sysfs.
  std::string match_card, match_bus_info, match_serial;
  V4l2ScanOptions scan;

  int width = 0, height = 0;  // 0 keeps the driver's current value; otherwise the driver must grant it exactly
  std::string pixel_format;   // fourcc ("YUYV", "MJPG", "GREY", "Y16", "RG16", ...); "" keeps the current one
  double frame_interval_s = 0;  // VIDIOC_S_PARM; 0 keeps the current one. Long exposures need a long interval
  unsigned buffer_count = 4;    // VIDIOC_REQBUFS; the driver may grant more or fewer (at least 2 needed)
  double timeout_s = 2;         // longest wait for one frame, on top of two frame intervals
  int skip_frames = 0;          // frames discarded after the first fresh one (a light that shows late)
  // A new exposure or gain is taken to apply to frames whose exposure begins at least this many
  // frame intervals after VIDIOC_S_CTRL returned; earlier frames are never returned, so a frame's
  // recorded exposure and gain are the ones it was taken with. 1 suits a sensor that latches a
  // control at the next frame start; cameras that apply controls N frames late need N (found by
  // experiment: `btfkit devices` cannot tell). docs/camera-v4l2.md, "Controls and their latency".
  int control_latency_frames = 1;
  std::optional<double> exposure_us;  // set at open; unset leaves the device's value (auto exposure still off)
  std::optional<double> gain;         // linear; set at open (see gain_control_at_unity)
  // The gain control value that means 1x. Linear gain g is written as round(g * this), clamped to
  // the control's range; 0 takes the control's default value as 1x. This assumes a control linear
  // in gain; check your sensor (`btfkit devices` lists the control's range and default).
  double gain_control_at_unity = 0;
  TransferCurve transfer = Transfer::Auto;  // pixel decoding; Auto: per format (pixel_formats.hpp)
};

// The rig file's "v4l2" object: the fields above by name, plus "transfer": "auto" | "srgb" |
// "linear". Unknown fields are errors naming the field.
void from_json(const nlohmann::json& j, V4l2CameraOptions& options);

struct V4l2FrameSize {
  int width = 0, height = 0;  // for stepwise/continuous sizes: the maximum, with the range in `range`
  std::string range;          // "" for a discrete size; else "min_w x min_h .. max_w x max_h step sx x sy"
  // Frame intervals (seconds). For stepwise/continuous intervals: {min, max}, intervals_stepwise true.
  std::vector<double> intervals_s;
  bool intervals_stepwise = false;
};

struct V4l2FormatInfo {
  std::string fourcc;       // "YUYV"
  std::string description;  // the driver's ("YUYV 4:2:2")
  bool compressed = false, emulated = false;
  bool supported = false;   // btfkit can convert it (pixel_formats.hpp)
  std::vector<V4l2FrameSize> sizes;
};

struct V4l2ControlInfo {
  std::uint32_t id = 0;       // V4L2_CID_*
  std::string name;
  std::uint32_t type = 0;     // enum v4l2_ctrl_type
  std::int64_t minimum = 0, maximum = 0, step = 0, default_value = 0;
  std::int64_t value = 0;     // current (0 when it cannot be read)
  std::uint32_t flags = 0;    // V4L2_CTRL_FLAG_*
};

struct V4l2DeviceInfo {
  std::string path, card, driver, bus_info, serial;
  std::uint32_t capabilities = 0, device_caps = 0;
  bool can_capture = false;  // single-planar video capture with streaming I/O: usable as a V4l2Camera
  std::vector<V4l2FormatInfo> formats;
  std::vector<V4l2ControlInfo> controls;
  std::string error;         // why the node could not be queried ("" if it could)
};

// /dev/video<N> nodes in `scan.dev_dir`, sorted by N.
std::vector<std::filesystem::path> find_v4l2_nodes(const V4l2ScanOptions& scan = {});
// Queries every node (capture-capable or not); nodes that cannot be opened are listed with `error`.
std::vector<V4l2DeviceInfo> list_v4l2_devices(V4l2Syscalls& sys = real_v4l2_syscalls(),
                                              const V4l2ScanOptions& scan = {});

// One V4L2 capture device, streaming from construction to destruction. Not thread-safe.
class V4l2Camera : public Camera {
 public:
  // Opens, configures and starts streaming. Throws CameraError naming the device.
  explicit V4l2Camera(const V4l2CameraOptions& options, V4l2Syscalls& sys = real_v4l2_syscalls());
  ~V4l2Camera() override;  // STREAMOFF, munmap, close; never throws
  V4l2Camera(const V4l2Camera&) = delete;
  V4l2Camera& operator=(const V4l2Camera&) = delete;

  std::string id() const override { return id_; }
  int width() const override { return layout_.width; }
  int height() const override { return layout_.height; }
  // Rounds to the 100 us unit of V4L2_CID_EXPOSURE_ABSOLUTE and clamps to its range. Throws
  // CameraError if the exposure is longer than the frame interval (set frame_interval_s).
  void set_exposure_us(double exposure_us) override;
  void set_gain(double gain) override;
  Frame fresh_frame(std::int64_t changed_at_ns) override;

  const std::string& device_path() const { return path_; }
  std::uint32_t pixel_format() const { return layout_.fourcc; }
  double frame_interval_s() const { return double(frame_period_ns_) * 1e-9; }
  double exposure_us() const { return exposure_us_; }
  double gain() const { return gain_; }
  unsigned buffer_count() const { return unsigned(buffers_.size()); }

 private:
  class Fd {  // closes on destruction
   public:
    Fd(V4l2Syscalls& sys, int fd) : sys_(&sys), fd_(fd) {}
    ~Fd() { if (fd_ >= 0) sys_->close(fd_); }
    Fd(const Fd&) = delete;
    Fd& operator=(const Fd&) = delete;
    int get() const { return fd_; }
   private:
    V4l2Syscalls* sys_;
    int fd_;
  };
  class MappedBuffer {  // one mmap'ed driver buffer, unmapped on destruction
   public:
    MappedBuffer(V4l2Syscalls& sys, void* data, std::size_t length) : sys_(&sys), data_(data), length_(length) {}
    ~MappedBuffer() { if (data_) sys_->munmap(data_, length_); }
    MappedBuffer(MappedBuffer&& other) noexcept
        : sys_(other.sys_), data_(other.data_), length_(other.length_) { other.data_ = nullptr; }
    MappedBuffer& operator=(MappedBuffer&&) = delete;
    const std::uint8_t* data() const { return static_cast<const std::uint8_t*>(data_); }
    std::size_t length() const { return length_; }
   private:
    V4l2Syscalls* sys_;
    void* data_;
    std::size_t length_;
  };
  struct Dequeued;

  [[noreturn]] void fail(const std::string& what) const;
  [[noreturn]] void fail_errno(const std::string& what, int err) const;
  int xioctl(unsigned long request, void* arg);  // retries EINTR; returns 0 or errno
  void check_capabilities(const V4l2ScanOptions& scan);
  void configure_format(const V4l2CameraOptions& options);
  void configure_frame_interval(double interval_s);
  void configure_controls(const V4l2CameraOptions& options);
  void start_streaming(unsigned buffer_count);
  std::optional<Dequeued> dequeue();           // nullopt on EAGAIN
  void requeue(std::uint32_t index);
  bool wait_readable(int timeout_ms);         // false on timeout
  Frame make_frame(const Dequeued& buffer) const;
  std::int64_t exposure_start_ns(const Dequeued& buffer) const;
  void note_control_change(double old_exposure_us);

  V4l2Syscalls& sys_;
  std::string path_, id_, card_, bus_info_;
  Fd fd_;
  PixelLayout layout_;
  PixelConversionOptions conversion_;
  std::int64_t frame_period_ns_ = 0;
  int skip_frames_ = 0;
  double timeout_s_ = 2;
  std::uint32_t exposure_control_ = 0, gain_control_ = 0;  // 0: the device has none
  std::int64_t exposure_min_ = 0, exposure_max_ = 0, exposure_step_ = 1;
  std::int64_t gain_min_ = 0, gain_max_ = 0, gain_step_ = 1;
  double gain_unity_ = 0;
  double exposure_us_ = 0, gain_ = 1;
  int control_latency_frames_ = 1;
  // When the last exposure or gain write returned (CLOCK_MONOTONIC), and the longest exposure a
  // frame may have had since (the old one or the new one): frames exposed before the change plus
  // the latency are not returned.
  std::int64_t control_changed_at_ns_ = INT64_MIN;
  double exposure_bound_us_ = 0;
  std::vector<MappedBuffer> buffers_;  // declared after fd_: unmapped before the close
  bool streaming_ = false;
};

}  // namespace btfkit::acquisition
