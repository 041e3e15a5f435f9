#include "core/progress.hpp"

#include <unistd.h>

#include <cmath>

namespace btfkit {

std::string format_duration(double s) {
  char buf[64];
  if (!std::isfinite(s) || s < 0) return "?";
  if (s < 60) {
    std::snprintf(buf, sizeof buf, "%.1f s", s);
  } else if (s < 3600) {
    std::snprintf(buf, sizeof buf, "%d min %02d s", int(s) / 60, int(s) % 60);
  } else {
    std::snprintf(buf, sizeof buf, "%d h %02d min", int(s) / 3600, (int(s) % 3600) / 60);
  }
  return buf;
}

Progress::Progress(std::string label, long total, std::string unit, ProgressOptions options)
    : label_(std::move(label)), unit_(std::move(unit)), total_(total), options_(options) {
  terminal_ = options_.force_terminal >= 0 ? options_.force_terminal == 1
                                           : isatty(fileno(options_.stream)) == 1;
  start_ = last_draw_ = std::chrono::steady_clock::now();
}

Progress::~Progress() {
  if (!finished_) finish();
}

void Progress::advance(long n) {
  done_ += n;
  if (!options_.enabled) return;
  std::unique_lock lock(mutex_, std::try_to_lock);
  if (!lock.owns_lock()) return;  // another thread is drawing; skip rather than wait
  auto now = std::chrono::steady_clock::now();
  double since = std::chrono::duration<double>(now - last_draw_).count();
  if (since < (terminal_ ? 0.1 : options_.plain_interval_s)) return;
  last_draw_ = now;
  draw(false);
}

void Progress::finish() {
  std::lock_guard lock(mutex_);
  if (finished_) return;
  finished_ = true;
  if (options_.enabled) draw(true);
}

void Progress::note(const std::string& message) {
  if (!options_.enabled) return;
  std::lock_guard lock(mutex_);
  std::fprintf(options_.stream, terminal_ ? "\r\033[K%s: %s\n" : "%s: %s\n", label_.c_str(), message.c_str());
  std::fflush(options_.stream);
}

void Progress::draw(bool final_line) {
  double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  long done = done_.load();
  double rate = elapsed > 0 ? done / elapsed : 0;
  char line[256];
  if (final_line) {
    std::snprintf(line, sizeof line, "%s: %ld %s in %s (%.1f %s/s)", label_.c_str(), done,
                  unit_.c_str(), format_duration(elapsed).c_str(), rate, unit_.c_str());
  } else {
    double eta = rate > 0 ? (total_ - done) / rate : NAN;
    if (terminal_) {
      constexpr int kWidth = 30;
      int filled = total_ > 0 ? int(kWidth * double(done) / double(total_)) : 0;
      std::string bar(size_t(std::min(filled, kWidth)), '#');
      bar.resize(kWidth, '.');
      std::snprintf(line, sizeof line, "%s [%s] %ld/%ld %s, %.1f/s, ETA %s", label_.c_str(),
                    bar.c_str(), done, total_, unit_.c_str(), rate, format_duration(eta).c_str());
    } else {
      std::snprintf(line, sizeof line, "%s: %ld/%ld %s, %.1f/s, ETA %s", label_.c_str(), done,
                    total_, unit_.c_str(), rate, format_duration(eta).c_str());
    }
  }
  if (terminal_) {
    std::fprintf(options_.stream, "\r\033[K%s%s", line, final_line ? "\n" : "");
  } else {
    std::fprintf(options_.stream, "%s\n", line);
  }
  std::fflush(options_.stream);
}

}  // namespace btfkit
