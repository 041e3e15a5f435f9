// Crash-safe writing. Its point is durability, which no test can watch by reading files back:
// a reader sees the right bytes whether or not anything was fsynced. So the system calls are
// observed through the seam in core/atomic_file (file_syscalls()): the order "data written, the
// temporary fsynced with all of it, renamed over the final name, the directory fsynced" is
// checked call by call, and a failing fsync is injected. What is not checked: that the kernel
// and the file system honour fsync (a power cut cannot be simulated here).
#include <unistd.h>

#include <cerrno>

#include <algorithm>
#include <atomic>
#include <catch2/catch.hpp>
#include <cstring>
#include <functional>
#include <filesystem>
#include <fstream>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/atomic_file.hpp"
#include "core/error.hpp"
#include "support/temp_dir.hpp"

namespace fs = std::filesystem;

using btfkit::test::TempDir;

namespace {

void write_plain(const fs::path& path, const std::string& contents) {
  std::ofstream(path, std::ios::binary) << contents;
}

}  // namespace

TEST_CASE("temporary_sibling keeps directory and extension", "[atomic_file]") {
  const std::string pid = std::to_string(::getpid());
  auto check = [&](const fs::path& final_path, const std::string& dir, const std::string& stem,
                   const std::string& ext) {
    const fs::path tmp = btfkit::temporary_sibling(final_path);
    CHECK(tmp.parent_path() == fs::path(dir));
    const std::string name = tmp.filename().string();
    INFO(name);
    CHECK(name.rfind("." + stem + ".tmp-" + pid + "-", 0) == 0);
    if (!ext.empty()) CHECK(tmp.extension() == ext);
  };
  check("dir/name.png", "dir", "name", ".png");
  check("/a/b/model.tar.gz", "/a/b", "model.tar", ".gz");
  check("journal", "", "journal", "");
  // Two writers of one path in one process never share a temporary.
  CHECK(btfkit::temporary_sibling("dir/x.png") != btfkit::temporary_sibling("dir/x.png"));
}

TEST_CASE("write_file_atomically writes the whole file and leaves no temporary", "[atomic_file]") {
  TempDir dir;
  const fs::path target = dir / "session.json";
  btfkit::write_file_atomically(target, "{\"version\": 1}\n");
  CHECK(btfkit::read_file(target) == "{\"version\": 1}\n");
  CHECK(dir.entries() == std::vector<std::string>{"session.json"});

  SECTION("replaces an existing file") {
    const std::string big(3 << 20, 'x');  // several write() calls' worth
    btfkit::write_file_atomically(target, big);
    CHECK(btfkit::read_file(target) == big);
    CHECK(dir.entries() == std::vector<std::string>{"session.json"});
  }
  SECTION("an empty file is still a file") {
    btfkit::write_file_atomically(target, "");
    CHECK(fs::exists(target));
    CHECK(fs::file_size(target) == 0);
  }
}

TEST_CASE("write_atomically hands the writer a sibling with the same extension", "[atomic_file]") {
  TempDir dir;
  const fs::path target = dir / "image.png";
  fs::path seen;
  btfkit::write_atomically(target, [&](const fs::path& tmp) {
    seen = tmp;
    CHECK_FALSE(fs::exists(target));  // nothing visible under the final name yet
    write_plain(tmp, "pixels");
  });
  CHECK(seen.parent_path() == target.parent_path());
  CHECK(seen.extension() == ".png");
  CHECK(btfkit::read_file(target) == "pixels");
  CHECK(dir.entries() == std::vector<std::string>{"image.png"});
}

TEST_CASE("a failing writer leaves the previous file and no temporary", "[atomic_file]") {
  TempDir dir;
  const fs::path target = dir / "model.bin";
  write_plain(target, "previous");

  SECTION("writer throws after writing part of the file") {
    CHECK_THROWS_WITH(btfkit::write_atomically(target,
                                               [](const fs::path& tmp) {
                                                 write_plain(tmp, "half-writ");
                                                 throw std::runtime_error("disk on fire");
                                               }),
                      "disk on fire");
  }
  SECTION("writer throws before creating anything") {
    CHECK_THROWS_AS(btfkit::write_atomically(target, [](const fs::path&) { throw std::logic_error("nope"); }),
                    std::logic_error);
  }
  SECTION("writer returns without producing the file") {
    CHECK_THROWS_AS(btfkit::write_atomically(target, [](const fs::path&) {}), btfkit::FileError);
  }
  CHECK(btfkit::read_file(target) == "previous");
  CHECK(dir.entries() == std::vector<std::string>{"model.bin"});
}

