#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <csignal>
#include <cstdlib>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include "acquisition/fake_gpio.hpp"
#include "acquisition/gpio_dome.hpp"
#include "acquisition/stop_signal.hpp"

using namespace btfkit::acquisition;
using btfkit::test::FakeClock;
using btfkit::test::FakeGpio;

namespace {

volatile sig_atomic_t g_test_handler_calls = 0;
extern "C" void count_signal(int) { g_test_handler_calls = g_test_handler_calls + 1; }

struct DomeRig {
  FakeClock clock;
  FakeGpio gpio{clock};
  std::string chip = gpio.add_chip("fake-dome", {"LED0", "LED1", "LED2", "TRIG"});
  GpioDomeOptions options(bool active_low) {
    GpioDomeOptions o;
    for (unsigned i = 0; i < 3; ++i) o.leds.push_back({std::string(1, 'L') += std::to_string(i), GpioLineSpec{i, ""}});
    o.active_low = active_low;
    o.trigger = GpioTriggerOptions{GpioLineSpec{3, ""}, false, 10};
    return o;
  }
};

// Writes one byte per signal_off to a pipe: what a forked child reports to the test.
struct PipeTarget : SignalOffTarget {
  int fd = -1;
  void signal_off() noexcept override {
    const char c = 'o';
    [[maybe_unused]] const auto n = write(fd, &c, 1);
  }
};

struct ChildResult {
  int status = 0;
  std::string bytes;
};

// Runs `body` in a forked child (which must end the process itself) and collects what its
// PipeTarget wrote and how it ended.
template <typename Body>
ChildResult run_child(Body body) {
  int fds[2];
  REQUIRE(pipe(fds) == 0);
  const pid_t pid = fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    close(fds[0]);
    PipeTarget target;
    target.fd = fds[1];
    body(target);
    _exit(99);  // the body should not return
  }
  close(fds[1]);
  ChildResult r;
  char buf[64];
  for (ssize_t n; (n = read(fds[0], buf, sizeof buf)) > 0;) r.bytes.append(buf, size_t(n));
  close(fds[0]);
  REQUIRE(waitpid(pid, &r.status, 0) == pid);
  return r;
}

void set_handler(int sig, void (*handler)(int)) {
  struct sigaction sa {};
  sa.sa_handler = handler;
  sigemptyset(&sa.sa_mask);
  REQUIRE(sigaction(sig, &sa, nullptr) == 0);
}

void (*current_handler(int sig))(int) {
  struct sigaction sa {};
  sigaction(sig, nullptr, &sa);
  return sa.sa_handler;
}

}  // namespace

TEST_CASE("raise SIGINT inside the stop guard switches the dome off and requests a stop", "[gpio]") {
  for (bool active_low : {false, true}) {
    DomeRig rig;
    GpioDome dome(rig.gpio, rig.options(active_low), rig.clock);
    set_handler(SIGINT, count_signal);
    g_test_handler_calls = 0;
    {
      StopSignalGuard guard;
      CHECK_FALSE(stop_requested());
      dome.switch_on(1);
      REQUIRE(rig.gpio.level(rig.chip, 1) == (active_low ? 0 : 1));
      std::raise(SIGINT);
      CHECK(rig.gpio.level(rig.chip, 1) == (active_low ? 1 : 0));
      for (unsigned i = 0; i < 3; ++i) CHECK(rig.gpio.level(rig.chip, i) == (active_low ? 1 : 0));
      CHECK(rig.gpio.level(rig.chip, 3) == 0);
      CHECK(dome.lit() == -1);
      CHECK(stop_requested());
      CHECK(stop_signal_number() == SIGINT);
      CHECK(g_test_handler_calls == 0);  // the guard's handler ran, not the previous one
      CHECK(rig.gpio.requested(rig.chip, 1));  // off, still held: the dome carries on cleanly
    }
    CHECK_FALSE(stop_requested());
    CHECK(current_handler(SIGINT) == count_signal);
    std::raise(SIGINT);
    CHECK(g_test_handler_calls == 1);
    set_handler(SIGINT, SIG_DFL);
  }
}

