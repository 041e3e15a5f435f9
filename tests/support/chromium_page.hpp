#pragma once
// Loads a local HTML file (the report page) in headless Chromium (Debian 12's package chromium,
// /usr/bin/chromium) and reports what a person opening it would see go wrong: console errors and
// warnings, uncaught exceptions, resources that failed to load, and a blank screenshot.
//
// It talks the DevTools protocol over --remote-debugging-pipe (fd 3: commands in, fd 4: replies
// and events out, each message JSON ended by a NUL byte). The logging route
// (--enable-logging=stderr --v=0) is not enough: Chromium 156 prints every console message as
// `[pid:tid:date/time.us:INFO:CONSOLE:12] "message", source: file:///... (12)`, INFO whatever the
// level (console.log and console.error look alike), and prints nothing at all for an <img> whose
// file is missing. Through the protocol the same page gives, with their levels:
//   Runtime.consoleAPICalled   type "error" / "warning" / "assert", args, stackTrace
//   Runtime.exceptionThrown    text "Uncaught", exception.description
//                              "ReferenceError: undefinedFunction is not defined\n    at ..."
//   Log.entryAdded             level "error", source "network",
//                              text "Failed to load resource: net::ERR_FILE_NOT_FOUND", url
//   Network.loadingFailed      errorText "net::ERR_FILE_NOT_FOUND" (url from requestWillBeSent)
//   Page.captureScreenshot     the viewport as base64 PNG
// Each run has its own --user-data-dir (removed afterwards), its own process group, and a
// deadline: past it the group is killed.
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "core/image.hpp"
#include "support/temp_dir.hpp"

