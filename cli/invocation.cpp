#include "cli/invocation.hpp"

#include <filesystem>

namespace btfkit::cli {
namespace {
std::string& stored() {
  static std::string s;
  return s;
}

std::string quoted(const std::string& a) {
  if (!a.empty() && a.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_-+=.,/:@%") ==
                        std::string::npos)
    return a;
  std::string q = "'";
  for (char c : a) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}
}  // namespace

void set_invocation(int argc, const char* const* argv) {
  std::string s = argc > 0 ? std::filesystem::path(argv[0]).filename().string() : "btfkit";
  for (int i = 1; i < argc; ++i) s += " " + quoted(argv[i]);
  stored() = s;
}

const std::string& invocation() { return stored(); }

}  // namespace btfkit::cli
