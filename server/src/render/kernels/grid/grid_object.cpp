#include "render/kernels/grid/grid_object.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "render/shading/colormap.h"
#include "util/error.h"

namespace rs {

AccelKind resolveGridAccel(const ObjectDesc& desc) {
  if (desc.accel != AccelKind::kAuto) return desc.accel;
  if (!desc.labels.empty()) return AccelKind::kBitmask;
  return renderModeInfo(desc.mode).gridTree;
}

uint64_t gridTreeBytesEstimate(const Volume& v, const ObjectDesc& o) {
  const FieldData& f = v.fieldStep(o.field, o.timeStep);
  switch (resolveGridAccel(o)) {
    case AccelKind::kNone: return 0;
    case AccelKind::kMaxOpt: return f.bytes() / 2;
    case AccelKind::kMinMaxOpt: return f.bytes();
    case AccelKind::kMinMax: return 2 * f.bytes();
    case AccelKind::kBitmask: return 4 * uint64_t(v.cellCount());
    case AccelKind::kBit: return uint64_t(v.pointCount()) / 4;
    default: return f.bytes();
  }
}

Box3d gridObjectBounds(const Volume& volume, const ObjectDesc& desc) {
  Box3d b = volume.bounds();
  if (desc.clipBox) b = b.intersect(*desc.clipBox);
  return b;
}

void valueWindow(const ValueRange& range, const ObjectDesc& desc, double& lo, double& hi) {
  lo = desc.windowLo.value_or(range.valid() ? range.min : 0.0);
  hi = desc.windowHi.value_or(range.valid() ? range.max : 1.0);
}

namespace {

// Otsu's cut of a 256-bin histogram over [lo, hi]: the upper edge of the last background bin.
double otsuOfBins(const std::array<uint64_t, 256>& bins, double lo, double hi) {
  double total = 0.0, sumAll = 0.0;
  for (int b = 0; b < 256; ++b) total += double(bins[size_t(b)]), sumAll += double(b) * double(bins[size_t(b)]);
  double w0 = 0.0, sum0 = 0.0, best = -1.0;
  int cut = 0;
  for (int b = 0; b < 255; ++b) {
    w0 += double(bins[size_t(b)]);
    sum0 += double(b) * double(bins[size_t(b)]);
    const double w1 = total - w0;
    if (w0 <= 0.0 || w1 <= 0.0) continue;
    const double m0 = sum0 / w0, m1 = (sumAll - sum0) / w1;
    const double between = w0 * w1 * (m0 - m1) * (m0 - m1);
    if (between > best) best = between, cut = b;
  }
  return lo + (double(cut) + 1.0) * (hi - lo) / 256.0;
}

TransferFunction defaultFromThreshold(double threshold, double lo, double hi, const ObjectDesc& desc) {
  const ColorMap cm = objectColorMap(desc);
  const double x0 = std::clamp((threshold - lo) / (hi - lo), 0.0, 0.99);
  TransferFunction tf;
  tf.unitDistance = desc.volume.transferFunction.unitDistance;
  tf.points.push_back({0.0, cm.map(0.0), 0.0});
  for (int k = 0; k <= 8; ++k) {
    const double x = x0 + (1.0 - x0) * k / 8.0;
    tf.points.push_back({x, cm.map(x), 0.5 * k / 8.0});
  }
  return tf;
}

}  // namespace

double otsuThreshold(const FieldData& field, double lo, double hi) {
  std::array<uint64_t, 256> bins{};
  const double scale = hi > lo ? 256.0 / (hi - lo) : 0.0;
  visitScalar(field.type(), [&](auto tag) {
    using T = decltype(tag);
    const T* v = field.as<T>();
    for (uint64_t i = 0, n = field.count(); i < n; ++i) {
      const double x = double(v[i]);
      if (!std::isfinite(x)) continue;
      ++bins[size_t(std::clamp(int((x - lo) * scale), 0, 255))];
    }
  });
  return otsuOfBins(bins, lo, hi);
}

TransferFunction defaultGridTransferFunction(const FieldData& field, const ObjectDesc& desc) {
  double lo, hi;
  valueWindow(field.range(), desc, lo, hi);
  if (!(hi > lo)) hi = lo + 1.0;
  return defaultFromThreshold(otsuThreshold(field, lo, hi), lo, hi, desc);
}

TransferFunction defaultGridTransferFunction(const ValueRange& range,
                                             const std::vector<std::pair<double, uint64_t>>& histogram,
                                             const ObjectDesc& desc) {
  double lo, hi;
  valueWindow(range, desc, lo, hi);
  if (!(hi > lo)) hi = lo + 1.0;
  std::array<uint64_t, 256> bins{};
  const double scale = 256.0 / (hi - lo);
  for (const auto& [value, count] : histogram) bins[size_t(std::clamp(int((value - lo) * scale), 0, 255))] += count;
  return defaultFromThreshold(otsuOfBins(bins, lo, hi), lo, hi, desc);
}

const FieldData& checkLabelData(const Volume& volume, const Volume& labels, const ObjectDesc& desc) {
  for (int a = 0; a < 3; ++a) {
    if (labels.dims[size_t(a)] != volume.dims[size_t(a)])
      throw errorf("label_data '", labels.source, "' has ", labels.dims[0], " x ", labels.dims[1], " x ", labels.dims[2],
                   " points, the data ", volume.dims[0], " x ", volume.dims[1], " x ", volume.dims[2],
                   ": labels need the same grid");
    const auto& p = volume.planes[size_t(a)];
    const auto& q = labels.planes[size_t(a)];
    const double tol = 1e-6 * std::max(1.0, std::abs(p.back() - p.front()));
    for (size_t i = 0; i < p.size(); ++i)
      if (!(std::abs(p[i] - q[i]) <= tol))
        throw errorf("label_data '", labels.source, "': its grid planes differ from the data's along ", "xyz"[a],
                     " (", q[i], " vs ", p[i], " at index ", i, "): labels need the same grid");
  }
  if (labels.fields.empty()) throw errorf("label_data '", labels.source, "' has no field");
  const auto& steps = labels.fields.front().steps;
  const int step = desc.timeStep < int(steps.size()) ? desc.timeStep : 0;
  const FieldData& f = labels.fieldStep("", step);
  if (f.type() == ScalarType::kFloat32)
    throw errorf("label_data '", labels.source, "': labels must be an integer field, not float32");
  return f;
}

}  // namespace rs
