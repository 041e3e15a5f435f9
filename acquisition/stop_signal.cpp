#include "acquisition/stop_signal.hpp"

#include <sched.h>
#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <string>
#include <mutex>

#include "core/error.hpp"

namespace btfkit::acquisition {
namespace {

constexpr int kSlots = 64;
std::atomic<SignalOffTarget*> g_targets[kSlots] = {};
// Handlers inside switch_registered_off right now: unregistering waits for zero.
std::atomic<int> g_handlers_running{0};
std::atomic<int> g_stop_signal{0};
static_assert(std::atomic<SignalOffTarget*>::is_always_lock_free);
static_assert(std::atomic<int>::is_always_lock_free);

constexpr int kStopSignals[] = {SIGINT, SIGTERM, SIGHUP};
constexpr int kHandled[] = {SIGINT, SIGTERM, SIGHUP, SIGABRT, SIGSEGV, SIGBUS, SIGFPE, SIGILL};
constexpr int kHandledCount = int(sizeof(kHandled) / sizeof(kHandled[0]));

// Written only by the guard (signals not yet installed, or being restored); read by the fatal
// handler to put back the previous disposition.
struct sigaction g_previous[kHandledCount];
std::mutex g_guard_mutex;
int g_guard_depth = 0;

int handled_index(int sig) noexcept {
  for (int i = 0; i < kHandledCount; ++i)
    if (kHandled[i] == sig) return i;
  return -1;
}

extern "C" void on_stop_signal(int sig) {
  const int saved_errno = errno;
  switch_registered_off();
  int none = 0;
  if (!g_stop_signal.compare_exchange_strong(none, sig)) _exit(128 + sig);  // the second one
  errno = saved_errno;
}

extern "C" void on_fatal_signal(int sig) {
  switch_registered_off();
  const int i = handled_index(sig);
  if (i >= 0) sigaction(sig, &g_previous[i], nullptr);
  // Blocked while this handler runs: delivered, with the previous disposition, on return (a
  // hardware fault also simply recurs).
  raise(sig);
}

bool is_stop_signal(int sig) {
  for (int s : kStopSignals)
    if (s == sig) return true;
  return false;
}

void install_all() {
  for (int i = 0; i < kHandledCount; ++i) {
    const int sig = kHandled[i];
    struct sigaction sa {};
    // SA_RESTART: an interrupted blocking read or ioctl elsewhere carries on; the capture loop
    // polls stop_requested() between frames.
    sa.sa_handler = is_stop_signal(sig) ? on_stop_signal : on_fatal_signal;
    sa.sa_flags = is_stop_signal(sig) ? SA_RESTART : 0;
    sigemptyset(&sa.sa_mask);
    for (int s : kStopSignals) sigaddset(&sa.sa_mask, s);  // no stop handler inside another
    if (sigaction(sig, &sa, &g_previous[i]) != 0) {
      const int err = errno;
      for (int j = 0; j < i; ++j) sigaction(kHandled[j], &g_previous[j], nullptr);
      throw Error("install a handler for signal " + std::to_string(sig) + ": " + std::strerror(err));
    }
  }
}

}  // namespace

void switch_registered_off() noexcept {
  g_handlers_running.fetch_add(1);
  for (auto& slot : g_targets)
    if (SignalOffTarget* t = slot.load()) t->signal_off();
  g_handlers_running.fetch_sub(1);
}

SignalOffRegistration::SignalOffRegistration(SignalOffTarget& target) : slot_(-1) {
  for (int i = 0; i < kSlots && slot_ < 0; ++i) {
    SignalOffTarget* empty = nullptr;
    if (g_targets[i].compare_exchange_strong(empty, &target)) slot_ = i;
  }
  if (slot_ < 0)
    throw Error("signal all-off: more than " + std::to_string(kSlots) + " domes registered at once");
}

SignalOffRegistration::~SignalOffRegistration() {
  g_targets[slot_].store(nullptr);
  // A handler on another thread may have read the pointer before it was cleared. (One on this
  // thread cannot be interrupted here: it has finished before this line runs again.)
  while (g_handlers_running.load() != 0) sched_yield();
}

StopSignalGuard::StopSignalGuard() {
  std::lock_guard<std::mutex> lock(g_guard_mutex);
  if (g_guard_depth == 0) {
    g_stop_signal.store(0);
    install_all();
  }
  ++g_guard_depth;
}

StopSignalGuard::~StopSignalGuard() {
  std::lock_guard<std::mutex> lock(g_guard_mutex);
  if (--g_guard_depth > 0) return;
  for (int i = 0; i < kHandledCount; ++i) sigaction(kHandled[i], &g_previous[i], nullptr);
  g_stop_signal.store(0);
}

bool stop_requested() noexcept { return g_stop_signal.load() != 0; }

int stop_signal_number() noexcept { return g_stop_signal.load(); }

}  // namespace btfkit::acquisition
