#include "acquisition/v4l2_camera.hpp"

#include "core/json_io.hpp"

#include <fcntl.h>
#include <linux/videodev2.h>
#include <sys/mman.h>

#include <algorithm>
#include <cerrno>
#include <climits>
#include <cmath>
#include <cstring>
#include <fstream>
#include <numeric>
#include <sstream>

namespace btfkit::acquisition {

void from_json(const nlohmann::json& j, V4l2CameraOptions& o) {
  const std::string ctx = "v4l2";
  check_known_fields(j, {"id", "device", "match_card", "match_bus_info", "match_serial", "width", "height", "pixel_format",
                         "frame_interval_s", "buffer_count", "timeout_s", "skip_frames", "control_latency_frames",
                         "exposure_us", "gain", "gain_control_at_unity", "transfer"}, ctx);
  o.id = json_field_or<std::string>(j, "id", o.id, ctx);
  o.device = json_field_or<std::string>(j, "device", o.device, ctx);
  o.match_card = json_field_or<std::string>(j, "match_card", o.match_card, ctx);
  o.match_bus_info = json_field_or<std::string>(j, "match_bus_info", o.match_bus_info, ctx);
  o.match_serial = json_field_or<std::string>(j, "match_serial", o.match_serial, ctx);
  o.width = json_field_or<int>(j, "width", o.width, ctx);
  o.height = json_field_or<int>(j, "height", o.height, ctx);
  o.pixel_format = json_field_or<std::string>(j, "pixel_format", o.pixel_format, ctx);
  o.frame_interval_s = json_field_or<double>(j, "frame_interval_s", o.frame_interval_s, ctx);
  o.buffer_count = json_field_or<unsigned>(j, "buffer_count", o.buffer_count, ctx);
  o.timeout_s = json_field_or<double>(j, "timeout_s", o.timeout_s, ctx);
  o.skip_frames = json_field_or<int>(j, "skip_frames", o.skip_frames, ctx);
  o.control_latency_frames = json_field_or<int>(j, "control_latency_frames", o.control_latency_frames, ctx);
  if (j.contains("exposure_us")) o.exposure_us = json_field<double>(j, "exposure_us", ctx);
  if (j.contains("gain")) o.gain = json_field<double>(j, "gain", ctx);
  o.gain_control_at_unity = json_field_or<double>(j, "gain_control_at_unity", o.gain_control_at_unity, ctx);
  try {
    o.transfer = parse_transfer(json_field_or<std::string>(j, "transfer", "auto", ctx));
  } catch (const Error&) {
    throw Error(ctx + ": transfer must be \"auto\", \"srgb\" or \"linear\"");
  }
}
namespace {

constexpr int kMaxConsecutiveBadFrames = 10;  // V4L2_BUF_FLAG_ERROR or undecodable, in a row
constexpr int kMaxSpuriousWakeups = 100;      // poll said readable, DQBUF said EAGAIN

// The ioctl, retried on EINTR; 0 or the errno.
int ioctl_errno(V4l2Syscalls& sys, int fd, unsigned long request, void* arg) {
  for (;;) {
    if (sys.ioctl(fd, request, arg) == 0) return 0;
    if (errno != EINTR) return errno;
  }
}

std::string error_text(int err) { return std::strerror(err); }

template <size_t N>
std::string c_string(const __u8 (&field)[N]) {
  const char* text = reinterpret_cast<const char*>(field);
  return std::string(text, strnlen(text, N));
}

std::string format_seconds(double s) {
  std::ostringstream out;
  out.precision(6);
  out << s << " s";
  return out.str();
}

double fraction_seconds(const v4l2_fract& f) { return f.denominator == 0 ? 0.0 : double(f.numerator) / f.denominator; }

// A frame interval as the fraction drivers expect: 1/30 rather than 33333/1000000.
v4l2_fract to_fraction(double seconds) {
  const double rate = 1.0 / seconds;
  if (rate >= 1 && std::abs(rate - std::round(rate)) < 1e-6 * rate) return v4l2_fract{1, __u32(std::lround(rate))};
  __u64 numerator = __u64(std::llround(seconds * 1e6)), denominator = 1'000'000;
  const __u64 divisor = std::gcd(numerator, denominator);
  numerator /= divisor;
  denominator /= divisor;
  return v4l2_fract{__u32(numerator), __u32(denominator)};
}

// Capabilities of this node (not the whole physical device) when the driver reports them.
std::uint32_t node_caps(const v4l2_capability& cap) {
  return (cap.capabilities & V4L2_CAP_DEVICE_CAPS) ? cap.device_caps : cap.capabilities;
}

bool usable_for_capture(std::uint32_t caps) {
  return (caps & V4L2_CAP_VIDEO_CAPTURE) && (caps & V4L2_CAP_STREAMING);
}

// The USB serial number: sysfs's <node>/device is the USB interface, its parent the USB device.
std::string read_serial(const V4l2ScanOptions& scan, const std::filesystem::path& node) {
  std::error_code ec;
  const auto interface = std::filesystem::canonical(scan.sysfs_dir / node.filename() / "device", ec);
  if (ec) return "";
  std::ifstream in(interface.parent_path() / "serial");
  std::string serial;
  std::getline(in, serial);
  return serial;
}

// A control that exists and can be written (not disabled, not read-only).
std::optional<v4l2_queryctrl> writable_control(V4l2Syscalls& sys, int fd, std::uint32_t id) {
  v4l2_queryctrl query{};
  query.id = id;
  if (ioctl_errno(sys, fd, VIDIOC_QUERYCTRL, &query) != 0) return std::nullopt;
  if (query.flags & (V4L2_CTRL_FLAG_DISABLED | V4L2_CTRL_FLAG_READ_ONLY)) return std::nullopt;
  return query;
}

// The nearest value the control accepts: on its step grid, inside its range.
std::int64_t snap_to_control(std::int64_t value, std::int64_t minimum, std::int64_t maximum, std::int64_t step) {
  value = std::clamp(value, minimum, maximum);
  if (step > 1) {
    value = minimum + (value - minimum + step / 2) / step * step;
    if (value > maximum) value -= step;
  }
  return value;
}

struct OpenedNode {  // a node opened only to be described, closed on destruction
  V4l2Syscalls& sys;
  int fd;
  ~OpenedNode() { if (fd >= 0) sys.close(fd); }
};

// Identity only (card, driver, bus, caps, serial), or everything when `full`.
V4l2DeviceInfo describe_node(V4l2Syscalls& sys, const std::filesystem::path& node, const V4l2ScanOptions& scan,
                             bool full) {
  V4l2DeviceInfo info;
  info.path = node.string();
  info.serial = read_serial(scan, node);
  OpenedNode opened{sys, sys.open(info.path.c_str(), O_RDWR | O_NONBLOCK)};
  if (opened.fd < 0) {
    info.error = "cannot open: " + error_text(errno);
    return info;
  }
  v4l2_capability cap{};
  if (const int err = ioctl_errno(sys, opened.fd, VIDIOC_QUERYCAP, &cap)) {
    info.error = "VIDIOC_QUERYCAP failed: " + error_text(err) + " (not a V4L2 device?)";
    return info;
  }
  info.card = c_string(cap.card);
  info.driver = c_string(cap.driver);
  info.bus_info = c_string(cap.bus_info);
  info.capabilities = cap.capabilities;
  info.device_caps = node_caps(cap);
  info.can_capture = usable_for_capture(info.device_caps);
  if (!full) return info;

  if (info.device_caps & V4L2_CAP_VIDEO_CAPTURE) {
    for (__u32 i = 0;; ++i) {
      v4l2_fmtdesc desc{};
      desc.index = i;
      desc.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
      if (ioctl_errno(sys, opened.fd, VIDIOC_ENUM_FMT, &desc) != 0) break;
      V4l2FormatInfo format;
      format.fourcc = fourcc_to_string(desc.pixelformat);
      format.description = c_string(desc.description);
      format.compressed = desc.flags & V4L2_FMT_FLAG_COMPRESSED;
      format.emulated = desc.flags & V4L2_FMT_FLAG_EMULATED;
      format.supported = is_supported_pixel_format(desc.pixelformat);
      for (__u32 j = 0;; ++j) {
        v4l2_frmsizeenum size{};
        size.index = j;
        size.pixel_format = desc.pixelformat;
        if (ioctl_errno(sys, opened.fd, VIDIOC_ENUM_FRAMESIZES, &size) != 0) break;
        V4l2FrameSize entry;
        if (size.type == V4L2_FRMSIZE_TYPE_DISCRETE) {
          entry.width = int(size.discrete.width);
          entry.height = int(size.discrete.height);
        } else {
          const auto& s = size.stepwise;
          entry.width = int(s.max_width);
          entry.height = int(s.max_height);
          entry.range = std::to_string(s.min_width) + " x " + std::to_string(s.min_height) + " .. " +
                        std::to_string(s.max_width) + " x " + std::to_string(s.max_height) + " step " +
                        std::to_string(s.step_width) + " x " + std::to_string(s.step_height);
        }
        for (__u32 k = 0;; ++k) {
          v4l2_frmivalenum interval{};
          interval.index = k;
          interval.pixel_format = desc.pixelformat;
          interval.width = __u32(entry.width);
          interval.height = __u32(entry.height);
          if (ioctl_errno(sys, opened.fd, VIDIOC_ENUM_FRAMEINTERVALS, &interval) != 0) break;
          if (interval.type == V4L2_FRMIVAL_TYPE_DISCRETE) {
            entry.intervals_s.push_back(fraction_seconds(interval.discrete));
          } else {
            entry.intervals_s = {fraction_seconds(interval.stepwise.min), fraction_seconds(interval.stepwise.max)};
            entry.intervals_stepwise = true;
            break;
          }
        }
        format.sizes.push_back(std::move(entry));
        if (size.type != V4L2_FRMSIZE_TYPE_DISCRETE) break;
      }
      info.formats.push_back(std::move(format));
    }
  }

  v4l2_queryctrl query{};
  query.id = V4L2_CTRL_FLAG_NEXT_CTRL;
  while (ioctl_errno(sys, opened.fd, VIDIOC_QUERYCTRL, &query) == 0) {
    if (query.type != V4L2_CTRL_TYPE_CTRL_CLASS && !(query.flags & V4L2_CTRL_FLAG_DISABLED)) {
      V4l2ControlInfo control;
      control.id = query.id;
      control.name = c_string(query.name);
      control.type = query.type;
      control.minimum = query.minimum;
      control.maximum = query.maximum;
      control.step = query.step;
      control.default_value = query.default_value;
      control.flags = query.flags;
      v4l2_control value{};
      value.id = query.id;
      if (!(query.flags & V4L2_CTRL_FLAG_WRITE_ONLY) && ioctl_errno(sys, opened.fd, VIDIOC_G_CTRL, &value) == 0)
        control.value = value.value;
      info.controls.push_back(std::move(control));
    }
    query.id |= V4L2_CTRL_FLAG_NEXT_CTRL;
  }
  return info;
}

std::string describe_for_error(const V4l2DeviceInfo& info) {
  if (!info.error.empty()) return info.path + " (" + info.error + ")";
  std::string text = info.path + " '" + info.card + "' " + info.bus_info;
  if (!info.serial.empty()) text += " serial " + info.serial;
  if (!info.can_capture) text += " (not a capture node)";
  return text;
}

std::string resolve_device(V4l2Syscalls& sys, const V4l2CameraOptions& options) {
  if (options.match_card.empty() && options.match_bus_info.empty() && options.match_serial.empty())
    return options.device;
  auto contains = [](const std::string& text, const std::string& part) {
    return part.empty() || text.find(part) != std::string::npos;
  };
  std::string wanted;
  if (!options.match_card.empty()) wanted += " card '" + options.match_card + "'";
  if (!options.match_bus_info.empty()) wanted += " bus_info '" + options.match_bus_info + "'";
  if (!options.match_serial.empty()) wanted += " serial '" + options.match_serial + "'";

  std::vector<V4l2DeviceInfo> matches;
  std::string seen;
  for (const auto& node : find_v4l2_nodes(options.scan)) {
    V4l2DeviceInfo info = describe_node(sys, node, options.scan, false);
    seen += (seen.empty() ? "" : "; ") + describe_for_error(info);
    if (info.error.empty() && info.can_capture && contains(info.card, options.match_card) &&
        contains(info.bus_info, options.match_bus_info) && contains(info.serial, options.match_serial))
      matches.push_back(std::move(info));
  }
  if (matches.size() == 1) return matches.front().path;
  if (matches.empty())
    throw CameraError("camera matching" + wanted + ": no capture device matches in " + options.scan.dev_dir.string() +
                      (seen.empty() ? " (no video nodes)" : "; found: " + seen));
  std::string names;
  for (const auto& m : matches) names += (names.empty() ? "" : "; ") + describe_for_error(m);
  throw CameraError("camera matching" + wanted + ": " + std::to_string(matches.size()) +
                    " capture devices match (" + names + "); make the match more specific");
}

int open_device(V4l2Syscalls& sys, const std::string& path) {
  const int fd = sys.open(path.c_str(), O_RDWR | O_NONBLOCK);
  if (fd < 0) throw CameraError("camera " + path + ": cannot open: " + error_text(errno));
  return fd;
}

}  // namespace

// --- listing -------------------------------------------------------------------------------------

std::vector<std::filesystem::path> find_v4l2_nodes(const V4l2ScanOptions& scan) {
  std::vector<std::pair<long, std::filesystem::path>> nodes;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(scan.dev_dir, ec)) {
    const std::string name = entry.path().filename().string();
    if (name.size() <= 5 || name.compare(0, 5, "video") != 0) continue;
    const std::string digits = name.substr(5);
    if (!std::all_of(digits.begin(), digits.end(), [](char c) { return c >= '0' && c <= '9'; })) continue;
    nodes.emplace_back(std::stol(digits), entry.path());
  }
  std::sort(nodes.begin(), nodes.end());
  std::vector<std::filesystem::path> paths;
  for (auto& node : nodes) paths.push_back(std::move(node.second));
  return paths;
}

