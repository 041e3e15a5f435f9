#pragma once
// The turntable as the capture session sees it: an absolute angle about the rig's z axis.
// Implementations: the step/dir stepper on GPIO lines (acquisition/gpio_turntable.hpp) and the
// simulated one.
namespace btfkit::acquisition {

class Turntable {
 public:
  virtual ~Turntable() = default;
  // Finds the zero position (homing switch); before the first rotate_to.
  virtual void home() = 0;
  // Turns to `deg` (any value; taken modulo 360, by the shorter way) and returns when still.
  virtual void rotate_to(double deg) = 0;
  virtual double angle_deg() const = 0;
};

}  // namespace btfkit::acquisition
