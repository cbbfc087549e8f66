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
#include <vector>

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

// Pre-integrated transfer function (Engel, Kraus and Ertl 2001) for a fixed segment
// length: entry (i, j) holds the premultiplied colour and the opacity of a segment of
// `segment` world units along which the windowed value goes linearly from x_front = i / (N - 1)
// to x_back = j / (N - 1), integrated front to back in double with up to 64 midpoint
// substeps through the 1D table. Rays then take one lookup per pair of consecutive
// samples, so thin features of the transfer function between two samples are not missed
// (the sampled midpoint rule needs a step below the feature's width). Built when the
// transfer function changes (N = 256: 65 536 entries, about 1 MB, a few ms).
class PreintegratedTable {
 public:
  static constexpr int kN = 256;
  struct Entry {
    float r, g, b, a;  // premultiplied colour, opacity
  };
  PreintegratedTable() = default;
  PreintegratedTable(const TransferTable& table, double segment) : table_(size_t(kN) * kN) {
    for (int i = 0; i < kN; ++i)
      for (int j = 0; j < kN; ++j) {
        const double xf = double(i) / (kN - 1), xb = double(j) / (kN - 1);
        const int steps = std::clamp(8 + 2 * std::abs(i - j), 8, 64);
        const double ds = segment / steps;
        double tr = 1.0, r = 0.0, g = 0.0, b = 0.0;
        for (int k = 0; k < steps; ++k) {
          const double x = xf + (xb - xf) * (double(k) + 0.5) / steps;
          const TransferTable::Entry e = table.at(float(x));
          const double alpha = 1.0 - std::exp(-double(e.sigma) * ds);
          r += tr * alpha * e.r;
          g += tr * alpha * e.g;
          b += tr * alpha * e.b;
          tr *= 1.0 - alpha;
        }
        table_[size_t(i) * kN + size_t(j)] = {float(r), float(g), float(b), float(1.0 - tr)};
      }
  }
  static int index(float x) {
    const float u = std::clamp(std::isnan(x) ? 0.0f : x, 0.0f, 1.0f) * float(kN - 1);
    return int(u + 0.5f);
  }
  const Entry& at(float xFront, float xBack) const { return table_[size_t(index(xFront)) * kN + size_t(index(xBack))]; }
  const float* data() const { return &table_[0].r; }
  bool empty() const { return table_.empty(); }

 private:
  std::vector<Entry> table_;
};

}  // namespace rs
