#include <sys/syscall.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <mutex>
#include <set>
#include <stdexcept>
#include <thread>
#include <vector>

#include <catch2/catch.hpp>

#include "core/parallel.hpp"

using namespace btfkit;

TEST_CASE("parallel_for runs every item exactly once", "[core][parallel]") {
  for (int threads : {1, 2, 5}) {
    std::vector<std::atomic<int>> hits(1000);
    parallel_for(hits.size(), threads, [&](size_t i) { ++hits[i]; });
    for (const auto& h : hits) REQUIRE(h == 1);
  }
  parallel_for(0, 4, [](size_t) { FAIL("no items"); });
}

TEST_CASE("parallel_for rethrows the first failure and stops handing out work", "[core][parallel]") {
  std::atomic<int> ran{0};
  // Every other item takes a while (the whole loop would take seconds), so the other worker
  // cannot run through all of them in the moment between the throw and the loop seeing it:
  // trivial items could, and did once under ASan.
  CHECK_THROWS_WITH(parallel_for(100000, 2,
                                 [&](size_t i) {
                                   ++ran;
                                   if (i == 10) throw std::runtime_error("item 10 failed");
                                   std::this_thread::sleep_for(std::chrono::microseconds(20));
                                 }),
                    "item 10 failed");
  CHECK(ran < 10000);  // a loop that did not stop would run all 100000
}

namespace {
// The kernel's ids of the threads that ran a loop's items (never reused while the test runs,
// unlike std::thread::id), and whether every worker index was in its range.
std::set<pid_t> threads_of_a_loop(int threads, std::atomic<bool>& bad_worker) {
  std::mutex m;
  std::set<pid_t> ids;
  parallel_for_workers(64, threads, [&](size_t, int worker) {
    if (worker < 0 || worker >= threads) bad_worker = true;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));  // every worker gets items
    std::lock_guard lock(m);
    ids.insert(pid_t(syscall(SYS_gettid)));
  });
  return ids;
}
}  // namespace

TEST_CASE("parallel_for reuses its threads from one loop to the next", "[core][parallel]") {
  // Ten loops of 4 workers: threads started per loop would be 31 different ones. The pool holds
  // at most one thread per helper ever asked for in this process (4, from the 5-worker test
  // above) besides the caller.
  std::atomic<bool> bad_worker{false};
  std::set<pid_t> all;
  for (int loop = 0; loop < 10; ++loop) {
    const auto ids = threads_of_a_loop(4, bad_worker);
    CHECK(ids.size() > 1);
    all.insert(ids.begin(), ids.end());
  }
  CHECK(all.size() <= 5);
  CHECK_FALSE(bad_worker);
}

TEST_CASE("parallel_for: loops inside items, and loops from two threads at once", "[core][parallel]") {
  // Nested: every inner item once, the worker index inside its range.
  std::vector<std::atomic<int>> hits(40 * 50);
  std::atomic<bool> bad_worker{false};
  parallel_for(40, 3, [&](size_t i) {
    parallel_for_workers(50, 3, [&](size_t j, int worker) {
      if (worker < 0 || worker >= 3) bad_worker = true;
      ++hits[i * 50 + j];
    });
  });
  for (const auto& h : hits) REQUIRE(h == 1);
  CHECK_FALSE(bad_worker);
  // Two callers at once: one holds the pool, the other runs on threads of its own; both finish
  // with every item once, and an exception reaches only its own caller.
  std::vector<std::atomic<int>> a(20000), b(20000);
  std::atomic<bool> b_threw{false};
  std::thread other([&] {
    try {
      parallel_for(b.size(), 2, [&](size_t i) {
        ++b[i];
        if (i == 19999) throw std::runtime_error("b's last item");
      });
    } catch (const std::runtime_error&) {
      b_threw = true;
    }
  });
  parallel_for(a.size(), 2, [&](size_t i) { ++a[i]; });
  other.join();
  for (const auto& h : a) REQUIRE(h == 1);
  CHECK(b_threw);
}