std::vector<V4l2DeviceInfo> list_v4l2_devices(V4l2Syscalls& sys, const V4l2ScanOptions& scan) {
  std::vector<V4l2DeviceInfo> devices;
  for (const auto& node : find_v4l2_nodes(scan)) devices.push_back(describe_node(sys, node, scan, true));
  return devices;
}

// --- the camera ----------------------------------------------------------------------------------

struct V4l2Camera::Dequeued {
  std::uint32_t index = 0, sequence = 0, flags = 0, bytesused = 0;
  std::int64_t timestamp_ns = 0;
};

V4l2Camera::V4l2Camera(const V4l2CameraOptions& options, V4l2Syscalls& sys)
    : sys_(sys), path_(resolve_device(sys, options)), fd_(sys, open_device(sys, path_)) {
  if (options.buffer_count < 2) fail("buffer_count must be at least 2, got " + std::to_string(options.buffer_count));
  if (options.skip_frames < 0) fail("skip_frames must be >= 0, got " + std::to_string(options.skip_frames));
  if (!(options.timeout_s > 0)) fail("timeout_s must be > 0");
  if (options.control_latency_frames < 0 || options.control_latency_frames > 100)
    fail("control_latency_frames must be in 0..100, got " + std::to_string(options.control_latency_frames));
  skip_frames_ = options.skip_frames;
  control_latency_frames_ = options.control_latency_frames;
  timeout_s_ = options.timeout_s;
  conversion_.transfer = options.transfer;
  check_capabilities(options.scan);
  if (!options.id.empty()) id_ = options.id;
  configure_format(options);
  configure_frame_interval(options.frame_interval_s);
  configure_controls(options);
  start_streaming(options.buffer_count);
}

