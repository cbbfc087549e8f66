#include "data/resample.h"

#include <cmath>

#include <tbb/parallel_for.h>

#include "util/error.h"

namespace rs {

namespace {

// Source coordinates (in points) of every new point, per axis.
struct UpsampleAxes {
  std::array<std::vector<int64_t>, 3> i0;
  std::array<std::vector<float>, 3> w;
  std::array<int64_t, 3> dims{};
  std::array<std::vector<double>, 3> planes;
  UpsampleAxes(const Volume& v, int factor) {
    if (factor < 1 || factor > 16) throw errorf("upsample factor ", factor, " is outside 1..16");
    for (int a = 0; a < 3; ++a) {
      const int64_t n = v.dims[size_t(a)], m = n * factor;
      dims[size_t(a)] = m;
      planes[size_t(a)].resize(size_t(m));
      i0[size_t(a)].resize(size_t(m));
      w[size_t(a)].resize(size_t(m));
      for (int64_t i = 0; i < m; ++i) {
        const double x = double(i) * double(n - 1) / double(m - 1);
        const int64_t base = std::min<int64_t>(int64_t(x), n - 2);
        const double f = x - double(base);
        i0[size_t(a)][size_t(i)] = base;
        w[size_t(a)][size_t(i)] = float(f);
        planes[size_t(a)][size_t(i)] =
            v.planes[size_t(a)][size_t(base)] * (1.0 - f) + v.planes[size_t(a)][size_t(base + 1)] * f;
      }
    }
  }
};

void upsamplePlanes(const Volume& v, const FieldData& src, const UpsampleAxes& ax, int64_t z0, int64_t z1, void* out) {
  visitScalar(src.type(), [&](auto tag) {
    using T = decltype(tag);
    const T* s = src.as<T>();
    T* d = static_cast<T*>(out);
    const int64_t nx = v.dims[0], nxy = v.dims[0] * v.dims[1];
    const int64_t mx = ax.dims[0], my = ax.dims[1];
    tbb::parallel_for(z0, z1 + 1, [&](int64_t k) {
      const int64_t bk = ax.i0[2][size_t(k)];
      const float wk = ax.w[2][size_t(k)];
      for (int64_t j = 0; j < my; ++j) {
        const int64_t bj = ax.i0[1][size_t(j)];
        const float wj = ax.w[1][size_t(j)];
        for (int64_t i = 0; i < mx; ++i) {
          const int64_t bi = ax.i0[0][size_t(i)];
          const float wi = ax.w[0][size_t(i)];
          const T* p = s + bk * nxy + bj * nx + bi;
          const float c00 = float(p[0]) + (float(p[1]) - float(p[0])) * wi;
          const float c10 = float(p[nx]) + (float(p[nx + 1]) - float(p[nx])) * wi;
          const float c01 = float(p[nxy]) + (float(p[nxy + 1]) - float(p[nxy])) * wi;
          const float c11 = float(p[nxy + nx]) + (float(p[nxy + nx + 1]) - float(p[nxy + nx])) * wi;
          const float c0 = c00 + (c10 - c00) * wj, c1 = c01 + (c11 - c01) * wj;
          const float value = c0 + (c1 - c0) * wk;
          d[((k - z0) * my + j) * mx + i] = roundToScalar<T>(value);
        }
      }
    });
  });
}

}  // namespace

std::shared_ptr<Volume> upsampledGrid(const Volume& v, int factor) {
  const UpsampleAxes ax(v, factor);
  auto out = std::make_shared<Volume>();
  out->source = v.source + " (upsampled " + std::to_string(factor) + "x)";
  out->unit = v.unit;
  out->notes = v.notes;
  out->notes.push_back("upsampled " + std::to_string(factor) + "x per axis by trilinear interpolation");
  out->dims = ax.dims;
  out->planes = ax.planes;
  out->worldFromGrid = v.worldFromGrid;
  out->space = v.space;
  return out;
}

void upsampleSlab(const Volume& v, const std::string& field, int step, int factor, int64_t z0, int64_t z1, void* out) {
  const UpsampleAxes ax(v, factor);
  if (z0 < 0 || z1 < z0 || z1 >= ax.dims[2]) throw errorf("upsampleSlab: planes ", z0, "..", z1, " outside the volume");
  upsamplePlanes(v, v.fieldStep(field, step), ax, z0, z1, out);
}

std::shared_ptr<Volume> upsample(const Volume& v, const std::string& fieldName, int step, int factor,
                                 uint64_t maxBytes) {
  const UpsampleAxes ax(v, factor);
  const Field& field = v.field(fieldName);
  const FieldData& src = v.fieldStep(fieldName, step);
  std::shared_ptr<Volume> out = upsampledGrid(v, factor);
  out->worldFromGrid.reset();  // as before: callers place the result themselves
  out->space.clear();
  const uint64_t count = uint64_t(out->pointCount());
  if (count * scalarSize(src.type()) > maxBytes)
    throw BudgetError(errorf("upsampling ", factor, "x needs ", count * scalarSize(src.type()), " bytes, over the budget of ",
                 maxBytes).what());
  FieldData dst = FieldData::allocate(src.type(), count);
  upsamplePlanes(v, src, ax, 0, ax.dims[2] - 1, dst.mutableData());
  out->fields.push_back({field.name, src.type(), {dst}});
  out->validate();
  return out;
}

}  // namespace rs