namespace btfkit::test {

struct ChromiumPage {
  bool ran = false;     // Chromium loaded the page and the screenshot was taken and read
  std::string why_not;  // when !ran: what failed (and the end of Chromium's own log)
  // "error: ..." or "warning: ..." with "(url:line)": console.error/warn/assert calls, uncaught
  // exceptions ("error: Uncaught ReferenceError: ..."), and the browser's own messages, such as
  // "error: Failed to load resource: net::ERR_FILE_NOT_FOUND (file:///.../missing.png)".
  std::vector<std::string> console_errors;
  // "url: net::ERR_..." for every request that failed (the page itself included), "url: HTTP 404".
  std::vector<std::string> failed_resources;
  bool screenshot_blank = true;  // every pixel the same colour (meaningful when ran)
  std::filesystem::path screenshot;
  double screenshot_spread = 0;  // the largest max - min of one channel over the pixels (linear)
  double seconds = 0;            // the whole check, Chromium's start to its exit
};

struct ChromiumOptions {
  int width = 1280, height = 2400;  // the viewport, CSS pixels at scale 1: the screenshot's size
  double timeout_s = 60;            // the whole run; past it Chromium is killed and ran is false
  // After the load event, how long nothing must happen (no event) before the screenshot; at most
  // 5 s of such waiting in all.
  double settle_s = 0.5;
};

// The Chromium to run: $BTFKIT_CHROMIUM if set, else /usr/bin/chromium, else `chromium` on the
// PATH; empty when there is none (Debian 12: apt-get install chromium).
inline std::filesystem::path chromium_path() {
  auto executable = [](const std::filesystem::path& p) { return !p.empty() && access(p.c_str(), X_OK) == 0; };
  if (const char* env = std::getenv("BTFKIT_CHROMIUM"); env && *env) return executable(env) ? env : "";
  if (executable("/usr/bin/chromium")) return "/usr/bin/chromium";
  if (const char* path = std::getenv("PATH")) {
    std::stringstream dirs(path);
    for (std::string dir; std::getline(dirs, dir, ':');)
      if (!dir.empty() && executable(std::filesystem::path(dir) / "chromium")) return std::filesystem::path(dir) / "chromium";
  }
  return {};
}

namespace chromium_detail {

using json = nlohmann::json;
using Clock = std::chrono::steady_clock;

// j[key] when j is an object holding it, else an empty object (a const json's operator[] must not
// be asked for a missing key).
inline const json& field(const json& j, const char* key) {
  static const json empty = json::object();
  return j.is_object() && j.contains(key) ? j[key] : empty;
}

inline std::string base64_decode(const std::string& in) {
  std::string out;
  unsigned bits = 0;
  int count = 0;
  for (char c : in) {
    int v;
    if (c >= 'A' && c <= 'Z') v = c - 'A';
    else if (c >= 'a' && c <= 'z') v = c - 'a' + 26;
    else if (c >= '0' && c <= '9') v = c - '0' + 52;
    else if (c == '+') v = 62;
    else if (c == '/') v = 63;
    else continue;  // '=' padding, line breaks
    bits = (bits << 6) | unsigned(v);
    if ((count += 6) >= 8) {
      count -= 8;
      out += char((bits >> count) & 0xFF);
    }
  }
  return out;
}

// file:///abs/path with everything but unreserved characters and '/' percent-encoded.
inline std::string file_url(const std::filesystem::path& file) {
  std::string url = "file://";
  for (unsigned char c : std::filesystem::absolute(file).lexically_normal().string()) {
    if (std::isalnum(c) || c == '/' || c == '-' || c == '_' || c == '.' || c == '~') {
      url += char(c);
    } else {
      static const char* hex = "0123456789ABCDEF";
      url += '%';
      url += hex[c >> 4];
      url += hex[c & 15];
    }
  }
  return url;
}

// The last lines of Chromium's stderr, without the D-Bus complaints of a machine without a bus.
inline std::string log_tail(const std::filesystem::path& log, size_t lines = 12) {
  std::ifstream in(log);
  std::vector<std::string> kept;
  for (std::string line; std::getline(in, line);)
    if (line.find("dbus") == std::string::npos && line.find("unexpected operator") == std::string::npos)
      kept.push_back(line);
  std::string out;
  for (size_t i = kept.size() > lines ? kept.size() - lines : 0; i < kept.size(); ++i) out += "\n  " + kept[i];
  return out.empty() ? "" : "\nChromium's log ends:" + out;
}

// A DevTools client over the two sockets standing in for fds 3 and 4.
class Pipe {
 public:
  Pipe(int to_browser, int from_browser, Clock::time_point deadline)
      : to_(to_browser), from_(from_browser), deadline_(deadline) {}

  int send(const std::string& method, const json& params = json::object(), const std::string& session = "") {
    json m = {{"id", ++id_}, {"method", method}, {"params", params}};
    if (!session.empty()) m["sessionId"] = session;
    std::string bytes = m.dump();
    bytes += '\0';
    for (size_t done = 0; done < bytes.size();) {
      const ssize_t n = ::send(to_, bytes.data() + done, bytes.size() - done, MSG_NOSIGNAL);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) throw std::runtime_error("cannot write to Chromium (" + std::string(std::strerror(errno)) + ")");
      done += size_t(n);
    }
    return id_;
  }

  // The next message, or nothing by `until` (never past the run's deadline).
  std::optional<json> next(Clock::time_point until) {
    until = std::min(until, deadline_);
    size_t end;
    while ((end = buffer_.find('\0')) == std::string::npos) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(until - Clock::now()).count();
      if (left <= 0) return std::nullopt;
      pollfd p{from_, POLLIN, 0};
      const int r = ::poll(&p, 1, int(std::min<long long>(left, 1000)));
      if (r < 0 && errno != EINTR) throw std::runtime_error("poll: " + std::string(std::strerror(errno)));
      if (r <= 0) continue;
      char chunk[65536];
      const ssize_t n = ::recv(from_, chunk, sizeof chunk, 0);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) throw std::runtime_error("Chromium closed the DevTools pipe (it exited or crashed)");
      buffer_.append(chunk, size_t(n));
    }
    json m = json::parse(buffer_.substr(0, end));
    buffer_.erase(0, end + 1);
    return m;
  }

  // Sends a command and returns its result, handing every event that arrives first to `on_event`.
  template <class OnEvent>
  json call(const std::string& method, const json& params, const std::string& session, OnEvent&& on_event) {
    const int id = send(method, params, session);
    while (true) {
      std::optional<json> m = next(deadline_);
      if (!m) throw std::runtime_error("no answer to " + method + " before the deadline");
      if (m->contains("method")) on_event(*m);
      if (m->value("id", 0) != id) continue;
      if (m->contains("error")) throw std::runtime_error(method + " failed: " + (*m)["error"].dump());
      return m->value("result", json::object());
    }
  }

 private:
  int to_, from_;
  Clock::time_point deadline_;
  int id_ = 0;
  std::string buffer_;
};