V4l2Camera::~V4l2Camera() {
  if (streaming_) {
    int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    sys_.ioctl(fd_.get(), VIDIOC_STREAMOFF, &type);  // errors ignored: the device may be gone
  }
  buffers_.clear();  // munmap before the close (fd_ is destroyed after this body)
}

void V4l2Camera::fail(const std::string& what) const {
  const std::string who = id_.empty() || id_ == path_ ? path_ : id_ + " (" + path_ + ")";
  throw CameraError("camera " + who + ": " + what);
}

void V4l2Camera::fail_errno(const std::string& what, int err) const {
  if (err == ENODEV || err == EIO) fail("device lost (" + what + ": " + error_text(err) + ")");
  fail(what + ": " + error_text(err));
}

int V4l2Camera::xioctl(unsigned long request, void* arg) { return ioctl_errno(sys_, fd_.get(), request, arg); }

void V4l2Camera::check_capabilities(const V4l2ScanOptions& scan) {
  v4l2_capability cap{};
  if (const int err = xioctl(VIDIOC_QUERYCAP, &cap)) fail_errno("VIDIOC_QUERYCAP (not a V4L2 device?)", err);
  card_ = c_string(cap.card);
  bus_info_ = c_string(cap.bus_info);
  const std::string serial = read_serial(scan, path_);
  id_ = !serial.empty() ? serial : !bus_info_.empty() ? bus_info_ : path_;
  const std::uint32_t caps = node_caps(cap);
  std::ostringstream hex;
  hex << std::hex << "0x" << caps;
  if (!(caps & V4L2_CAP_VIDEO_CAPTURE)) {
    if (caps & V4L2_CAP_VIDEO_CAPTURE_MPLANE)
      fail("'" + card_ + "' is a multi-planar capture device (V4L2_CAP_VIDEO_CAPTURE_MPLANE), which is not supported");
    fail("'" + card_ + "' is not a video capture device (device caps " + hex.str() +
         "); UVC cameras also create metadata nodes: use the node `btfkit devices` marks as capture");
  }
  if (!(caps & V4L2_CAP_STREAMING))
    fail("'" + card_ + "' does not support streaming I/O (device caps " + hex.str() + "), which is required");
}

