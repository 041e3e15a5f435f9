#pragma once
// The command line btfkit was run with, for the files it writes to say how they were made (a
// model's metadata, a rendering's render.json, the report's captions).
#include <string>

namespace btfkit::cli {

void set_invocation(int argc, const char* const* argv);  // main() calls it first
// "btfkit build demo/rectified --out demo/model.btfm", arguments shell-quoted where needed.
const std::string& invocation();

}  // namespace btfkit::cli
