#include "model/float_scratch_file.hpp"

#include <fcntl.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>

#include "core/error.hpp"
#include "core/parallel.hpp"

namespace btfkit::model {
namespace fs = std::filesystem;

namespace {
std::string gib(double bytes) {
  char text[32];
  std::snprintf(text, sizeof text, "%.2f GiB", bytes / 1073741824.0);
  return text;
}
std::atomic<int> files_made{0};  // several scratch files of one process have distinct names
constexpr Index kPieceFloats = Index(4) << 20;  // reads of 16 MiB and more are split
}  // namespace

FloatScratchFile::FloatScratchFile(const fs::path& dir, Index floats, const std::string& what)
    : dir_(dir), what_(what), floats_(floats) {
  if (floats < 0) throw Error(what + ": a negative size");
  const double bytes = double(floats) * sizeof(float);
  struct statvfs fsinfo {};
  if (::statvfs(dir.c_str(), &fsinfo) == 0 && double(fsinfo.f_bavail) * double(fsinfo.f_frsize) < bytes)
    throw FileError(dir, "has " + gib(double(fsinfo.f_bavail) * double(fsinfo.f_frsize)) + " free, but " + what +
                             " needs " + gib(bytes) + " (--scratch DIR puts it elsewhere)");
  const fs::path file =
      dir / (".btfkit-scratch-" + std::to_string(::getpid()) + "-" + std::to_string(files_made++) + ".tmp");
  fd_ = ::open(file.c_str(), O_RDWR | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
  if (fd_ < 0) throw FileError(file, "cannot create " + what + ": " + std::string(std::strerror(errno)));
  ::unlink(file.c_str());  // the space is the descriptor's from now on, freed when it closes
  if (::ftruncate(fd_, off_t(bytes)) != 0) {
    const int e = errno;
    ::close(fd_);
    throw FileError(dir, "cannot size " + what + ": " + std::string(std::strerror(e)));
  }
}

FloatScratchFile::~FloatScratchFile() {
  if (fd_ >= 0) ::close(fd_);
}

void FloatScratchFile::check_range(Index at, Index count) const {
  if (at < 0 || count < 0 || at > floats_ - count)
    throw Error(what_ + ": floats " + std::to_string(at) + " to " + std::to_string(at + count) + " are not in its " +
                std::to_string(floats_));
}

void FloatScratchFile::write(Index at, const float* values, Index count) {
  check_range(at, count);
  const char* p = reinterpret_cast<const char*>(values);
  size_t left = size_t(count) * sizeof(float);
  off_t offset = off_t(at) * off_t(sizeof(float));
  while (left > 0) {
    const ssize_t n = ::pwrite(fd_, p, left, offset);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) throw FileError(dir_, "cannot write " + what_ + ": " + std::string(n < 0 ? std::strerror(errno) : "no space"));
    p += n, left -= size_t(n), offset += n;
  }
}

void FloatScratchFile::read(Index at, float* values, Index count) const {
  check_range(at, count);
  // Large reads in pieces on all workers: copying out of the page cache runs at one core's speed
  // per reading thread. (Writes are not split: ext4 serialises the writers of a file, and two
  // were slower than one; docs/model-performance.md.)
  const Index pieces = std::clamp<Index>(count / kPieceFloats, 1, resolve_thread_count(0));
  const Index step = (count + pieces - 1) / pieces;
  parallel_for(size_t(pieces), 0, [&](size_t k) {
    const Index first = Index(k) * step, n = std::min(step, count - first);
    char* p = reinterpret_cast<char*>(values + first);
    size_t left = size_t(n) * sizeof(float);
    off_t offset = off_t(at + first) * off_t(sizeof(float));
    while (left > 0) {
      const ssize_t got = ::pread(fd_, p, left, offset);
      if (got < 0 && errno == EINTR) continue;
      if (got <= 0) throw Error("cannot read " + what_ + ": " + std::string(got < 0 ? std::strerror(errno) : "it ends early"));
      p += got, left -= size_t(got), offset += got;
    }
  });
}

}  // namespace btfkit::model
