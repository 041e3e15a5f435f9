#include "sim/tone_curve.hpp"

#include <cmath>
#include <cstdio>

#include "core/error.hpp"

namespace btfkit::sim {
namespace {

double srgb_encode(double v) { return v <= 0.0031308 ? 12.92 * v : 1.055 * std::pow(v, 1 / 2.4) - 0.055; }

// The number after "prefix:" in `name`, or nothing when `name` is exactly `prefix`.
bool number_after(const std::string& name, const std::string& prefix, double& value) {
  if (name == prefix) return true;
  if (name.rfind(prefix + ":", 0) != 0) return false;
  const std::string rest = name.substr(prefix.size() + 1);
  size_t used = 0;
  try {
    value = std::stod(rest, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used == 0 || used != rest.size()) throw Error("tone curve '" + name + "': '" + rest + "' is not a number");
  return true;
}

}  // namespace

ToneCurve ToneCurve::parse(const std::string& name) {
  ToneCurve c;
  if (name == "declared") c.kind = Kind::Declared;
  else if (name == "linear") c.kind = Kind::Linear;
  else if (name == "srgb") c.kind = Kind::SRGB;
  else if (name.rfind("gamma:", 0) == 0 && number_after(name, "gamma", c.gamma)) c.kind = Kind::Gamma;
  else if (number_after(name, "s-curve", c.contrast)) c.kind = Kind::SCurve;
  else throw Error("unknown tone curve '" + name + "' (declared, linear, srgb, gamma:G or s-curve[:C])");
  c.validate();
  return c;
}

std::string ToneCurve::name() const {
  char buf[48];
  switch (kind) {
    case Kind::Declared: return "declared";
    case Kind::Linear: return "linear";
    case Kind::SRGB: return "srgb";
    case Kind::Gamma: std::snprintf(buf, sizeof buf, "gamma:%g", gamma); return buf;
    case Kind::SCurve: std::snprintf(buf, sizeof buf, "s-curve:%g", contrast); return buf;
  }
  return "declared";
}

void ToneCurve::validate() const {
  if (kind == Kind::Gamma && !(gamma >= 0.2 && gamma <= 5))
    throw Error("tone curve: gamma must be in [0.2, 5], not " + std::to_string(gamma));
  if (kind == Kind::SCurve && !(contrast >= 0 && contrast <= 0.9))
    throw Error("tone curve: s-curve contrast must be in [0, 0.9], not " + std::to_string(contrast));
}

double ToneCurve::encode(double v) const {
  constexpr double two_pi = 6.283185307179586;
  switch (kind) {
    case Kind::Declared:
    case Kind::Linear: return v;
    case Kind::SRGB: return srgb_encode(v);
    case Kind::Gamma: return std::pow(v, 1 / gamma);
    case Kind::SCurve: {
      const double y = srgb_encode(v);
      return y - contrast * std::sin(two_pi * y) / two_pi;
    }
  }
  return v;
}

}  // namespace btfkit::sim
