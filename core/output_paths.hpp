#pragma once
// Where btfkit may write: an output must not be, or lie inside, one of the command's inputs, and
// cleaning up touches only files of btfkit's own naming.
#include <filesystem>
#include <string>

namespace btfkit {

// The absolute path with symbolic links, "." and ".." resolved (std::filesystem::weakly_canonical:
// the parts that do not exist yet are taken as written), without a trailing '/'.
std::filesystem::path resolved_path(const std::filesystem::path& p);

// True when `inner` is `outer` or lies below it, both resolved as above.
bool path_within(const std::filesystem::path& inner, const std::filesystem::path& outer);

// Throws btfkit::Error "<option> <out> is inside the input <input>: ..." when path_within(out, input).
void refuse_output_inside_input(const std::filesystem::path& out, const std::filesystem::path& input,
                                const std::string& option = "--out");

// Removes the temporary files that core/atomic_file.hpp names (".<stem>.tmp-<pid>-<n><ext>") in
// `dir` (not below it): those of a run that was killed. Returns how many were removed.
int remove_stale_temporaries(const std::filesystem::path& dir);

}  // namespace btfkit
