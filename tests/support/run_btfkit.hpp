#pragma once
// Runs the btfkit command (BTFKIT_BINARY) with a shell command line, capturing its output.
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include "support/temp_dir.hpp"

namespace btfkit::test {

struct CommandResult {
  int code;
  std::string out, err;
};

// `scratch` receives the captured stdout.txt and stderr.txt.
inline CommandResult run_btfkit(const std::string& args, const std::filesystem::path& scratch) {
  const std::filesystem::path out = scratch / "stdout.txt", err = scratch / "stderr.txt";
  const std::string cmd = std::string(BTFKIT_BINARY) + " " + args + " >" + out.string() + " 2>" + err.string();
  const int status = std::system(cmd.c_str());
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, slurp(out), slurp(err)};
}

}  // namespace btfkit::test
