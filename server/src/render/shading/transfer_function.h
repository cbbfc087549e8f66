// Transfer functions for volume rendering and the emission-absorption integral.
//
// The exact function (piecewise linear in x over the window) serves the reference
// renderer; the fast kernels look it up in a 1024-entry table (thesis 4.7.3: a small 1D
// table that stays in cache), which differs from the exact function by at most the change
// of the function over 1/1023 of the window (stated in the benchmark errors).
#pragma once

#include <algorithm>
#include <array>
#include <cmath>

#include "math/fast_exp.h"
#include "math/types.h"
#include "render/scene.h"
#include "render/shading/colormap.h"

namespace rs {

struct TfSample {
  Vec3d rgb{0.0};
  double opacity = 0.0;  // of a slab unitDistance thick
};

// The transfer function at x in [0, 1] (clamped); the default (no points) is the colour map
// with opacity 0.5 x^2.
inline TfSample evalTransferFunction(const TransferFunction& tf, const ColorMap& colormap, double x) {
  x = std::clamp(std::isnan(x) ? 0.0 : x, 0.0, 1.0);
  if (tf.points.empty()) return {colormap.map(x), 0.5 * x * x};
  const auto& p = tf.points;
  if (x <= p.front().x) return {p.front().rgb, p.front().opacity};
  for (size_t i = 1; i < p.size(); ++i)
    if (x <= p[i].x) {
      const double f = (x - p[i - 1].x) / std::max(1e-300, p[i].x - p[i - 1].x);
      return {glm::mix(p[i - 1].rgb, p[i].rgb, f), p[i - 1].opacity + f * (p[i].opacity - p[i - 1].opacity)};
    }
  return {p.back().rgb, p.back().opacity};
}

inline double tfUnitDistance(const TransferFunction& tf, const Box3d& bounds) {
  return tf.unitDistance > 0.0 ? tf.unitDistance : std::max(1e-30, glm::length(bounds.size()) / 32.0);
}

// Extinction coefficient (per world unit) of an opacity over the unit distance. Opacity 1
// is capped at 1 - 1e-6 (the extinction would be infinite).
inline double extinction(double opacity, double unitDistance) {
  return -std::log(1.0 - std::min(opacity, 1.0 - 1e-6)) / unitDistance;
}

// 1 - e^-x for an optical depth x >= 0: the opacity of a slab. Thin slabs (most samples
// and tets) by the series to x^5 (error below x^6 / 720 < 5e-9 for x < 1/8), thicker ones
// by fastExp (relative error < 3e-7).
__attribute__((always_inline)) inline float slabOpacity(float x) {
  if (x < 0.125f) return x * (1.0f - x * (0.5f - x * (1.0f / 6.0f - x * (1.0f / 24.0f - x * (1.0f / 120.0f)))));
  return 1.0f - fastExp(-x);
}

class TransferTable {
 public:
  static constexpr int kSize = 1024;
  struct Entry {
    float r, g, b, sigma;  // straight colour, extinction per world unit
  };
  TransferTable() = default;
  TransferTable(const TransferFunction& tf, const ColorMap& colormap, double unitDistance) {
    for (int i = 0; i < kSize; ++i) {
      const TfSample s = evalTransferFunction(tf, colormap, double(i) / (kSize - 1));
      table_[size_t(i)] = {float(s.rgb.r), float(s.rgb.g), float(s.rgb.b), float(extinction(s.opacity, unitDistance))};
    }
  }
  // The entries as floats: r, g, b, sigma each (for SIMD gathers).
  const float* data() const { return &table_[0].r; }
  // x in [0, 1] (clamped), linear between entries.
  __attribute__((always_inline)) Entry at(float x) const {
    const float u = std::clamp(std::isnan(x) ? 0.0f : x, 0.0f, 1.0f) * float(kSize - 1);
    const int i = std::min(int(u), kSize - 2);
    const float f = u - float(i);
    const Entry& a = table_[size_t(i)];
    const Entry& b = table_[size_t(i + 1)];
    return {a.r + f * (b.r - a.r), a.g + f * (b.g - a.g), a.b + f * (b.b - a.b), a.sigma + f * (b.sigma - a.sigma)};
  }

 private:
  std::array<Entry, kSize> table_{};
};

}  // namespace rs
