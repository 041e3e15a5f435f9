#include "model/btf_scratch.hpp"

#include <fcntl.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <limits>
#include <mutex>
#include <string>

#include "core/error.hpp"

namespace btfkit::model {
namespace fs = std::filesystem;

namespace {

std::string gib(double bytes) {
  char text[32];
  std::snprintf(text, sizeof text, "%.2f GiB", bytes / 1073741824.0);
  return text;
}

void write_all(int fd, const float* data, Index count, off_t offset, const fs::path& dir) {
  const char* p = reinterpret_cast<const char*>(data);
  size_t left = size_t(count) * sizeof(float);
  while (left > 0) {
    const ssize_t n = ::pwrite(fd, p, left, offset);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) throw FileError(dir, "cannot write the build's scratch file: " + std::string(std::strerror(errno)));
    p += n, left -= size_t(n), offset += n;
  }
}

}  // namespace

BtfScratch::BtfScratch(const std::vector<BtfImage>& images, int lights, int views, const fs::path& dir,
                       Index block_rows, int threads, const std::function<void(long)>& progress, RowRange slab) {
  if (block_rows < 1) throw Error("BTF scratch: a block needs at least one texel row");
  const Index cells = Index(lights) * views;
  std::vector<double> sum;
  std::vector<int> count;
  long masked = 0;
  std::mutex mutex;
  std::atomic<long> done{0};
  Index first_row = 0;
  auto block_offset = [&](Index k) { return off_t(k * block_rows_ * cells) * off_t(sizeof(float)); };
  auto start = [&](const BtfData& b) {
    const Index all = Index(b.width) * b.height * b.channels;
    if (slab.first < 0 || slab.first > all || (slab.rows >= 0 && slab.first + slab.rows > all))
      throw Error("BTF scratch: the slab of rows " + std::to_string(slab.first) + " to " +
                  std::to_string(slab.first + slab.rows) + " is not in the tensor's " + std::to_string(all));
    first_row = slab.first;
    texels_ = slab.rows < 0 ? all - slab.first : slab.rows;
    block_rows_ = std::max<Index>(1, std::min(block_rows, texels_));
    const double bytes = double(texels_) * double(cells) * sizeof(float);
    struct statvfs fsinfo {};
    if (::statvfs(dir.c_str(), &fsinfo) == 0 && double(fsinfo.f_bavail) * double(fsinfo.f_frsize) < bytes)
      throw FileError(dir, "has " + gib(double(fsinfo.f_bavail) * double(fsinfo.f_frsize)) +
                               " free, but the out-of-core build's scratch file needs " + gib(bytes) +
                               " (--scratch DIR puts it elsewhere)");
    const fs::path file = dir / (".btfkit-scratch-" + std::to_string(::getpid()) + ".tmp");
    fd_ = ::open(file.c_str(), O_RDWR | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
    if (fd_ < 0) throw FileError(file, "cannot create the build's scratch file: " + std::string(std::strerror(errno)));
    ::unlink(file.c_str());  // the space is the descriptor's from now on, freed when it closes
    if (::ftruncate(fd_, off_t(bytes)) != 0)
      throw FileError(dir, "cannot size the build's scratch file: " + std::string(std::strerror(errno)));
    sum.assign(size_t(texels_), 0.0);
    count.assign(size_t(texels_), 0);
  };
  auto sink = [&](size_t cell, const Image& tex, const Image& mask) {
    std::vector<float> marked;  // the slab's rows, masked texels as NaN
    const float* values = tex.pixels.data() + first_row;
    if (!mask.empty()) {
      marked.assign(values, values + texels_);
      for (Index t = 0; t < texels_; ++t)
        if (mask.pixels[size_t((first_row + t) / tex.channels)] < 0.5f)
          marked[size_t(t)] = std::numeric_limits<float>::quiet_NaN();
      values = marked.data();
    }
    for (Index k = 0, first = 0; first < texels_; ++k, first += block_rows_) {
      const Index rows = std::min(block_rows_, texels_ - first);
      write_all(fd_, values + first, rows, block_offset(k) + off_t(Index(cell) * rows) * off_t(sizeof(float)), dir);
    }
    {
      std::lock_guard lock(mutex);
      for (Index t = 0; t < texels_; ++t) {
        if (std::isnan(values[t])) {
          ++masked;
          continue;
        }
        sum[size_t(t)] += values[t];
        ++count[size_t(t)];
      }
    }
    if (progress) progress(++done);
  };
  try {
    data_ = scan_btf_images(images, lights, views, threads, start, sink);
  } catch (...) {
    if (fd_ >= 0) ::close(fd_);
    throw;
  }
  mean_.resize(size_t(texels_));
  for (Index t = 0; t < texels_; ++t) mean_[size_t(t)] = count[size_t(t)] ? float(sum[size_t(t)] / count[size_t(t)]) : 0.0f;
  data_.filled_values = masked + data_.missing_images * long(texels_);
}

BtfScratch::~BtfScratch() {
  if (fd_ >= 0) ::close(fd_);
}

void BtfScratch::read(Index first, Tensor& block) {
  const Index rows = block.dim(0), cells = lights() * views();
  if (first % block_rows_ != 0 || rows != std::min(block_rows_, texels_ - first) || block.dim(1) != lights() ||
      block.dim(2) != views())
    throw Error("BTF scratch: rows " + std::to_string(first) + " to " + std::to_string(first + rows) +
                " are not a block of the file");
  char* p = reinterpret_cast<char*>(block.data());
  size_t left = size_t(rows * cells) * sizeof(float);
  off_t offset = off_t(first * cells) * off_t(sizeof(float));
  while (left > 0) {
    const ssize_t n = ::pread(fd_, p, left, offset);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) throw Error("cannot read the build's scratch file: " + std::string(n < 0 ? std::strerror(errno) : "it ends early"));
    p += n, left -= size_t(n), offset += n;
  }
  for (Index c = 0; c < cells; ++c) {
    float* v = block.data() + c * rows;
    if (!data_.present[size_t(c)]) {
      std::copy_n(mean_.data() + first, rows, v);
      continue;
    }
    for (Index i = 0; i < rows; ++i)
      if (std::isnan(v[i])) v[i] = mean_[size_t(first + i)];
  }
}

}  // namespace btfkit::model