inline std::string text_of(const json& v) { return v.is_string() ? v.get<std::string>() : v.dump(); }

// A console message's text: its arguments' values, space-separated.
inline std::string console_text(const json& args) {
  std::string text;
  for (const json& a : args) {
    if (!text.empty()) text += ' ';
    if (a.contains("value")) text += text_of(a["value"]);
    else text += a.value("description", a.value("type", std::string("?")));
  }
  return text;
}

inline std::string seconds_text(double s) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g s", s);
  return buf;
}

inline std::string where(const std::string& url, const json& line) {
  if (url.empty()) return "";
  return " (" + url + (line.is_number() ? ":" + std::to_string(line.get<long>() + 1) : std::string()) + ")";
}

}  // namespace chromium_detail

// Loads `html` and writes the viewport's screenshot (PNG) to `screenshot`. Never throws: what
// went wrong is in why_not.
inline ChromiumPage check_page(const std::filesystem::path& html, const std::filesystem::path& screenshot,
                               const ChromiumOptions& options = {}) {
  using namespace chromium_detail;
  ChromiumPage page;
  page.screenshot = screenshot;
  if (!std::filesystem::is_regular_file(html)) {
    page.why_not = "no such page: " + html.string();
    return page;
  }
  const std::filesystem::path chromium = chromium_path();
  if (chromium.empty()) {
    const char* env = std::getenv("BTFKIT_CHROMIUM");
    page.why_not = env && *env ? "BTFKIT_CHROMIUM=" + std::string(env) + " is not an executable"
                               : "Chromium is not installed (Debian 12: apt-get install chromium; scripts/packages.txt lists it)";
    return page;
  }
  const auto start = Clock::now();
  const auto deadline = start + std::chrono::milliseconds(long(options.timeout_s * 1000));
  TempDir profile("chromium");
  const std::filesystem::path log = profile / "chromium-stderr.log", user_data = profile / "profile";

  // Chromium's fds 3 and 4: socket pairs (not pipes) so that a write to a dead browser is an error
  // (MSG_NOSIGNAL), not SIGPIPE. The browser's ends are moved above 10, so dup2 onto 3 and 4
  // always makes a fresh descriptor without close-on-exec.
  int commands[2], replies[2];
  if (socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, commands) != 0 ||
      socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, replies) != 0) {
    page.why_not = std::string("socketpair: ") + std::strerror(errno);
    return page;
  }
  const int child_in = fcntl(commands[1], F_DUPFD_CLOEXEC, 10), child_out = fcntl(replies[1], F_DUPFD_CLOEXEC, 10);
  close(commands[1]), close(replies[1]);
  const int log_fd = open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  const int null_fd = open("/dev/null", O_RDWR | O_CLOEXEC);

  // --no-sandbox: root (and most CI containers) cannot use Chromium's sandbox; the pages are our
  // own files. --headless=new is the only headless mode of Chromium >= 132 (older ones read it as
  // plain --headless). Background networking, updates and sync are off: the machine may be offline.
  // (Not --disable-crashpad-for-testing: Chromium 156's network service then crashes on an "FD
  // ownership violation" and the page never loads.)
  const std::vector<std::string> args = {
      chromium.string(), "--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
      "--user-data-dir=" + user_data.string(), "--allow-file-access-from-files", "--remote-debugging-pipe",
      "--window-size=" + std::to_string(options.width) + "," + std::to_string(options.height), "--hide-scrollbars",
      "--no-first-run", "--no-default-browser-check", "--disable-background-networking", "--disable-component-update",
      "--disable-sync", "--disable-extensions", "--mute-audio", "about:blank"};
  std::vector<char*> argv;
  for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);

  const pid_t pid = fork();
  if (pid == 0) {  // only async-signal-safe calls until exec
    setpgid(0, 0);
    dup2(null_fd, 0), dup2(null_fd, 1), dup2(log_fd >= 0 ? log_fd : null_fd, 2);
    dup2(child_in, 3), dup2(child_out, 4);
    execv(argv[0], argv.data());
    _exit(127);
  }
  if (pid > 0) setpgid(pid, pid);  // also here: no race with the child's own call
  close(child_in), close(child_out), close(log_fd), close(null_fd);
  if (pid < 0) {
    close(commands[0]), close(replies[0]);
    page.why_not = std::string("fork: ") + std::strerror(errno);
    return page;
  }

  std::map<std::string, std::string> urls;  // requestId -> url
  bool loaded = false, crashed = false;
  auto on_event = [&](const json& m) {
    const std::string method = m.value("method", "");
    const json& p = field(m, "params");
    if (method == "Runtime.consoleAPICalled") {
      const std::string type = p.value("type", "");
      if (type != "error" && type != "warning" && type != "assert") return;
      std::string loc;
      const json& frames = field(field(p, "stackTrace"), "callFrames");
      if (frames.is_array() && !frames.empty()) {
        const json& f = frames[0];
        loc = where(f.value("url", ""), f.value("lineNumber", json()));
      }
      page.console_errors.push_back((type == "warning" ? "warning: " : "error: ") + console_text(p.value("args", json::array())) + loc);
    } else if (method == "Runtime.exceptionThrown") {
      const json& d = field(p, "exceptionDetails");
      std::string text = d.value("text", "Uncaught");
      if (d.contains("exception")) {
        const json& e = d["exception"];
        std::string what = e.contains("description") ? text_of(e["description"]) : e.contains("value") ? text_of(e["value"]) : "";
        what = what.substr(0, what.find('\n'));  // the stack follows on further lines
        if (!what.empty()) text += " " + what;
      }
      page.console_errors.push_back("error: " + text + where(d.value("url", ""), d.value("lineNumber", json())));
    } else if (method == "Log.entryAdded") {
      const json& e = field(p, "entry");
      const std::string level = e.value("level", "");
      if ((level == "error" || level == "warning") && e.value("source", "") != "console-api")
        page.console_errors.push_back(level + ": " + e.value("text", "") + where(e.value("url", ""), json()));
    } else if (method == "Network.requestWillBeSent") {
      urls[p.value("requestId", "")] = field(p, "request").value("url", "");
    } else if (method == "Network.responseReceived") {
      const json& r = field(p, "response");
      const int status = r.value("status", 0);
      if (status >= 400) page.failed_resources.push_back(r.value("url", "") + ": HTTP " + std::to_string(status));
    } else if (method == "Network.loadingFailed") {
      std::string failure = urls[p.value("requestId", "")] + ": " + p.value("errorText", "");
      if (p.contains("blockedReason")) failure += " (blocked: " + p["blockedReason"].dump() + ")";
      if (p.value("canceled", false)) failure += " (canceled)";
      page.failed_resources.push_back(failure);
    } else if (method == "Page.loadEventFired") {
      loaded = true;
    } else if (method == "Inspector.targetCrashed") {
      crashed = true;
      page.console_errors.push_back("error: the page's renderer crashed");
    }
  };

  std::string failure;
  try {
    Pipe cdp(commands[0], replies[0], deadline);
    const std::string target =
        cdp.call("Target.createTarget", {{"url", "about:blank"}}, "", on_event).at("targetId").get<std::string>();
    const std::string session = cdp.call("Target.attachToTarget", {{"targetId", target}, {"flatten", true}}, "", on_event)
                                    .at("sessionId")
                                    .get<std::string>();
    cdp.call("Emulation.setDeviceMetricsOverride",
             {{"width", options.width}, {"height", options.height}, {"deviceScaleFactor", 1}, {"mobile", false}}, session,
             on_event);
    for (const char* domain : {"Runtime.enable", "Log.enable", "Network.enable", "Page.enable", "Inspector.enable"})
      cdp.call(domain, json::object(), session, on_event);
    const std::string url = file_url(html);
    const json nav = cdp.call("Page.navigate", {{"url", url}}, session, on_event);
    if (const std::string error = nav.value("errorText", ""); !error.empty()) {
      page.failed_resources.push_back(url + ": " + error);
      loaded = true;  // an error page: no load event to wait for
    }
    while (!loaded && !crashed) {
      std::optional<json> m = cdp.next(deadline);
      if (!m) throw std::runtime_error("the page did not finish loading within " + seconds_text(options.timeout_s));
      on_event(*m);
    }
    const auto settle_end = Clock::now() + std::chrono::seconds(5);
    const auto quiet = std::chrono::milliseconds(long(options.settle_s * 1000));
    while (!crashed) {
      std::optional<json> m = cdp.next(std::min(settle_end, Clock::now() + quiet));
      if (!m) break;  // quiet for settle_s, or 5 s passed
      on_event(*m);
    }
    if (crashed) throw std::runtime_error("the page's renderer crashed");
    const json shot = cdp.call("Page.captureScreenshot", {{"format", "png"}}, session, on_event);
    {
      std::ofstream out(screenshot, std::ios::binary | std::ios::trunc);
      const std::string png = base64_decode(shot.value("data", ""));
      out.write(png.data(), std::streamsize(png.size()));
      if (!out) throw std::runtime_error("cannot write " + screenshot.string());
    }
    cdp.send("Browser.close");
  } catch (const std::exception& e) {
    failure = e.what();
  }

  // Chromium exits after Browser.close (within 10 s and the deadline); then, or at once after a
  // failure, its process group is killed: renderers and helpers left behind go too. The leader is
  // waited for without reaping (WNOWAIT), so the group's id cannot be reused before the kill.
  const auto exit_by = failure.empty() ? std::min(deadline, Clock::now() + std::chrono::seconds(10)) : Clock::now();
  siginfo_t info{};
  while (Clock::now() < exit_by) {
    info.si_pid = 0;
    if (waitid(P_PID, id_t(pid), &info, WEXITED | WNOHANG | WNOWAIT) == 0 && info.si_pid == pid) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  if (info.si_pid != pid && failure.empty()) failure = "Chromium did not exit after Browser.close";
  kill(-pid, SIGKILL);
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  close(commands[0]), close(replies[0]);
  page.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  if (!failure.empty()) {
    page.why_not = failure + log_tail(log);
    return page;
  }

  try {
    const Image img = load_image(screenshot);
    for (int c = 0; c < img.channels; ++c) {
      float lo = img.at(0, 0, c), hi = lo;
      for (int y = 0; y < img.height; ++y)
        for (int x = 0; x < img.width; ++x) lo = std::min(lo, img.at(x, y, c)), hi = std::max(hi, img.at(x, y, c));
      page.screenshot_spread = std::max(page.screenshot_spread, double(hi - lo));
    }
    // One 8-bit step near black is 3e-4 in linear light: anything drawn differs by more.
    page.screenshot_blank = page.screenshot_spread < 1e-5;
    page.ran = !img.empty();
    if (!page.ran) page.why_not = "the screenshot is empty: " + screenshot.string();
  } catch (const std::exception& e) {
    page.why_not = std::string("the screenshot cannot be read: ") + e.what();
  }
  return page;
}

}  // namespace btfkit::test
