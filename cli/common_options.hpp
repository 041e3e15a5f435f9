#pragma once
// Options several subcommands share, declared once so their names, ranges and help agree.
#include <string>

#include <CLI/CLI.hpp>

#include "core/parallel.hpp"

namespace btfkit::cli {

// --threads N: 0 (the default) is all cores; more than kMaxThreads is refused.
inline CLI::Option* add_threads_option(CLI::App* app, int& threads, const std::string& what = "Worker threads") {
  return app->add_option("--threads", threads, what + " (default 0: all cores; at most " + std::to_string(kMaxThreads) + ")")
      ->check(CLI::Range(0, kMaxThreads));
}

// A size in bytes: "8G", "512M", "1.5T", "64K" (powers of 1024; "GiB", "GB" and lowercase
// alike) or a plain number of bytes. Throws btfkit::Error naming the option.
double parse_byte_size(const std::string& text, const std::string& option);

// Throws CLI::ValidationError for any value of a parsed option (and of the subcommands chosen)
// that is, or holds in a comma-separated list, "nan" or an infinity: range checks pass NaN.
void refuse_non_finite_numbers(CLI::App& app);

}  // namespace btfkit::cli
