#include "core/parallel.hpp"

#include <algorithm>
#include <atomic>
#include <exception>
#include <mutex>
#include <string>
#include <system_error>
#include <thread>
#include <vector>

#include "core/error.hpp"

namespace btfkit {

int resolve_thread_count(int threads) {
  if (threads > kMaxThreads)
    throw Error(std::to_string(threads) + " threads asked for: the most is " + std::to_string(kMaxThreads));
  if (threads > 0) return threads;
  return std::max(1u, std::thread::hardware_concurrency());
}

void parallel_for(std::size_t n, int threads, const std::function<void(std::size_t)>& item) {
  parallel_for_workers(n, threads, [&](std::size_t i, int) { item(i); });
}

void parallel_for_workers(std::size_t n, int threads,
                          const std::function<void(std::size_t, int)>& item) {
  const int workers = int(std::min<std::size_t>(std::size_t(resolve_thread_count(threads)), n));
  if (workers <= 1) {
    for (std::size_t i = 0; i < n; ++i) item(i, 0);
    return;
  }
  std::atomic<std::size_t> next{0};
  std::atomic<bool> failed{false};
  std::exception_ptr error;
  std::mutex error_mutex;
  auto work = [&](int worker) {
    for (std::size_t i; !failed && (i = next++) < n;) {
      try {
        item(i, worker);
      } catch (...) {
        std::lock_guard lock(error_mutex);
        if (!error) error = std::current_exception();
        failed = true;
      }
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < workers; ++t) {
    try {
      pool.emplace_back(work, t);
    } catch (const std::system_error&) {
      break;  // out of threads: the ones running share all items
    }
  }
  work(0);
  for (auto& t : pool) t.join();
  if (error) std::rethrow_exception(error);
}

}  // namespace btfkit
