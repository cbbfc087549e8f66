// Colour maps for scalar values in [0, 1]: piecewise linear in RGB between control points.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "math/types.h"

namespace rs {

class ColorMap {
 public:
  struct Stop {
    double x;
    Vec3d rgb;
  };
  explicit ColorMap(std::vector<Stop> stops);
  // Presets: "grayscale", "viridis", "bone", "coolwarm".
  static std::optional<ColorMap> preset(const std::string& name);
  static constexpr const char* kPresetNames = "grayscale, viridis, bone, coolwarm";

  Vec3d map(double x) const;  // x clamped to [0, 1]; NaN maps to black

 private:
  std::vector<Stop> stops_;
};

// A distinct, stable colour per label (golden-ratio hues), for label fields.
Vec3f labelColor(int64_t label);

}  // namespace rs
