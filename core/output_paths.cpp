#include "core/output_paths.hpp"

#include <algorithm>
#include <system_error>

#include "core/error.hpp"

namespace btfkit {
namespace fs = std::filesystem;

fs::path resolved_path(const fs::path& p) {
  std::error_code ec;
  fs::path r = fs::weakly_canonical(fs::absolute(p, ec), ec);
  if (ec) r = fs::absolute(p).lexically_normal();
  // "dir/" and "dir" are the same place.
  if (!r.has_filename() && r.has_parent_path()) r = r.parent_path();
  return r;
}

bool path_within(const fs::path& inner, const fs::path& outer) {
  const fs::path in = resolved_path(inner), out = resolved_path(outer);
  auto [a, b] = std::mismatch(out.begin(), out.end(), in.begin(), in.end());
  return a == out.end();
}

void refuse_output_inside_input(const fs::path& out, const fs::path& input, const std::string& option) {
  if (path_within(out, input))
    throw Error(option + " " + out.string() + (resolved_path(out) == resolved_path(input) ? " is" : " lies inside") +
                " the input " + input.string() + ": btfkit never writes into what it reads; choose another place");
}

int remove_stale_temporaries(const fs::path& dir) {
  int removed = 0;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string n = e.path().filename().string();
    if (n.starts_with(".") && n.find(".tmp-") != std::string::npos && e.is_regular_file(ec))
      removed += fs::remove(e.path(), ec) ? 1 : 0;
  }
  return removed;
}

}  // namespace btfkit
