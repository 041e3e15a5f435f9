#include "cli/common_options.hpp"

#include <cctype>
#include <cmath>
#include <cstring>
#include <cstdlib>
#include <sstream>

#include "core/error.hpp"

namespace btfkit::cli {

namespace {

bool non_finite_number(const std::string& text) {
  if (text.empty()) return false;
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  return end == text.c_str() + text.size() && !std::isfinite(v);
}

}  // namespace

double parse_byte_size(const std::string& text, const std::string& option) {
  const Error bad(option + ": '" + text + "' is not a size (such as 8G, 512M, 1.5T or a number of bytes)");
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (end == text.c_str() || !std::isfinite(v) || !(v > 0)) throw bad;
  std::string unit(end);
  for (char& c : unit) c = char(std::toupper(static_cast<unsigned char>(c)));
  for (const char* suffix : {"IB", "B"})
    if (unit.size() > 1 && unit.size() >= std::strlen(suffix) && unit.ends_with(suffix)) {
      unit.resize(unit.size() - std::strlen(suffix));
      break;
    }
  const std::string units = "KMGT";
  if (unit.empty() || unit == "B") return v;
  if (unit.size() != 1 || units.find(unit[0]) == std::string::npos) throw bad;
  return v * std::pow(1024.0, double(units.find(unit[0]) + 1));
}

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