TEST_CASE("atomic writing reports file errors with the path", "[atomic_file][errors]") {
  TempDir dir;
  const fs::path target = dir / "no-such-dir" / "out.txt";
  try {
    btfkit::write_file_atomically(target, "x");
    FAIL("expected btfkit::FileError");
  } catch (const btfkit::FileError& e) {
    CHECK_THAT(std::string(e.what()), Catch::Matchers::Contains("no-such-dir"));
    CHECK_THAT(std::string(e.what()), Catch::Matchers::Contains("No such file or directory"));
  }
  CHECK_THROWS_AS(btfkit::fsync_path(dir / "missing"), btfkit::FileError);
  CHECK_NOTHROW(btfkit::fsync_path(dir.path));  // directories can be fsynced too

  const fs::path missing = dir / "missing.txt";
  try {
    btfkit::read_file(missing);
    FAIL("expected btfkit::FileError");
  } catch (const btfkit::FileError& e) {
    CHECK(e.file() == missing);
    CHECK_THAT(std::string(e.what()), Catch::Matchers::Contains(missing.string()));
  }
  CHECK_THROWS_AS(btfkit::read_file(dir.path), btfkit::FileError);  // a directory is not a file
}

namespace {

// One system call as the seam saw it: which, on what (descriptors resolved through
// /proc/self/fd), and for an fsync of a file, what that file held at the time.
struct Call {
  std::string name;
  fs::path path, to;     // rename: from and to
  std::string contents;  // fsync of a regular file: its bytes then
  bool is_directory = false;
  bool final_existed = false;  // whether the final name existed at the time
};

Call call(std::string name, fs::path path, bool final_existed, fs::path to = {}) {
  Call c;
  c.name = std::move(name);
  c.path = std::move(path);
  c.to = std::move(to);
  c.final_existed = final_existed;
  return c;
}

fs::path path_of(int fd) { return fs::read_symlink("/proc/self/fd/" + std::to_string(fd)); }

// Replaces the calls with recording wrappers around the real ones while alive. `fail_fsync`
// decides, from the path, whether an fsync fails with EIO instead (not calling the real one).
class RecordedSyscalls {
 public:
  explicit RecordedSyscalls(fs::path final_path, std::function<bool(const fs::path&)> fail_fsync = {})
      : saved_(btfkit::file_syscalls()), final_(std::move(final_path)) {
    const btfkit::FileSyscalls real = btfkit::real_file_syscalls();
    btfkit::file_syscalls() = {
        .write = [this, real](int fd, const void* data, std::size_t size) {
          calls.push_back(call("write", path_of(fd), fs::exists(final_)));
          return real.write(fd, data, size);
        },
        .fsync = [this, real, fail_fsync](int fd) {
          Call c = call("fsync", path_of(fd), fs::exists(final_));
          c.is_directory = fs::is_directory(c.path);
          if (!c.is_directory) c.contents = btfkit::test::slurp(c.path);
          const bool fail = fail_fsync && fail_fsync(c.path);
          calls.push_back(std::move(c));
          if (fail) {
            errno = EIO;
            return -1;
          }
          return real.fsync(fd);
        },
        .rename = [this, real](const char* from, const char* to) {
          calls.push_back(call("rename", from, fs::exists(final_), to));
          return real.rename(from, to);
        }};
  }
  ~RecordedSyscalls() { btfkit::file_syscalls() = saved_; }
  RecordedSyscalls(const RecordedSyscalls&) = delete;
  RecordedSyscalls& operator=(const RecordedSyscalls&) = delete;

  std::vector<std::string> names() const {
    std::vector<std::string> n;
    for (const Call& c : calls) n.push_back(c.name);
    return n;
  }

  std::vector<Call> calls;

 private:
  btfkit::FileSyscalls saved_;
  fs::path final_;
};

// The temporary's name as /proc/self/fd shows it (the directory resolved, the name as given).
fs::path resolved(const fs::path& p) { return fs::canonical(p.parent_path()) / p.filename(); }

}  // namespace