void V4l2Camera::configure_format(const V4l2CameraOptions& options) {
  std::vector<std::uint32_t> offered;
  for (__u32 i = 0;; ++i) {
    v4l2_fmtdesc desc{};
    desc.index = i;
    desc.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    if (xioctl(VIDIOC_ENUM_FMT, &desc) != 0) break;
    offered.push_back(desc.pixelformat);
  }
  std::string offered_names;
  for (auto f : offered) offered_names += (offered_names.empty() ? "" : ", ") + fourcc_to_string(f);

  v4l2_format format{};
  format.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (const int err = xioctl(VIDIOC_G_FMT, &format)) fail_errno("VIDIOC_G_FMT", err);
  if (!options.pixel_format.empty()) {
    std::uint32_t wanted = 0;
    try {
      wanted = fourcc_from_string(options.pixel_format);
    } catch (const Error& e) {
      fail(e.what());
    }
    if (std::find(offered.begin(), offered.end(), wanted) == offered.end())
      fail("does not offer pixel format '" + fourcc_to_string(wanted) + "' (offers: " + offered_names + ")");
    format.fmt.pix.pixelformat = wanted;
  }
  if (options.width > 0) format.fmt.pix.width = __u32(options.width);
  if (options.height > 0) format.fmt.pix.height = __u32(options.height);
  format.fmt.pix.field = V4L2_FIELD_NONE;
  format.fmt.pix.bytesperline = 0;  // the driver's choice
  format.fmt.pix.sizeimage = 0;
  const v4l2_pix_format requested = format.fmt.pix;
  if (const int err = xioctl(VIDIOC_S_FMT, &format))
    fail_errno(err == EBUSY ? "VIDIOC_S_FMT (is another program streaming from it?)" : "VIDIOC_S_FMT", err);

  const v4l2_pix_format& granted = format.fmt.pix;
  if (granted.pixelformat != requested.pixelformat || granted.width != requested.width ||
      granted.height != requested.height)
    fail("asked for " + fourcc_to_string(requested.pixelformat) + " " + std::to_string(requested.width) + " x " +
         std::to_string(requested.height) + ", the driver granted " + fourcc_to_string(granted.pixelformat) + " " +
         std::to_string(granted.width) + " x " + std::to_string(granted.height) +
         " (`btfkit devices` lists the sizes it offers)");
  if (granted.field != V4L2_FIELD_NONE && granted.field != V4L2_FIELD_ANY)
    fail("delivers interlaced frames (field " + std::to_string(granted.field) + "), which are not supported");
  if (!is_supported_pixel_format(granted.pixelformat)) {
    std::string convertible;
    for (auto f : offered)
      if (is_supported_pixel_format(f)) convertible += (convertible.empty() ? "" : ", ") + fourcc_to_string(f);
    fail("pixel format '" + fourcc_to_string(granted.pixelformat) + "' cannot be converted; choose one of: " +
         (convertible.empty() ? "(none offered)" : convertible));
  }
  layout_ = PixelLayout{granted.pixelformat, int(granted.width), int(granted.height), granted.bytesperline};
}

