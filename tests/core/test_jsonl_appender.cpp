// The journal's appends are durable one by one: each record is written whole, then fsynced. As in
// test_atomic_file.cpp, durability cannot be seen by reading the file back, so the fsync is
// watched (and made to fail) through the seam in core/atomic_file (file_syscalls()).
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "core/atomic_file.hpp"
#include "core/error.hpp"
#include "core/json_io.hpp"
#include "core/jsonl_appender.hpp"
#include "support/temp_dir.hpp"

namespace fs = std::filesystem;

using btfkit::JsonlAppender;
using btfkit::test::TempDir;

namespace {

// Replaces the seam's fsync while alive.
class FsyncReplaced {
 public:
  explicit FsyncReplaced(std::function<int(int fd)> fsync) : saved_(btfkit::file_syscalls()) {
    btfkit::file_syscalls().fsync = std::move(fsync);
  }
  ~FsyncReplaced() { btfkit::file_syscalls() = saved_; }
  FsyncReplaced(const FsyncReplaced&) = delete;
  FsyncReplaced& operator=(const FsyncReplaced&) = delete;

 private:
  btfkit::FileSyscalls saved_;
};

fs::path path_of(int fd) { return fs::read_symlink("/proc/self/fd/" + std::to_string(fd)); }

std::vector<nlohmann::json> records_in(const fs::path& path) {
  std::vector<nlohmann::json> records;
  // Throws on a line cut short or not JSON: every record read is a whole one.
  btfkit::for_each_jsonl_record(path, [&](long, const nlohmann::json& r) { records.push_back(r); });
  return records;
}

}  // namespace

TEST_CASE("a journal record is written whole before it is fsynced", "[jsonl][durability]") {
  TempDir dir;
  const fs::path path = dir / "journal.jsonl";
  JsonlAppender journal(path);
  struct Fsync {
    fs::path file;
    std::string contents;  // the file's bytes when fsync was called
  };
  std::vector<Fsync> fsyncs;
  const btfkit::FileSyscalls real = btfkit::real_file_syscalls();
  FsyncReplaced watched([&](int fd) {
    fsyncs.push_back({path_of(fd), btfkit::test::slurp(path_of(fd))});
    return real.fsync(fd);
  });
  journal.append({{"frame", 0}});
  journal.append({{"frame", 1}});
  REQUIRE(fsyncs.size() == 2);  // one per record
  CHECK(fsyncs[0].file == fs::canonical(path));
  CHECK(fsyncs[0].contents == "{\"frame\":0}\n");
  CHECK(fsyncs[1].file == fs::canonical(path));
  CHECK(fsyncs[1].contents == "{\"frame\":0}\n{\"frame\":1}\n");
}

TEST_CASE("a journal append whose fsync fails is reported, and the journal keeps whole records", "[jsonl][durability][errors]") {
  TempDir dir;
  const fs::path path = dir / "journal.jsonl";
  JsonlAppender journal(path);
  journal.append({{"frame", 0}});
  {
    FsyncReplaced failing([](int) {
      errno = EIO;
      return -1;
    });
    try {
      journal.append({{"frame", 1}});
      FAIL("expected btfkit::FileError");
    } catch (const btfkit::FileError& e) {
      CHECK(e.file() == path);
      CHECK_THAT(std::string(e.what()), Catch::Matchers::Contains("fsync failed") &&
                                            Catch::Matchers::Contains(std::strerror(EIO)));
    }
  }
  journal.append({{"frame", 2}});  // the appender carries on once fsync works again
  // The record whose fsync failed was written whole (its write succeeded; only its durability is
  // unknown, and the caller was told), so it reads back as a record like the others.
  const std::vector<nlohmann::json> records = records_in(path);
  REQUIRE(records.size() == 3);
  for (int k = 0; k < 3; ++k) CHECK(records[size_t(k)] == nlohmann::json{{"frame", k}});
}
