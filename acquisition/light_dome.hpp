#pragma once
// The LED dome as the capture session sees it: one LED (or named group) at a time, and all off.
// Implementations: the libgpiod dome (acquisition/gpio_dome.hpp) and the simulated one.
// Where the LEDs are is the rig file's business (acquisition/rig_file.hpp), not the driver's.
#include <string>

namespace btfkit::acquisition {

class LightDome {
 public:
  virtual ~LightDome() = default;
  virtual int size() const = 0;                    // LEDs, indexed 0 .. size()-1
  virtual std::string label(int led) const = 0;    // for records and `btfkit dome test`
  // Switches `led` on and every other line off, then waits the settle time. Throws Error for an
  // unknown LED or a failed line.
  virtual void switch_on(int led) = 0;
  // Every line off. Never throws: it runs on error and signal paths.
  virtual void all_off() noexcept = 0;
  virtual int lit() const = 0;                     // -1: all off
};

}  // namespace btfkit::acquisition