void V4l2Camera::configure_frame_interval(double interval_s) {
  v4l2_streamparm parm{};
  parm.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  const bool settable = xioctl(VIDIOC_G_PARM, &parm) == 0 && (parm.parm.capture.capability & V4L2_CAP_TIMEPERFRAME);
  if (!settable) {
    // Without V4L2_CAP_TIMEPERFRAME the interval can be neither set nor read: take the option as
    // the interval the device runs at (the freshness rule needs one).
    if (interval_s > 0) {
      frame_period_ns_ = std::llround(interval_s * 1e9);
      return;
    }
    fail("does not report its frame interval (no V4L2_CAP_TIMEPERFRAME); set frame_interval_s to the interval it runs at");
  }
  if (interval_s > 0) {
    parm = v4l2_streamparm{};
    parm.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    parm.parm.capture.timeperframe = to_fraction(interval_s);
    if (const int err = xioctl(VIDIOC_S_PARM, &parm)) fail_errno("VIDIOC_S_PARM", err);
    const double granted = fraction_seconds(parm.parm.capture.timeperframe);
    if (std::abs(granted - interval_s) > 0.01 * interval_s)
      fail("asked for frame interval " + format_seconds(interval_s) + ", the driver granted " +
           format_seconds(granted) + " (`btfkit devices` lists the intervals it offers)");
  }
  const double current = fraction_seconds(parm.parm.capture.timeperframe);
  if (!(current > 0)) fail("reports no frame interval (timeperframe 0)");
  frame_period_ns_ = std::llround(current * 1e9);
}

