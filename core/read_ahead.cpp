#include "core/read_ahead.hpp"

#include <fcntl.h>
#include <unistd.h>

namespace btfkit {

void read_ahead(const std::filesystem::path& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) return;
  ::posix_fadvise(fd, 0, 0, POSIX_FADV_WILLNEED);
  ::close(fd);
}

}  // namespace btfkit
