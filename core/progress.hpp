#pragma once
// Progress of long work. On a terminal: one bar redrawn in place with count, rate and ETA. When
// stderr is not a terminal (logs, CI): a plain line at most every `plain_interval_s` seconds and
// at the end. Thread-safe: workers call advance() concurrently.
#include <atomic>
#include <chrono>
#include <cstdio>
#include <mutex>
#include <string>

namespace btfkit {

struct ProgressOptions {
  bool enabled = true;            // false: print nothing
  int force_terminal = -1;        // -1: detect with isatty(stderr); 0/1: force plain/bar
  double plain_interval_s = 5.0;  // plain mode: seconds between lines
  std::FILE* stream = stderr;
};

class Progress {
 public:
  Progress(std::string label, long total, std::string unit, ProgressOptions options = {});
  ~Progress();  // finishes the line if finish() was not called
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  void advance(long n = 1);
  // A message on a line of its own (the bar is redrawn below it); printed even in plain mode.
  void note(const std::string& message);
  void finish();  // prints the final line (count, elapsed time, mean rate)
  long done() const { return done_.load(); }

 private:
  void draw(bool final_line);
  std::string label_, unit_;
  long total_;
  ProgressOptions options_;
  bool terminal_;
  std::atomic<long> done_{0};
  std::mutex mutex_;
  std::chrono::steady_clock::time_point start_, last_draw_;
  bool finished_ = false;
};

// "1.2 s", "3 min 04 s", "1 h 02 min": durations for people.
std::string format_duration(double seconds);

}  // namespace btfkit