TEST_CASE("write_file_atomically: written, fsynced with all of it, renamed, then the directory fsynced", "[atomic_file][durability]") {
  TempDir dir;
  const fs::path target = dir / "session.json";
  write_plain(target, "previous");
  const std::string contents = "{\"version\": 2}\n";
  std::vector<Call> calls;
  {
    RecordedSyscalls rec(target);
    btfkit::write_file_atomically(target, contents);
    calls = rec.calls;
    CHECK(rec.names() == std::vector<std::string>{"write", "fsync", "rename", "fsync"});
  }
  REQUIRE(calls.size() == 4);
  const fs::path tmp = calls[0].path;
  CHECK(tmp.parent_path() == fs::canonical(dir.path));
  CHECK(tmp.filename() != target.filename());  // the data goes to a temporary, not the final name
  // The temporary is fsynced holding every byte, before the final name points at it.
  CHECK(calls[1].path == tmp);
  CHECK_FALSE(calls[1].is_directory);
  CHECK(calls[1].contents == contents);
  // Then renamed over the final name (which still held the previous file until then).
  CHECK(resolved(calls[2].path) == tmp);
  CHECK(resolved(calls[2].to) == resolved(target));
  // Then the directory that holds the name, making the rename durable.
  CHECK(calls[3].path == fs::canonical(dir.path));
  CHECK(calls[3].is_directory);
  CHECK(btfkit::read_file(target) == contents);
  CHECK(dir.entries() == std::vector<std::string>{"session.json"});
}

TEST_CASE("write_atomically: the writer's file is fsynced before the rename, the directory after", "[atomic_file][durability]") {
  TempDir dir;
  const fs::path target = dir / "image.png";
  RecordedSyscalls rec(target);
  fs::path written;
  btfkit::write_atomically(target, [&](const fs::path& tmp) {
    rec.calls.push_back(call("writer", resolved(tmp), fs::exists(target)));
    write_plain(tmp, "pixels");
    written = tmp;
  });
  REQUIRE(rec.names() == std::vector<std::string>{"writer", "fsync", "rename", "fsync"});
  CHECK(rec.calls[1].path == resolved(written));
  CHECK(rec.calls[1].contents == "pixels");
  CHECK_FALSE(rec.calls[1].final_existed);  // nothing under the final name before the rename
  CHECK(resolved(rec.calls[2].path) == resolved(written));
  CHECK(resolved(rec.calls[2].to) == resolved(target));
  CHECK(rec.calls[3].path == fs::canonical(dir.path));
  CHECK(rec.calls[3].final_existed);
  CHECK(btfkit::read_file(target) == "pixels");
}

TEST_CASE("a temporary that cannot be fsynced is never renamed into place", "[atomic_file][durability][errors]") {
  TempDir dir;
  const fs::path target = dir / "model.bin";
  write_plain(target, "previous");
  RecordedSyscalls rec(target, [](const fs::path& p) { return !fs::is_directory(p); });
  try {
    btfkit::write_file_atomically(target, "new contents");
    FAIL("expected btfkit::FileError");
  } catch (const btfkit::FileError& e) {
    CHECK(e.file() == target);  // named as the file being written, not its temporary
    CHECK_THAT(std::string(e.what()), Catch::Matchers::Contains("cannot fsync") &&
                                          Catch::Matchers::Contains(std::strerror(EIO)));
  }
  CHECK(rec.names() == std::vector<std::string>{"write", "fsync"});  // no rename, no directory fsync
  CHECK(btfkit::read_file(target) == "previous");
  CHECK(dir.entries() == std::vector<std::string>{"model.bin"});
}

TEST_CASE("a directory fsync that fails is reported, one the file system cannot do is not", "[atomic_file][durability][errors]") {
  TempDir dir;
  const fs::path target = dir / "a.txt";
  {
    RecordedSyscalls rec(target, [](const fs::path& p) { return fs::is_directory(p); });
    CHECK_THROWS_AS(btfkit::write_file_atomically(target, "x"), btfkit::FileError);
    CHECK(rec.names() == std::vector<std::string>{"write", "fsync", "rename", "fsync"});
    CHECK(rec.calls[3].is_directory);
  }
  // EINVAL from a directory: nothing more to flush, not an error.
  const btfkit::FileSyscalls saved = btfkit::file_syscalls();
  const btfkit::FileSyscalls real = btfkit::real_file_syscalls();
  int directory_fsyncs = 0;
  btfkit::file_syscalls().fsync = [&](int fd) {
    if (!fs::is_directory(path_of(fd))) return real.fsync(fd);
    ++directory_fsyncs;
    errno = EINVAL;
    return -1;
  };
  CHECK_NOTHROW(btfkit::write_file_atomically(target, "y"));
  btfkit::file_syscalls() = saved;
  CHECK(directory_fsyncs == 1);
  CHECK(btfkit::read_file(target) == "y");
}
