#include "core/parallel.hpp"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <exception>
#include <mutex>
#include <string>
#include <system_error>
#include <thread>
#include <vector>

#include "core/error.hpp"

namespace btfkit {
namespace {

using Item = std::function<void(std::size_t, int)>;

// One loop: workers pull indices from `next`; the first exception stops handing out more.
struct Loop {
  Loop(std::size_t count, const Item& body) : n(count), item(&body) {}
  const std::size_t n;
  const Item* const item;
  std::atomic<std::size_t> next{0};
  std::atomic<bool> failed{false};
  std::exception_ptr error;
  std::mutex error_mutex;

  void work(int worker) {
    for (std::size_t i; !failed && (i = next++) < n;) {
      try {
        (*item)(i, worker);
      } catch (...) {
        std::lock_guard lock(error_mutex);
        if (!error) error = std::current_exception();
        failed = true;
      }
    }
  }
};

// True on a thread while it works on a pool loop (a pool thread, or the caller): a loop started
// there runs inline.
thread_local bool in_pool_loop = false;

// The threads parallel_for reuses: started when a loop first needs them, then waiting for the
// next loop. One loop at a time. A loop started from inside a pool loop's item runs inline on its
// worker; one started while the pool is busy with another thread's loop, or in a child process
// after fork() (which has none of these threads), starts threads of its own, as every loop did
// before the pool.
class Pool {
 public:
  // Runs `loop` on the caller plus up to helpers pool threads; false (nothing run) when busy.
  bool run(Loop& loop, int helpers) {
    std::unique_lock busy(busy_, std::try_to_lock);
    if (!busy.owns_lock() || getpid() != owner_) return false;
    grow(helpers);
    helpers = std::min(helpers, threads_);
    {
      std::lock_guard lock(mutex_);
      loop_ = &loop;
      wanted_ = helpers;
      joined_ = running_ = 0;
      ++generation_;
    }
    wake_.notify_all();
    in_pool_loop = true;
    loop.work(0);
    in_pool_loop = false;
    std::unique_lock lock(mutex_);
    // Workers that have not joined yet will not: the loop has no items left for them.
    wanted_ = joined_;
    done_.wait(lock, [&] { return running_ == 0; });
    loop_ = nullptr;
    return true;
  }

 private:
  void grow(int helpers) {
    for (; threads_ < helpers; ++threads_) {
      try {
        std::thread([this] { serve(); }).detach();  // the pool lives as long as the process
      } catch (const std::system_error&) {
        return;  // out of threads: the ones there share the items
      }
    }
  }

  void serve() {
    in_pool_loop = true;
    std::uint64_t seen = 0;
    std::unique_lock lock(mutex_);
    for (;;) {
      wake_.wait(lock, [&] { return generation_ != seen; });
      seen = generation_;
      if (!loop_ || joined_ >= wanted_) continue;
      ++joined_;
      ++running_;
      Loop* loop = loop_;
      const int worker = joined_;  // 1 .. helpers, each once per loop
      lock.unlock();
      loop->work(worker);
      lock.lock();
      if (--running_ == 0) done_.notify_all();
    }
  }

  const pid_t owner_ = getpid();
  std::mutex busy_;  // held by the loop running on the pool
  std::mutex mutex_;
  std::condition_variable wake_, done_;
  int threads_ = 0;  // started, each waiting in serve()
  Loop* loop_ = nullptr;
  std::uint64_t generation_ = 0;
  int wanted_ = 0, joined_ = 0, running_ = 0;
};

Pool& pool() {
  static Pool* p = new Pool;  // never destroyed: its threads wait until the process ends
  return *p;
}

// The loop on threads started for it alone (the pool is busy).
void run_on_own_threads(Loop& loop, int helpers) {
  std::vector<std::thread> threads;
  for (int t = 1; t <= helpers; ++t) {
    try {
      threads.emplace_back([&loop, t] { loop.work(t); });
    } catch (const std::system_error&) {
      break;  // out of threads: the ones running share all items
    }
  }
  loop.work(0);
  for (auto& t : threads) t.join();
}

}  // namespace

int resolve_thread_count(int threads) {
  if (threads > kMaxThreads)
    throw Error(std::to_string(threads) + " threads asked for: the most is " + std::to_string(kMaxThreads));
  if (threads > 0) return threads;
  return std::max(1u, std::thread::hardware_concurrency());
}

void parallel_for(std::size_t n, int threads, const std::function<void(std::size_t)>& item) {
  parallel_for_workers(n, threads, [&](std::size_t i, int) { item(i); });
}

void parallel_for_workers(std::size_t n, int threads, const Item& item) {
  const int workers = int(std::min<std::size_t>(std::size_t(resolve_thread_count(threads)), n));
  Loop loop(n, item);
  if (workers <= 1 || in_pool_loop) {
    loop.work(0);
  } else if (!pool().run(loop, workers - 1)) {
    run_on_own_threads(loop, workers - 1);
  }
  if (loop.error) std::rethrow_exception(loop.error);
}

}  // namespace btfkit
