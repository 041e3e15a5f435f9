// btfkit capture on the simulated rig, killed with SIGKILL at random points and resumed: every
// planned frame ends up stored exactly once, valid, and equal to an uninterrupted run's.
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <map>
#include <random>
#include <set>
#include <thread>
#include <tuple>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "support/temp_dir.hpp"

extern char** environ;
namespace fs = std::filesystem;
using Catch::Matchers::Contains;

namespace {

// Starts btfkit with `args`, output to files in `dir`; returns the pid.
pid_t spawn(const std::vector<std::string>& args, const fs::path& dir) {
  std::vector<std::string> all = {BTFKIT_BINARY};
  all.insert(all.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : all) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t io;
  posix_spawn_file_actions_init(&io);
  posix_spawn_file_actions_addopen(&io, 1, (dir / "out.txt").c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&io, 2, (dir / "err.txt").c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  pid_t pid = 0;
  REQUIRE(posix_spawn(&pid, BTFKIT_BINARY, &io, nullptr, argv.data(), environ) == 0);
  posix_spawn_file_actions_destroy(&io);
  return pid;
}

int wait_exit(pid_t pid) {
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -WTERMSIG(status);
}

std::map<long, std::string> journal(const fs::path& session) {
  std::map<long, std::string> frames;
  std::ifstream in(session / "journal.jsonl");
  std::string line;
  while (std::getline(in, line)) {
    const auto j = nlohmann::json::parse(line);
    const long f = j["frame"];
    INFO("frame " << f);
    CHECK(frames.count(f) == 0);  // exactly once
    frames[f] = j["sha256"];
  }
  return frames;
}

const char* kRig = R"({"name": "kill test", "sim": {
  "camera": {"width": 320, "height": 240, "supersampling": 2},
  "views": {"count": 3, "theta_max_deg": 50}, "lights": {"count": 5, "theta_max_deg": 60},
  "truth": {"texels_per_mm": 2, "supersampling": 1}, "material": {"name": "cloth", "spacing_mm": 0.1},
  "shadow_spacing_mm": 0.2}})";

}  // namespace

TEST_CASE("capture killed with SIGKILL at random points and resumed: every frame once, valid, as if never killed", "[cli][capture]") {
  btfkit::test::TempDir dir("cli-kill");
  std::ofstream(dir / "rig.json") << kRig;
  const std::string rig = (dir / "rig.json").string(), s = (dir / "s").string(), clean = (dir / "clean").string();
  // The uninterrupted run: its time sets the range of kill points.
  const auto t0 = std::chrono::steady_clock::now();
  REQUIRE(wait_exit(spawn({"capture", "--rig", rig, "--out", clean, "-q"}, dir.path)) == 0);
  const double full_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const auto reference = journal(clean);
  REQUIRE(reference.size() == 15);

  std::mt19937 random(20261214);
  std::uniform_real_distribution<double> when(0.05, 0.95);
  int killed = 0;
  for (int round = 0; round < 5; ++round) {
    // --resume every time, the first included: it starts a session that is not there yet.
    const pid_t pid = spawn({"capture", "--rig", rig, "--out", s, "-q", "--resume"}, dir.path);
    std::this_thread::sleep_for(std::chrono::duration<double>(when(random) * full_s));
    killed += kill(pid, SIGKILL) == 0;
    const int code = wait_exit(pid);
    INFO("round " << round << ": " << btfkit::test::slurp(dir / "err.txt"));
    CHECK((code == -SIGKILL || code == 0));
  }
  CHECK(killed >= 3);
  REQUIRE(wait_exit(spawn({"capture", "--rig", rig, "--out", s, "--resume", "--json"}, dir.path)) == 0);
  const auto summary = nlohmann::json::parse(btfkit::test::slurp(dir / "out.txt"));
  CHECK(summary["lights_off_at_end"] == true);
  CHECK(summary["captured"].get<long>() + summary["already_present"].get<long>() == 15);
  CHECK(journal(dir / "s") == reference);  // each frame once, and the same bytes as never killed
  REQUIRE(wait_exit(spawn({"info", "--verify", s}, dir.path)) == 0);  // every checksum
}

TEST_CASE("capture, devices and dome: errors are one line and write nothing", "[cli][capture]") {
  btfkit::test::TempDir dir("cli-capture-bad");
  auto run = [&](std::vector<std::string> args) {
    const int code = wait_exit(spawn(args, dir.path));
    return std::pair{code, btfkit::test::slurp(dir / "err.txt")};
  };
  std::ofstream(dir / "typo.json") << R"({"sim": {}, "plan": {"exposures": [1000]}})";
  auto [code, err] = run({"capture", "--rig", (dir / "typo.json").string(), "--out", (dir / "s").string()});
  CHECK(code == 1);
  CHECK_THAT(err, Contains("btfkit: error: ") && Contains("typo.json") && Contains("unknown field 'exposures'"));
  CHECK_FALSE(fs::exists(dir / "s"));
  std::ofstream(dir / "sim.json") << kRig;
  std::ofstream(dir / "other.json") << R"({"sim": {"camera": {"width": 320, "height": 240, "supersampling": 1},
    "views": {"count": 1, "theta_max_deg": 30}, "lights": {"count": 2, "theta_max_deg": 40}, "truth": {"texels_per_mm": 1}}})";
  std::tie(code, err) = run({"capture", "--rig", (dir / "other.json").string(), "--out", (dir / "o").string(), "--resume", "-q"});
  CHECK(code == 0);  // --resume where nothing was started starts it
  std::tie(code, err) = run({"capture", "--rig", (dir / "sim.json").string(), "--out", (dir / "o").string(), "--resume"});
  CHECK(code == 1);
  CHECK_THAT(err, Contains("was planned differently"));
  std::tie(code, err) = run({"dome", "off", "--rig", (dir / "sim.json").string()});
  CHECK(code == 1);
  CHECK_THAT(err, Contains("a simulated rig has no dome lines"));
  // A real rig whose GPIO chip is missing names the chip. The example rig is pointed at a chip no
  // machine has, so that on one with /dev/gpiochip0 no test switches real lines (tests touch
  // hardware only when an environment variable names the device: tests/support/hardware_skip.hpp).
  const fs::path rigs = fs::path(BTFKIT_SOURCE_DIR) / "examples" / "rigs";
  auto real_rig = nlohmann::json::parse(std::ifstream(rigs / "uvc-gpio-dome.json"));
  const std::string no_chip = "btfkit-test-no-such-gpiochip";
  real_rig["dome"]["gpio"]["chip"] = no_chip;
  real_rig["turntable"]["gpio"]["chip"] = no_chip;
  real_rig["cameras"][0]["model_file"] = (rigs / "uvc-camera.json").string();
  real_rig["dome"]["lp_file"] = (rigs / "dome8.lp").string();
  real_rig["board_file"] = (rigs / "board.json").string();
  std::ofstream(dir / "real.json") << real_rig.dump(2);
  std::tie(code, err) = run({"dome", "test", "--rig", (dir / "real.json").string()});
  CHECK(code == 1);
  CHECK_THAT(err, Contains("GPIO chip \"" + no_chip + "\""));
  std::tie(code, err) = run({"devices", "--json"});
  CHECK(code == 0);
  const auto j = nlohmann::json::parse(btfkit::test::slurp(dir / "out.txt"));
  CHECK(j["v4l2"].is_array());
  CHECK(j["gpio"].is_array());
}
