#include "data/pyramid.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <tbb/parallel_for.h>

#include "util/error.h"

namespace rs {

const char* pyramidFilterName(PyramidFilter f) { return f == PyramidFilter::kMax ? "max" : "average"; }

std::shared_ptr<Volume> coarserGrid(const Volume& v, PyramidFilter filter) {
  auto out = std::make_shared<Volume>();
  out->source = v.source;
  out->unit = v.unit;
  out->worldFromGrid = v.worldFromGrid;
  out->space = v.space;
  for (int a = 0; a < 3; ++a) {
    const int64_t n = v.dims[size_t(a)];
    const int64_t m = coarserPoints(n);
    out->dims[size_t(a)] = m;
    out->planes[size_t(a)].resize(size_t(m));
    for (int64_t j = 0; j < m; ++j) out->planes[size_t(a)][size_t(j)] = v.planes[size_t(a)][size_t(pyramidFineIndex(j, m, n))];
  }
  out->notes.push_back(std::string("pyramid level (") + pyramidFilterName(filter) + " of 3 x 3 x 3 fine points)");
  return out;
}

std::shared_ptr<Volume> downsampleVolume(const Volume& v, const std::string& fieldName, int step,
                                         PyramidFilter filter) {
  const Field& field = v.field(fieldName);
  const FieldData& src = v.fieldStep(fieldName, step);
  std::shared_ptr<Volume> out = coarserGrid(v, filter);
  const std::array<int64_t, 3> m = out->dims;
  FieldData dst = FieldData::allocate(src.type(), uint64_t(out->pointCount()));
  const int64_t nx = v.dims[0], ny = v.dims[1], nz = v.dims[2];
  const int64_t mx = m[0], my = m[1], mz = m[2];
  const bool isMax = filter == PyramidFilter::kMax;
  // Separable passes per coarse slice: x, then y over the up to three fine slices around
  // it, then z. Each pass carries (weighted sum, weight of the finite values) or (max,
  // found): exactly the 3 x 3 x 3 weighted average / max of the finite fine values.
  struct Acc {
    float a, w;  // average: sum and weight; max: value and 1 if any
  };
  auto weight = [](int d) { return d == 0 ? 0.5f : 0.25f; };
  visitScalar(src.type(), [&](auto tag) {
    using T = decltype(tag);
    const T* s = src.as<T>();
    T* d = static_cast<T*>(dst.mutableData());
    tbb::parallel_for(int64_t(0), mz, [&](int64_t k) {
      std::vector<Acc> rowsX(size_t(mx * ny)), slab(size_t(mx * my), Acc{isMax ? -INFINITY : 0.0f, 0.0f});
      const int64_t fk = pyramidFineIndex(k, mz, nz);
      for (int dz = -1; dz <= 1; ++dz) {
        const int64_t z = fk + dz;
        if (z < 0 || z >= nz) continue;
        const float wz = weight(dz);
        for (int64_t y = 0; y < ny; ++y) {  // x pass of fine slice z
          const T* row = s + (z * ny + y) * nx;
          for (int64_t i = 0; i < mx; ++i) {
            const int64_t fi = pyramidFineIndex(i, mx, nx);
            Acc acc{isMax ? -INFINITY : 0.0f, 0.0f};
            for (int dx = -1; dx <= 1; ++dx) {
              const int64_t x = fi + dx;
              if (x < 0 || x >= nx) continue;
              const float value = float(row[x]);
              if (!std::isfinite(value)) continue;  // NaN / Inf: missing
              if (isMax) acc = {std::max(acc.a, value), 1.0f};
              else acc = {acc.a + weight(dx) * value, acc.w + weight(dx)};
            }
            rowsX[size_t(y * mx + i)] = acc;
          }
        }
        for (int64_t j = 0; j < my; ++j) {  // y pass, added into the slab with z's weight
          const int64_t fj = pyramidFineIndex(j, my, ny);
          for (int dy = -1; dy <= 1; ++dy) {
            const int64_t y = fj + dy;
            if (y < 0 || y >= ny) continue;
            const float w = wz * weight(dy);
            const Acc* in = &rowsX[size_t(y * mx)];
            Acc* outRow = &slab[size_t(j * mx)];
            for (int64_t i = 0; i < mx; ++i) {
              if (isMax) {
                if (in[i].w > 0.0f) outRow[i] = {std::max(outRow[i].a, in[i].a), 1.0f};
              } else {
                outRow[i].a += w * in[i].a;
                outRow[i].w += w * in[i].w;
              }
            }
          }
        }
      }
      T* out = d + k * my * mx;
      for (int64_t i = 0; i < mx * my; ++i) {
        const Acc& acc = slab[size_t(i)];
        if (!(acc.w > 0.0f)) {
          if constexpr (std::is_floating_point_v<T>) out[i] = std::numeric_limits<T>::quiet_NaN();
          else out[i] = T(0);
          continue;
        }
        out[i] = roundToScalar<T>(isMax ? double(acc.a) : double(acc.a) / double(acc.w));
      }
    });
  });
  out->fields.push_back({field.name, src.type(), {dst}});
  out->validate();
  return out;
}

}  // namespace rs
