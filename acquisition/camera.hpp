#pragma once
// The camera as the capture session sees it: manual exposure and gain, and one fresh frame at a
// time. Implementations: the V4L2 camera (acquisition/v4l2_camera.hpp) and the simulated one
// (sim/sim_rig.hpp).
//
// "Fresh" is the whole point (docs/architecture.md, known traps): after the light, the exposure or the
// turntable changes, a camera still holds frames exposed before the change. fresh_frame drains
// what is queued, discards frames whose exposure began before the change (buffer timestamps
// against the change time plus one frame period), then discards `skip_frames` more.
#include <cstdint>
#include <stdexcept>
#include <string>

#include "core/error.hpp"
#include "core/image.hpp"

namespace btfkit::acquisition {

// A camera failure: timeout, dropped frames (a sequence gap), a device that went away. The
// message names the device.
class CameraError : public Error {
 public:
  using Error::Error;
};

struct Frame {
  Image image;                   // linear float, channels as the camera delivers (1 or 3)
  // Start of exposure, CLOCK_MONOTONIC: the buffer timestamp, or for one stamped at the end of
  // the frame a conservative (never later) estimate (docs/camera-v4l2.md, "Fresh frames").
  std::int64_t t_monotonic_ns = 0;
  std::uint32_t sequence = 0;    // the driver's frame counter
  double exposure_us = 0;        // the exposure the frame was taken with
  double gain = 1;
};

class Camera {
 public:
  virtual ~Camera() = default;
  virtual std::string id() const = 0;           // stable name for records ("cam0", a serial)
  virtual int width() const = 0;
  virtual int height() const = 0;
  // Manual exposure (auto exposure off) in microseconds; implementations round to what the
  // device supports and report that in the next Frame.
  virtual void set_exposure_us(double exposure_us) = 0;
  virtual void set_gain(double gain) = 0;
  // The first frame exposed wholly after `changed_at_ns` (CLOCK_MONOTONIC: when the scene or the
  // settings last changed). Throws CameraError.
  virtual Frame fresh_frame(std::int64_t changed_at_ns) = 0;
};

// CLOCK_MONOTONIC in nanoseconds: the clock V4L2 buffer timestamps use.
std::int64_t monotonic_ns();

}  // namespace btfkit::acquisition
