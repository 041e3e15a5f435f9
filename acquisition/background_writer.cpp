#include "acquisition/background_writer.hpp"

#include <chrono>

#include "core/error.hpp"

namespace btfkit::acquisition {

BackgroundWriter::BackgroundWriter(SessionWriter& writer, const BackgroundWriterOptions& options, Hook before_store)
    : writer_(writer), options_(options), before_store_(std::move(before_store)) {
  if (options_.capacity < 1 || options_.threads < 1) throw Error("background writer: capacity and threads must be at least 1");
  try {
    for (int i = 0; i < options_.threads; ++i) workers_.emplace_back([this] { work(); });
  } catch (...) {  // no thread for the next worker: stop the ones started, then report
    {
      std::lock_guard lock(mutex_);
      closing_ = true;
    }
    ready_.notify_all();
    for (auto& t : workers_) t.join();
    throw;
  }
}

BackgroundWriter::~BackgroundWriter() {
  {
    std::lock_guard lock(mutex_);
    closing_ = true;
  }
  ready_.notify_all();
  for (auto& t : workers_)
    if (t.joinable()) t.join();
}

void BackgroundWriter::rethrow_locked() {
  if (error_) std::rethrow_exception(error_);
}

void BackgroundWriter::push(FrameRecord record, Image image) {
  std::unique_lock lock(mutex_);
  rethrow_locked();
  if (queue_.size() >= options_.capacity) {
    const auto start = std::chrono::steady_clock::now();
    room_.wait(lock, [&] { return queue_.size() < options_.capacity || error_; });
    stats_.blocked_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    rethrow_locked();
  }
  queue_.push_back({std::move(record), std::move(image)});
  stats_.max_queued = std::max(stats_.max_queued, queue_.size());
  ready_.notify_one();
}

BackgroundWriterStats BackgroundWriter::finish() {
  std::unique_lock lock(mutex_);
  room_.wait(lock, [&] { return (queue_.empty() && busy_ == 0) || error_; });
  rethrow_locked();
  return stats_;
}

void BackgroundWriter::work() {
  std::unique_lock lock(mutex_);
  for (;;) {
    ready_.wait(lock, [&] { return !queue_.empty() || closing_; });
    if (queue_.empty()) return;  // closing and drained
    if (error_) {  // after a failure nothing more is stored: resume retakes from the journal
      queue_.clear();
      room_.notify_all();
      continue;
    }
    Job job = std::move(queue_.front());
    queue_.pop_front();
    ++busy_;
    room_.notify_all();
    lock.unlock();
    std::exception_ptr failed;
    try {
      if (before_store_) before_store_(job.record);
      writer_.write_frame(std::move(job.record), job.image, options_.format);
    } catch (...) {
      failed = std::current_exception();
    }
    lock.lock();
    --busy_;
    if (failed && !error_) error_ = failed;
    if (!failed) ++stats_.stored;
    room_.notify_all();
  }
}

}  // namespace btfkit::acquisition