TEST_CASE("SIGTERM and SIGHUP inside the stop guard also switch off and request a stop", "[gpio]") {
  for (int sig : {SIGTERM, SIGHUP}) {
    DomeRig rig;
    GpioDome dome(rig.gpio, rig.options(false), rig.clock);
    set_handler(sig, count_signal);
    {
      StopSignalGuard guard;
      dome.switch_on(2);
      std::raise(sig);
      CHECK(rig.gpio.level(rig.chip, 2) == 0);
      CHECK(stop_signal_number() == sig);
    }
    CHECK(current_handler(sig) == count_signal);
    set_handler(sig, SIG_DFL);
  }
}

TEST_CASE("stop guards nest and only the outermost restores the handlers", "[gpio]") {
  set_handler(SIGINT, count_signal);
  {
    StopSignalGuard outer;
    const auto installed = current_handler(SIGINT);
    CHECK(installed != count_signal);
    { StopSignalGuard inner; }
    CHECK(current_handler(SIGINT) == installed);
  }
  CHECK(current_handler(SIGINT) == count_signal);
  set_handler(SIGINT, SIG_DFL);
}

TEST_CASE("a destroyed dome is no longer switched by the signal handler", "[gpio]") {
  DomeRig rig;
  { GpioDome dome(rig.gpio, rig.options(false), rig.clock); }
  rig.gpio.leave_output(rig.chip, 0, 1);  // someone else's business now
  StopSignalGuard guard;
  std::raise(SIGINT);
  CHECK(stop_requested());
  CHECK(rig.gpio.level(rig.chip, 0) == 1);
}

// The child of this test is a fresh process, the test binary itself running the hidden case
// below: a process with threads (OpenImageIO's openvdb starts log4cplus's pool when it loads)
// that forks gets, under ThreadSanitizer, a child whose signals are never delivered, which is not
// what a capture sees.
TEST_CASE("a second stop signal switches off again and exits with 128 plus the signal", "[gpio]") {
  constexpr int kChildPipe = 3;  // the pipe's end in the child
  const int dev_null = open("/dev/null", O_WRONLY);
  REQUIRE(dev_null >= 0);
  char exe[] = "/proc/self/exe";
  char name[] = "child: a second stop signal";
  std::vector<char*> argv{exe, name, nullptr};
  std::string env_var = "BTFKIT_STOP_SIGNAL_PIPE=" + std::to_string(kChildPipe);
  std::vector<char*> envp{env_var.data()};  // and the sanitizers' options, and the rest
  for (char** e = environ; *e != nullptr; ++e) envp.push_back(*e);
  envp.push_back(nullptr);
  const auto r = run_child([&](PipeTarget& target) {  // only async-signal-safe calls until exec
    dup2(dev_null, 1);  // first: dev_null may itself be descriptor kChildPipe
    dup2(target.fd, kChildPipe);
    execve(exe, argv.data(), envp.data());
    _exit(98);
  });
  close(dev_null);
  REQUIRE(WIFEXITED(r.status));
  CHECK(WEXITSTATUS(r.status) == 128 + SIGTERM);
  CHECK(r.bytes == "oo");  // switched off on each signal
}

// Run only by the test above, in its own process (hidden: "[.]").
TEST_CASE("child: a second stop signal", "[.][gpio]") {
  const char* fd = std::getenv("BTFKIT_STOP_SIGNAL_PIPE");
  REQUIRE(fd != nullptr);
  PipeTarget target;
  target.fd = std::atoi(fd);
  SignalOffRegistration registration(target);
  StopSignalGuard guard;
  std::raise(SIGINT);
  if (!stop_requested()) _exit(2);
  std::raise(SIGTERM);
  _exit(3);  // not reached: the second signal exits
}

TEST_CASE("abort inside the stop guard switches off before the process dies of SIGABRT", "[gpio]") {
  const auto r = run_child([](PipeTarget& target) {
    signal(SIGABRT, SIG_DFL);  // not the test framework's handler: die as a program would
    SignalOffRegistration registration(target);
    StopSignalGuard guard;
    std::abort();
  });
  REQUIRE(WIFSIGNALED(r.status));
  CHECK(WTERMSIG(r.status) == SIGABRT);
  CHECK(r.bytes == "o");
}
