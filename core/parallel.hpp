#pragma once
// A minimal parallel-for over [0, n): `threads` workers (the caller is one) pull indices from a
// shared counter, so uneven items balance. The workers are threads of a pool, started by the
// first loop that needs them and reused by the next ones. A loop started inside another's item
// runs inline, on that item's thread; one started while another thread's loop holds the pool, or
// in a child after fork(), starts threads of its own. When the system refuses to start a thread,
// the loop goes on with the workers it has (fewer threads, same result). The first exception
// thrown by any item stops the loop (items not yet started are skipped) and is rethrown on the
// calling thread.
#include <cstddef>
#include <functional>

namespace btfkit {

// The most threads any option may ask for; more is refused (a typo such as 100000 would otherwise
// exhaust the process's threads).
constexpr int kMaxThreads = 256;

// threads <= 0 means std::thread::hardware_concurrency(); above kMaxThreads throws btfkit::Error.
int resolve_thread_count(int threads);
void parallel_for(std::size_t n, int threads, const std::function<void(std::size_t)>& item);
// The same, telling each call which worker (0 .. workers-1) runs it, for per-worker state.
// Returns nothing; the number of workers is min(resolve_thread_count(threads), n).
void parallel_for_workers(std::size_t n, int threads,
                          const std::function<void(std::size_t item, int worker)>& item);

}  // namespace btfkit
