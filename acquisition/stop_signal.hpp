#pragma once
// Signals and the LEDs: LEDs left on overheat a dome, so every way out of a capture switches them
// off (docs/architecture.md, known traps).
//
// - Normal return and exceptions: the dome's destructor (and the capture's error path) call
//   all_off().
// - SIGINT, SIGTERM, SIGHUP while a StopSignalGuard lives: the handler switches every registered
//   SignalOffTarget off at once, from the handler, then sets the stop request that the capture
//   loop polls (stop_requested()) so it ends cleanly between frames. A second such signal switches
//   everything off again and exits at once with _exit(128 + signal).
// - SIGABRT (std::terminate, assert), SIGSEGV, SIGBUS, SIGFPE, SIGILL while a guard lives: the
//   handler switches everything off, puts back the previous disposition and re-raises, so the
//   process dies (or the previous handler runs) as it would have.
// - SIGKILL (and a power cut, or the OOM killer) cannot be caught: the kernel releases the lines
//   and most GPIO drivers keep the last level, so an LED can stay on. Hence every GpioDome
//   switches all its lines off when it starts, before anything else, and `btfkit dome off` does
//   just that by hand.
//
// What the handler relies on: it reads a fixed array of atomic pointers (lock-free, checked at
// compile time), calls SignalOffTarget::signal_off() on each, and uses only _exit, sigaction and
// raise besides. GpioDome::signal_off calls GpioOutput::set_from_signal on each line; for the
// libgpiod backend that is gpiod_line_set_value, which in libgpiod 1.6.3 is two checks of the
// line's state, a memset of a stack buffer and one ioctl(GPIOHANDLE_SET_LINE_VALUES_IOCTL) on the
// line-handle fd: no allocation, no locks. (ioctl is not on POSIX's list of async-signal-safe
// functions; on Linux it is a plain system call.) The handler saves and restores errno.
#include <atomic>
#include <csignal>

namespace btfkit::acquisition {

// Something with lines to switch off from a signal handler.
class SignalOffTarget {
 public:
  virtual ~SignalOffTarget() = default;
  // Every line off, async-signal-safely: no allocation, no locks, no exceptions.
  virtual void signal_off() noexcept = 0;
};

// Registers a target for the handler for as long as it lives (GpioDome holds one). Up to 64
// targets at once; more throws Error. Unregistering waits for a handler that is running on
// another thread to finish, so the target may be destroyed right after.
class SignalOffRegistration {
 public:
  explicit SignalOffRegistration(SignalOffTarget& target);
  ~SignalOffRegistration();
  SignalOffRegistration(const SignalOffRegistration&) = delete;
  SignalOffRegistration& operator=(const SignalOffRegistration&) = delete;

 private:
  int slot_;
};

// Installs the handlers described above for its lifetime and restores the previous ones after.
// Guards nest (only the outermost installs and restores); create and destroy them on one thread.
// Construction forgets any earlier stop request.
class StopSignalGuard {
 public:
  StopSignalGuard();
  ~StopSignalGuard();
  StopSignalGuard(const StopSignalGuard&) = delete;
  StopSignalGuard& operator=(const StopSignalGuard&) = delete;
};

// True once SIGINT/SIGTERM/SIGHUP arrived while a guard lives; false when no guard lives (the
// outermost guard's destruction forgets the request, so poll it inside the guard's scope).
bool stop_requested() noexcept;
// The signal that asked to stop (SIGINT, ...), 0 if none.
int stop_signal_number() noexcept;

// Every registered target off, now (what the handler does first). For tests and `dome off`.
void switch_registered_off() noexcept;

}  // namespace btfkit::acquisition
