#pragma once
// The --transfer option, one spelling and one check for every command that reads photos.
#include <string>

#include <CLI/CLI.hpp>

#include "core/error.hpp"
#include "core/image.hpp"

namespace btfkit::cli {

// Adds --transfer to `sub`, stored as text in `value` (default "auto"); parse with parse_transfer.
inline CLI::Option* add_transfer_option(CLI::App* sub, std::string& value) {
  return sub
      ->add_option("--transfer", value,
                   "How the photos encode light: auto (what the file declares, else 8-bit sRGB and 16-bit "
                   "linear; docs/formats.md), srgb, linear, or gamma:G (linear = value^G)")
      ->check([](const std::string& v) {
        try {
          parse_transfer(v);
          return std::string();
        } catch (const Error& e) {
          return std::string(e.what());
        }
      });
}

}  // namespace btfkit::cli
