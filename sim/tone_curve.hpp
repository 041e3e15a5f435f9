#pragma once
// The curve a simulated camera really applies to the values it stores, where that is not the one
// its files declare (SensorConfig::transfer): a camera JPEG's picture style (an S-curve over
// sRGB), a gamma that is not sRGB's, linear values in a file that says sRGB. Real photos carry
// such curves unannounced; rectification must not be biased by them (docs/rectify.md).
#include <string>

namespace btfkit::sim {

struct ToneCurve {
  enum class Kind {
    Declared,  // none of its own: the stored values follow the declared transfer exactly
    Linear,    // stored = linear
    SRGB,      // stored = the sRGB encoding of linear
    Gamma,     // stored = linear^(1/gamma)
    SCurve,    // stored = s(sRGB(linear)), s(y) = y - contrast sin(2 pi y) / (2 pi): a camera's
               // contrast curve, steeper in the mid-tones, flatter in the shadows and highlights
  };
  Kind kind = Kind::Declared;
  double gamma = 2.2;      // Gamma only, in [0.2, 5]
  double contrast = 0.5;   // SCurve only, in [0, 0.9]: slope 1 + contrast at mid-grey (monotone below 1)

  // "declared", "linear", "srgb", "gamma:G", "s-curve" or "s-curve:C"; throws btfkit::Error.
  static ToneCurve parse(const std::string& name);
  std::string name() const;
  void validate() const;  // throws btfkit::Error
  // Linear value in [0, 1] -> the stored (encoded) value in [0, 1]. Declared: the identity.
  double encode(double linear) const;
};

}  // namespace btfkit::sim
