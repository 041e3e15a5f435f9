#pragma once
// The devices of a real rig file, opened: V4L2 cameras, the GPIO dome, the stepper turntable.
// What `btfkit capture` and `btfkit dome` open, and what any program driving a real rig through
// this library starts from. The dome switches every line off as it opens.
#include <memory>
#include <vector>

#include "acquisition/capture_session.hpp"
#include "acquisition/gpio_dome.hpp"
#include "acquisition/gpio_turntable.hpp"
#include "acquisition/rig_file.hpp"
#include "acquisition/v4l2_camera.hpp"

namespace btfkit::acquisition {

class RealRig {
 public:
  // `dome_only`: open the dome alone, for `btfkit dome` (a missing camera or turntable line must
  // not keep the LEDs from going off).
  explicit RealRig(const RigFile& rig, bool dome_only = false);
  CaptureDevices devices();
  GpioDome& dome() { return *dome_; }

 private:
  std::unique_ptr<GpioDome> dome_;  // first: lights off before a camera is touched
  std::unique_ptr<GpioTurntable> turntable_;
  std::vector<std::unique_ptr<V4l2Camera>> cameras_;
};

}  // namespace btfkit::acquisition
