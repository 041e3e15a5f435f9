#pragma once
// The thinnest seam between the V4L2 camera and the kernel: the six calls a V4L2 capture uses,
// and the clock its buffer timestamps are on.
// The camera talks only to a V4l2Syscalls, so tests substitute an in-process fake device
// (tests/acquisition/fake_v4l2_device.hpp) at exactly the boundary the kernel documents.
//
// Every function has the contract of the system call it is named after: -1 (MAP_FAILED for
// mmap) with errno set on failure. monotonic_ns() is clock_gettime(CLOCK_MONOTONIC) in ns: the
// camera reads it when it writes a control, to know which frames were exposed after the write.
#include <poll.h>
#include <sys/types.h>

#include <cstddef>
#include <cstdint>

namespace btfkit::acquisition {

class V4l2Syscalls {
 public:
  virtual ~V4l2Syscalls() = default;
  virtual int open(const char* path, int flags) = 0;
  virtual int close(int fd) = 0;
  virtual int ioctl(int fd, unsigned long request, void* arg) = 0;
  virtual void* mmap(void* addr, std::size_t length, int prot, int flags, int fd, off_t offset) = 0;
  virtual int munmap(void* addr, std::size_t length) = 0;
  virtual int poll(pollfd* fds, nfds_t nfds, int timeout_ms) = 0;
  virtual std::int64_t monotonic_ns() = 0;
};

// The kernel itself: plain open/close/ioctl/mmap/munmap/poll, not libv4l2. libv4l2's
// v4l2_open/v4l2_ioctl would emulate formats the device does not have (RGB24 converted in
// software from MJPEG or Bayer, with its own unknown transfer curve and extra latency) and hide
// what the driver really granted; btfkit converts pixels itself (pixel_formats.hpp) so that the
// transfer curve of every format is known. One process-wide instance.
V4l2Syscalls& real_v4l2_syscalls();

}  // namespace btfkit::acquisition