void V4l2Camera::configure_controls(const V4l2CameraOptions& options) {
  auto write = [&](std::uint32_t id, std::int32_t value, const char* name) {
    v4l2_control control{id, value};
    if (const int err = xioctl(VIDIOC_S_CTRL, &control)) fail_errno(std::string("VIDIOC_S_CTRL ") + name, err);
  };
  // Automatic exposure off first: while it is on, the absolute exposure is inactive (EACCES on UVC).
  if (writable_control(sys_, fd_.get(), V4L2_CID_EXPOSURE_AUTO))
    write(V4L2_CID_EXPOSURE_AUTO, V4L2_EXPOSURE_MANUAL, "V4L2_CID_EXPOSURE_AUTO = V4L2_EXPOSURE_MANUAL");
  // UVC: with auto priority on the camera may stretch the frame interval: the freshness rule needs it fixed.
  if (writable_control(sys_, fd_.get(), V4L2_CID_EXPOSURE_AUTO_PRIORITY))
    write(V4L2_CID_EXPOSURE_AUTO_PRIORITY, 0, "V4L2_CID_EXPOSURE_AUTO_PRIORITY = 0");
  // Radiometry needs fixed gain and colour balance.
  if (writable_control(sys_, fd_.get(), V4L2_CID_AUTOGAIN)) write(V4L2_CID_AUTOGAIN, 0, "V4L2_CID_AUTOGAIN = 0");
  if (writable_control(sys_, fd_.get(), V4L2_CID_AUTO_WHITE_BALANCE))
    write(V4L2_CID_AUTO_WHITE_BALANCE, 0, "V4L2_CID_AUTO_WHITE_BALANCE = 0");

  auto read = [&](std::uint32_t id, std::int64_t fallback) -> std::int64_t {
    v4l2_control control{id, 0};
    return xioctl(VIDIOC_G_CTRL, &control) == 0 ? control.value : fallback;
  };
  if (auto exposure = writable_control(sys_, fd_.get(), V4L2_CID_EXPOSURE_ABSOLUTE)) {
    exposure_control_ = V4L2_CID_EXPOSURE_ABSOLUTE;
    exposure_min_ = exposure->minimum;
    exposure_max_ = exposure->maximum;
    exposure_step_ = std::max(1, exposure->step);
    exposure_us_ = 100.0 * double(read(exposure_control_, exposure->default_value));
    exposure_bound_us_ = exposure_us_;
  }
  auto gain = writable_control(sys_, fd_.get(), V4L2_CID_ANALOGUE_GAIN);
  if (gain) gain_control_ = V4L2_CID_ANALOGUE_GAIN;
  else if ((gain = writable_control(sys_, fd_.get(), V4L2_CID_GAIN))) gain_control_ = V4L2_CID_GAIN;
  if (gain) {
    gain_min_ = gain->minimum;
    gain_max_ = gain->maximum;
    gain_step_ = std::max(1, gain->step);
    gain_unity_ = options.gain_control_at_unity > 0 ? options.gain_control_at_unity : double(gain->default_value);
    gain_ = gain_unity_ > 0 ? double(read(gain_control_, gain->default_value)) / gain_unity_ : 1.0;
  }
  if (options.exposure_us) set_exposure_us(*options.exposure_us);
  if (options.gain) set_gain(*options.gain);
}

void V4l2Camera::start_streaming(unsigned buffer_count) {
  v4l2_requestbuffers request{};
  request.count = buffer_count;
  request.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  request.memory = V4L2_MEMORY_MMAP;
  if (const int err = xioctl(VIDIOC_REQBUFS, &request))
    fail_errno(err == EBUSY ? "VIDIOC_REQBUFS (is another program streaming from it?)" : "VIDIOC_REQBUFS", err);
  if (request.count < 2)
    fail("the driver granted " + std::to_string(request.count) + " buffer(s); at least 2 are needed");
  for (__u32 i = 0; i < request.count; ++i) {
    v4l2_buffer buffer{};
    buffer.index = i;
    buffer.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    buffer.memory = V4L2_MEMORY_MMAP;
    if (const int err = xioctl(VIDIOC_QUERYBUF, &buffer)) fail_errno("VIDIOC_QUERYBUF", err);
    if ((buffer.flags & V4L2_BUF_FLAG_TIMESTAMP_MASK) != V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC)
      fail("buffer timestamps are not CLOCK_MONOTONIC (flags 0x" + [&] {
        std::ostringstream hex;
        hex << std::hex << buffer.flags;
        return hex.str();
      }() + "): fresh frames cannot be told from stale ones");
    void* data = sys_.mmap(nullptr, buffer.length, PROT_READ | PROT_WRITE, MAP_SHARED, fd_.get(), off_t(buffer.m.offset));
    if (data == MAP_FAILED) fail_errno("mmap of buffer " + std::to_string(i), errno);
    buffers_.emplace_back(sys_, data, buffer.length);
  }
  for (__u32 i = 0; i < request.count; ++i) requeue(i);
  int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  if (const int err = xioctl(VIDIOC_STREAMON, &type)) fail_errno("VIDIOC_STREAMON", err);
  streaming_ = true;
}

