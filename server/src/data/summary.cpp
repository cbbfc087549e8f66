#include "data/summary.h"

#include <algorithm>
#include <bitset>
#include <cmath>
#include <memory>

#include "data/scalar_type.h"

namespace rs {
namespace {

struct Binner {
  double lo, scale;
  int bin(double v) const { return std::clamp(int((v - lo) * scale), 0, kHistogramBins - 1); }
};

Binner binner(const ValueRange& r) {
  const double span = r.max - r.min;
  return {r.min, span > 0 ? kHistogramBins / span : 0.0};
}

template <typename T>
void histogramOf(const T* v, uint64_t n, const ValueRange& r, FieldSummary& s) {
  const Binner b = binner(r);
  for (uint64_t i = 0; i < n; ++i) {
    if constexpr (std::is_floating_point_v<T>) {
      if (!std::isfinite(v[i])) continue;
    }
    ++s.histogram[size_t(b.bin(double(v[i])))];
  }
}

template <typename T>
void labelsOf(const T* v, uint64_t n, FieldSummary& s) {
  if constexpr (std::is_floating_point_v<T>) {
    return;  // float fields are not label maps
  } else {
    // Every value of a 16-bit type fits a 65536-bit set (int16 shifted by 32768).
    auto seen = std::make_unique<std::bitset<65536>>();
    constexpr int offset = std::is_signed_v<T> ? 32768 : 0;
    for (uint64_t i = 0; i < n; ++i) seen->set(size_t(int(v[i]) + offset));
    if (seen->count() > kMaxLabelValues) return;
    for (int k = 0; k < 65536; ++k)
      if ((*seen)[size_t(k)]) s.labels.push_back(k - offset);
    s.hasLabels = true;
  }
}

}  // namespace

FieldSummary summarizeGridField(const Volume& volume, const FieldData& field, int previewMax) {
  FieldSummary s;
  s.range = field.range();
  visitScalar(field.type(), [&](auto tag) {
    using T = decltype(tag);
    const T* v = field.as<T>();
    histogramOf(v, field.count(), s.range, s);
    labelsOf(v, field.count(), s);
    if (previewMax <= 0) return;
    std::array<int64_t, 3> f{}, n{};
    for (int a = 0; a < 3; ++a) {
      f[size_t(a)] = (volume.dims[size_t(a)] + previewMax - 1) / previewMax;
      n[size_t(a)] = (volume.dims[size_t(a)] + f[size_t(a)] - 1) / f[size_t(a)];
      s.previewDims[size_t(a)] = int(n[size_t(a)]);
    }
    std::vector<double> sum(size_t(n[0] * n[1] * n[2]), 0.0);
    std::vector<uint32_t> count(sum.size(), 0);
    const int64_t nx = volume.dims[0], ny = volume.dims[1], nz = volume.dims[2];
    for (int64_t z = 0; z < nz; ++z)
      for (int64_t y = 0; y < ny; ++y) {
        const T* row = v + (z * ny + y) * nx;
        const size_t base = size_t(((z / f[2]) * n[1] + y / f[1]) * n[0]);
        for (int64_t x = 0; x < nx; ++x) {
          const double value = double(row[x]);
          if (!std::isfinite(value)) continue;
          sum[base + size_t(x / f[0])] += value;
          ++count[base + size_t(x / f[0])];
        }
      }
    const double span = s.range.max - s.range.min;
    s.preview.resize(sum.size());
    for (size_t i = 0; i < sum.size(); ++i) {
      const double mean = count[i] ? sum[i] / count[i] : s.range.min;
      s.preview[i] = span > 0 ? uint8_t(std::lround(std::clamp(255.0 * (mean - s.range.min) / span, 0.0, 255.0))) : 0;
    }
  });
  return s;
}

FieldSummary summarizeValues(const std::vector<float>& values) {
  FieldSummary s;
  s.range = {std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity(), 0};
  for (float v : values) {
    if (!std::isfinite(v)) {
      ++s.range.nonFinite;
      continue;
    }
    s.range.min = std::min(s.range.min, double(v));
    s.range.max = std::max(s.range.max, double(v));
  }
  if (s.range.valid()) histogramOf(values.data(), values.size(), s.range, s);
  return s;
}

}  // namespace rs
