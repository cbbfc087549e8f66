#include "data/pyramid.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <tbb/parallel_for.h>

#include "util/error.h"

namespace rs {

const char* pyramidFilterName(PyramidFilter f) { return f == PyramidFilter::kMax ? "max" : "average"; }

namespace {

template <typename T>
T toScalar(double v) {
  if constexpr (std::is_floating_point_v<T>) {
    return T(v);
  } else {
    const double lo = double(std::numeric_limits<T>::lowest()), hi = double(std::numeric_limits<T>::max());
    return T(std::clamp(std::round(v), lo, hi));
  }
}

}  // namespace

std::shared_ptr<Volume> downsampleVolume(const Volume& v, const std::string& fieldName, int step,
                                         PyramidFilter filter) {
  const Field& field = v.field(fieldName);
  const FieldData& src = v.fieldStep(fieldName, step);
  auto out = std::make_shared<Volume>();
  out->source = v.source;
  out->unit = v.unit;
  std::array<int64_t, 3> m{};
  for (int a = 0; a < 3; ++a) {
    const int64_t n = v.dims[size_t(a)];
    m[size_t(a)] = coarserPoints(n);
    out->dims[size_t(a)] = m[size_t(a)];
    out->planes[size_t(a)].resize(size_t(m[size_t(a)]));
    for (int64_t j = 0; j < m[size_t(a)]; ++j)
      out->planes[size_t(a)][size_t(j)] = v.planes[size_t(a)][size_t(pyramidFineIndex(j, m[size_t(a)], n))];
  }
  out->notes.push_back(std::string("pyramid level (") + pyramidFilterName(filter) + " of 3 x 3 x 3 fine points)");
  FieldData dst = FieldData::allocate(src.type(), uint64_t(out->pointCount()));
  const int64_t nx = v.dims[0], ny = v.dims[1], nz = v.dims[2], nxy = nx * ny;
  visitScalar(src.type(), [&](auto tag) {
    using T = decltype(tag);
    const T* s = src.as<T>();
    T* d = static_cast<T*>(dst.mutableData());
    tbb::parallel_for(int64_t(0), m[2], [&](int64_t k) {
      const int64_t fk = pyramidFineIndex(k, m[2], nz);
      for (int64_t j = 0; j < m[1]; ++j) {
        const int64_t fj = pyramidFineIndex(j, m[1], ny);
        for (int64_t i = 0; i < m[0]; ++i) {
          const int64_t fi = pyramidFineIndex(i, m[0], nx);
          double sum = 0.0, weight = 0.0, best = -std::numeric_limits<double>::infinity();
          bool any = false;
          for (int dz = -1; dz <= 1; ++dz) {
            const int64_t z = fk + dz;
            if (z < 0 || z >= nz) continue;
            const double wz = dz == 0 ? 0.5 : 0.25;
            for (int dy = -1; dy <= 1; ++dy) {
              const int64_t y = fj + dy;
              if (y < 0 || y >= ny) continue;
              const double wzy = wz * (dy == 0 ? 0.5 : 0.25);
              const T* row = s + z * nxy + y * nx;
              for (int dx = -1; dx <= 1; ++dx) {
                const int64_t x = fi + dx;
                if (x < 0 || x >= nx) continue;
                const double value = double(row[x]);
                if (!std::isfinite(value)) continue;  // NaN / Inf: missing
                any = true;
                if (filter == PyramidFilter::kMax) {
                  best = std::max(best, value);
                } else {
                  const double w = wzy * (dx == 0 ? 0.5 : 0.25);
                  sum += w * value;
                  weight += w;
                }
              }
            }
          }
          double value;
          if (!any) value = std::numeric_limits<double>::quiet_NaN();
          else value = filter == PyramidFilter::kMax ? best : sum / weight;
          d[(k * m[1] + j) * m[0] + i] = std::isnan(value) ? T(0) : toScalar<T>(value);
          if constexpr (std::is_floating_point_v<T>)
            if (std::isnan(value)) d[(k * m[1] + j) * m[0] + i] = std::numeric_limits<T>::quiet_NaN();
        }
      }
    });
  });
  out->fields.push_back({field.name, src.type(), {dst}});
  out->validate();
  return out;
}

}  // namespace rs