void V4l2Camera::set_exposure_us(double exposure_us) {
  if (!exposure_control_) fail("has no manual exposure control (V4L2_CID_EXPOSURE_ABSOLUTE)");
  if (!(exposure_us > 0)) fail("exposure must be > 0 us, got " + std::to_string(exposure_us));
  const double period_us = double(frame_period_ns_) * 1e-3;
  if (exposure_us > period_us * (1 + 1e-9))
    fail("exposure " + std::to_string(exposure_us) + " us is longer than the frame interval " +
         std::to_string(period_us) + " us; set frame_interval_s to at least " + format_seconds(exposure_us * 1e-6));
  // V4L2_CID_EXPOSURE_ABSOLUTE counts 100 us units.
  const std::int64_t units = snap_to_control(std::llround(exposure_us / 100.0), exposure_min_, exposure_max_, exposure_step_);
  v4l2_control control{exposure_control_, std::int32_t(units)};
  if (const int err = xioctl(VIDIOC_S_CTRL, &control))
    fail_errno(err == EACCES ? "VIDIOC_S_CTRL V4L2_CID_EXPOSURE_ABSOLUTE (inactive: auto exposure still on?)"
                             : "VIDIOC_S_CTRL V4L2_CID_EXPOSURE_ABSOLUTE", err);
  const double before_us = exposure_us_;
  v4l2_control readback{exposure_control_, 0};
  exposure_us_ = 100.0 * double(xioctl(VIDIOC_G_CTRL, &readback) == 0 ? readback.value : units);
  note_control_change(before_us);
}

void V4l2Camera::note_control_change(double before_us) {
  control_changed_at_ns_ = sys_.monotonic_ns();  // after VIDIOC_S_CTRL returned: never too early
  exposure_bound_us_ = std::max(before_us, exposure_us_);
}

void V4l2Camera::set_gain(double gain) {
  if (!(gain > 0)) fail("gain must be > 0, got " + std::to_string(gain));
  const bool unity = std::abs(gain - 1) < 1e-9;
  if (!gain_control_) {
    if (unity) return;
    fail("has no gain control (V4L2_CID_ANALOGUE_GAIN or V4L2_CID_GAIN)");
  }
  if (!(gain_unity_ > 0)) {
    if (unity) return;
    fail("the gain control's default is " + std::to_string(gain_unity_) +
         ", which cannot mean 1x: set gain_control_at_unity (the control value for 1x)");
  }
  const std::int64_t value = snap_to_control(std::llround(gain * gain_unity_), gain_min_, gain_max_, gain_step_);
  v4l2_control control{gain_control_, std::int32_t(value)};
  if (const int err = xioctl(VIDIOC_S_CTRL, &control)) fail_errno("VIDIOC_S_CTRL gain", err);
  v4l2_control readback{gain_control_, 0};
  gain_ = double(xioctl(VIDIOC_G_CTRL, &readback) == 0 ? readback.value : value) / gain_unity_;
  note_control_change(exposure_us_);
}

