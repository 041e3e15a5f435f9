#pragma once
// Stores frames on worker threads so disk I/O never stalls the camera: a bounded queue in front
// of the session writer. push() blocks while the queue is full (back-pressure: the capture
// slows to the disk's pace instead of filling memory). The first storage error is kept and
// rethrown by the next push() or by finish(), which also waits for every queued frame.
#include <condition_variable>
#include <cstddef>
#include <deque>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

#include "core/session.hpp"

namespace btfkit::acquisition {

struct BackgroundWriterOptions {
  std::size_t capacity = 8;  // frames waiting at most (each a full-size float image)
  int threads = 1;           // encoders; frames may then land in the journal out of order
  ImageWriteOptions format;  // of the stored frames
};

struct BackgroundWriterStats {
  long stored = 0;
  std::size_t max_queued = 0;
  double blocked_s = 0;  // time push() waited for room: the disk was the bottleneck
};

class BackgroundWriter {
 public:
  // Runs `before_store(record)` on the worker, before the frame is stored (the simulator writes
  // its ground truth there, so a stored frame always has its truth).
  using Hook = std::function<void(const FrameRecord&)>;
  BackgroundWriter(SessionWriter& writer, const BackgroundWriterOptions& options, Hook before_store = {});
  ~BackgroundWriter();  // waits for the queue; errors are dropped here (call finish() to see them)
  BackgroundWriter(const BackgroundWriter&) = delete;
  BackgroundWriter& operator=(const BackgroundWriter&) = delete;

  void push(FrameRecord record, Image image);
  BackgroundWriterStats finish();

 private:
  struct Job {
    FrameRecord record;
    Image image;
  };
  void work();
  void rethrow_locked();

  SessionWriter& writer_;
  BackgroundWriterOptions options_;
  Hook before_store_;
  std::mutex mutex_;
  std::condition_variable room_, ready_;
  std::deque<Job> queue_;
  int busy_ = 0;
  bool closing_ = false;
  std::exception_ptr error_;
  BackgroundWriterStats stats_;
  std::vector<std::thread> workers_;
};

}  // namespace btfkit::acquisition
