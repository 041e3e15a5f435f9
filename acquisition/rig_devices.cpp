#include "acquisition/rig_devices.hpp"

#include "core/error.hpp"

namespace btfkit::acquisition {

RealRig::RealRig(const RigFile& rig, bool dome_only) {
  try {
    dome_ = std::make_unique<GpioDome>(system_gpio(), rig.dome->gpio.get<GpioDomeOptions>());
    if (dome_only) return;  // the lines are off: what `btfkit dome` needs first
    if (dome_->size() != int(rig.dome->leds_mm.size()))
      throw Error("dome: " + std::to_string(dome_->size()) + " GPIO LEDs (or groups) but " +
                  std::to_string(rig.dome->leds_mm.size()) + " LED positions");
    if (rig.turntable)
      turntable_ = std::make_unique<GpioTurntable>(system_gpio(), rig.turntable->gpio.get<GpioTurntableOptions>());
    for (const auto& c : rig.cameras) {
      auto options = c.v4l2.get<V4l2CameraOptions>();
      if (options.id.empty()) options.id = c.id;
      cameras_.push_back(std::make_unique<V4l2Camera>(options));
      if (cameras_.back()->width() != c.model.width || cameras_.back()->height() != c.model.height)
        throw Error("camera " + c.id + ": streams " + std::to_string(cameras_.back()->width()) + "x" +
                    std::to_string(cameras_.back()->height()) + " but its model is " + std::to_string(c.model.width) + "x" +
                    std::to_string(c.model.height));
    }
  } catch (const FileError&) {
    throw;
  } catch (const std::exception& e) {
    throw FileError(rig.path, e.what());
  }
}

CaptureDevices RealRig::devices() {
  CaptureDevices d;
  for (auto& c : cameras_) d.cameras.push_back(c.get());
  d.dome = dome_.get();
  d.turntable = turntable_.get();
  if (turntable_) turntable_->home();
  return d;
}

}  // namespace btfkit::acquisition