std::optional<V4l2Camera::Dequeued> V4l2Camera::dequeue() {
  v4l2_buffer buffer{};
  buffer.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  buffer.memory = V4L2_MEMORY_MMAP;
  const int err = xioctl(VIDIOC_DQBUF, &buffer);
  if (err == EAGAIN) return std::nullopt;
  if (err) fail_errno("VIDIOC_DQBUF", err);
  if (buffer.index >= buffers_.size()) fail("VIDIOC_DQBUF returned buffer " + std::to_string(buffer.index) + " of " +
                                            std::to_string(buffers_.size()));
  return Dequeued{buffer.index, buffer.sequence, buffer.flags, buffer.bytesused,
                  std::int64_t(buffer.timestamp.tv_sec) * 1'000'000'000 + std::int64_t(buffer.timestamp.tv_usec) * 1000};
}

void V4l2Camera::requeue(std::uint32_t index) {
  v4l2_buffer buffer{};
  buffer.index = index;
  buffer.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  buffer.memory = V4L2_MEMORY_MMAP;
  if (const int err = xioctl(VIDIOC_QBUF, &buffer)) fail_errno("VIDIOC_QBUF", err);
}

bool V4l2Camera::wait_readable(int timeout_ms) {
  for (;;) {
    pollfd p{fd_.get(), POLLIN, 0};
    const int ready = sys_.poll(&p, 1, timeout_ms);
    if (ready < 0) {
      if (errno == EINTR) continue;
      fail_errno("poll", errno);
    }
    if (ready == 0) return false;
    if (p.revents & (POLLERR | POLLHUP | POLLNVAL)) fail("device lost (poll reported an error or hang-up)");
    return (p.revents & POLLIN) != 0;
  }
}

Frame V4l2Camera::make_frame(const Dequeued& buffer) const {
  const MappedBuffer& mapped = buffers_[buffer.index];
  const size_t used = buffer.bytesused > 0 ? std::min<size_t>(buffer.bytesused, mapped.length()) : mapped.length();
  Frame frame;
  frame.image = convert_frame(std::span<const std::uint8_t>(mapped.data(), used), layout_, conversion_);
  frame.t_monotonic_ns = exposure_start_ns(buffer);
  frame.sequence = buffer.sequence;
  frame.exposure_us = exposure_us_;
  frame.gain = gain_;
  frame.image.meta.exposure_s = exposure_us_ * 1e-6;
  frame.image.meta.gain = gain_;
  return frame;
}

std::int64_t V4l2Camera::exposure_start_ns(const Dequeued& buffer) const {
  if ((buffer.flags & V4L2_BUF_FLAG_TSTAMP_SRC_MASK) == V4L2_BUF_FLAG_TSTAMP_SRC_SOE) return buffer.timestamp_ns;
  // V4L2_BUF_FLAG_TSTAMP_SRC_EOF (or a source the kernel does not name): stamped when the last
  // row was read. A rolling shutter began exposing the first row one exposure and one readout
  // earlier, and a readout never takes longer than the frame interval. Without an exposure
  // control the exposure is bounded by the interval too.
  const std::int64_t exposure_ns =
      exposure_control_ ? std::llround(std::max(exposure_us_, exposure_bound_us_) * 1e3) : frame_period_ns_;
  return buffer.timestamp_ns - exposure_ns - frame_period_ns_;
}

Frame V4l2Camera::fresh_frame(std::int64_t changed_at_ns) {
  if (!streaming_) fail("not streaming");
  // A frame is fresh when its exposure (the first row's, estimated from the timestamp as above)
  // began at least one frame period after the change, and at least control_latency_frames periods
  // after the last exposure or gain write, so that it was taken with the exposure and gain it is
  // recorded with. The period of margin covers a change that shows one frame late.
  std::int64_t cutoff = changed_at_ns + frame_period_ns_;
  if (control_changed_at_ns_ != INT64_MIN)
    cutoff = std::max(cutoff, control_changed_at_ns_ + control_latency_frames_ * frame_period_ns_);
  std::optional<std::uint32_t> first_fresh;
  int bad_in_a_row = 0;
  std::string last_bad;
  auto note_bad = [&](const Dequeued& b, const std::string& why) {
    last_bad = "frame " + std::to_string(b.sequence) + ": " + why;
    if (++bad_in_a_row >= kMaxConsecutiveBadFrames)
      fail(std::to_string(bad_in_a_row) + " bad frames in a row (last: " + last_bad + ")");
  };
  // The frame to return, converted, or nullopt to keep looking. The buffer is requeued either way.
  auto take = [&](const Dequeued& b) -> std::optional<Frame> {
    std::optional<Frame> result;
    std::string bad;
    if (b.flags & V4L2_BUF_FLAG_ERROR) {
      bad = "the driver flagged it corrupt (V4L2_BUF_FLAG_ERROR)";
    } else if (exposure_start_ns(b) >= cutoff) {
      if (!first_fresh) first_fresh = b.sequence;
      if (std::uint32_t(b.sequence - *first_fresh) >= std::uint32_t(skip_frames_)) {
        try {
          result = make_frame(b);
          bad_in_a_row = 0;
        } catch (const Error& e) {
          bad = e.what();
        }
      }
    }
    requeue(b.index);  // before note_bad may throw: the driver must get every buffer back
    if (!bad.empty()) note_bad(b, bad);
    return result;
  };

  // 1. Drain what the driver already holds, without waiting; gaps here are frames dropped while
  // nobody was dequeuing, which is expected.
  while (auto buffer = dequeue())
    if (auto frame = take(*buffer)) return std::move(*frame);

  // 2. Wait for new frames; from here every frame counts, so a sequence gap is an error.
  const double timeout_ms = std::min(timeout_s_ * 1000.0 + 2e-6 * double(frame_period_ns_), double(INT_MAX));
  std::optional<std::uint32_t> previous;
  int spurious = 0;
  for (;;) {
    if (!wait_readable(int(timeout_ms)))
      fail("no frame within " + format_seconds(timeout_ms * 1e-3) + " (poll timeout): the device stopped delivering");
    auto buffer = dequeue();
    if (!buffer) {
      if (++spurious >= kMaxSpuriousWakeups) fail("poll reports a frame but VIDIOC_DQBUF keeps returning EAGAIN");
      continue;
    }
    spurious = 0;
    if (previous && buffer->sequence != *previous + 1) {
      const std::uint32_t first_missing = *previous + 1, last_missing = buffer->sequence - 1;
      requeue(buffer->index);
      fail("dropped frames: sequence " +
           (first_missing == last_missing ? std::to_string(first_missing)
                                          : std::to_string(first_missing) + " to " + std::to_string(last_missing)) +
           " missing (got " + std::to_string(*previous) + " then " + std::to_string(buffer->sequence) +
           "); the host did not keep up or buffer_count is too small");
    }
    previous = buffer->sequence;
    if (auto frame = take(*buffer)) return std::move(*frame);
  }
}

}  // namespace btfkit::acquisition
