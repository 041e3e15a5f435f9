#include "cli/common_options.hpp"

#include <cmath>
#include <cstdlib>
#include <sstream>

namespace btfkit::cli {

namespace {

bool non_finite_number(const std::string& text) {
  if (text.empty()) return false;
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  return end == text.c_str() + text.size() && !std::isfinite(v);
}

}  // namespace

void refuse_non_finite_numbers(CLI::App& app) {
  for (const CLI::Option* opt : app.get_options())
    for (const std::string& value : opt->results()) {
      std::stringstream parts(value);
      for (std::string part; std::getline(parts, part, ',');)
        if (non_finite_number(part))
          throw CLI::ValidationError(opt->get_name(), "'" + value + "' is not a finite number");
    }
  for (CLI::App* sub : app.get_subcommands()) refuse_non_finite_numbers(*sub);
}

}  // namespace btfkit::cli
