// Read access to one grid field in a kernel's local float frame: corner values of a
// cell, trilinear interpolation, smooth gradients. Shared by all grid kernels.
#pragma once

#include <cmath>
#include <type_traits>
#include <vector>

#include "data/volume.h"
#include "math/types.h"

namespace rs {

// Plane coordinates of a volume relative to a local origin, in float.
struct LocalPlanes {
  std::vector<float> p[3];
  LocalPlanes() = default;
  LocalPlanes(const Volume& v, const Vec3d& origin) {
    for (int a = 0; a < 3; ++a) {
      p[a].resize(v.planes[a].size());
      for (size_t i = 0; i < p[a].size(); ++i) p[a][i] = float(v.planes[a][i] - origin[a]);
    }
  }
};

template <typename T>
struct GridView {
  const T* data = nullptr;
  int64_t nx = 0, ny = 0, nz = 0;  // points per axis
  const float* px = nullptr;       // local plane coordinates per axis
  const float* py = nullptr;
  const float* pz = nullptr;

  GridView() = default;
  GridView(const T* d, const Volume& v, const LocalPlanes& planes)
      : data(d), nx(v.dims[0]), ny(v.dims[1]), nz(v.dims[2]),
        px(planes.p[0].data()), py(planes.p[1].data()), pz(planes.p[2].data()) {}

  float at(int64_t i, int64_t j, int64_t k) const { return float(data[(k * ny + j) * nx + i]); }

  // c[a + 2b + 4c] = value at point (i + a, j + b, k + c). Returns false when a corner
  // is NaN or infinite: such cells are treated as empty by every kernel.
  bool corners(int64_t i, int64_t j, int64_t k, float c[8]) const {
    const T* p = data + (k * ny + j) * nx + i;
    const int64_t sy = nx, sz = nx * ny;
    c[0] = float(p[0]);
    c[1] = float(p[1]);
    c[2] = float(p[sy]);
    c[3] = float(p[sy + 1]);
    c[4] = float(p[sz]);
    c[5] = float(p[sz + 1]);
    c[6] = float(p[sz + sy]);
    c[7] = float(p[sz + sy + 1]);
    if constexpr (std::is_floating_point_v<T>) {
      for (int n = 0; n < 8; ++n)
        if (!std::isfinite(c[n])) return false;
    }
    return true;
  }

  // Central-difference gradient at grid point (i, j, k) in local world units (one-sided
  // at the border), for non-uniform spacing too.
  Vec3f pointGradient(int64_t i, int64_t j, int64_t k) const {
    const auto diff = [&](int64_t lo, int64_t hi, float vlo, float vhi, const float* pl) {
      return (vhi - vlo) / (pl[hi] - pl[lo]);
    };
    const int64_t i0 = i > 0 ? i - 1 : i, i1 = i < nx - 1 ? i + 1 : i;
    const int64_t j0 = j > 0 ? j - 1 : j, j1 = j < ny - 1 ? j + 1 : j;
    const int64_t k0 = k > 0 ? k - 1 : k, k1 = k < nz - 1 ? k + 1 : k;
    return {diff(i0, i1, at(i0, j, k), at(i1, j, k), px), diff(j0, j1, at(i, j0, k), at(i, j1, k), py),
            diff(k0, k1, at(i, j, k0), at(i, j, k1), pz)};
  }

  // Gradient at cell-local (u, v, w) of cell (i, j, k): corner gradients interpolated
  // trilinearly, which gives smooth shading across cells.
  Vec3f gradient(int64_t i, int64_t j, int64_t k, float u, float v, float w) const {
    Vec3f g(0.0f);
    for (int n = 0; n < 8; ++n) {
      const int a = n & 1, b = (n >> 1) & 1, c = (n >> 2) & 1;
      const float weight = (a ? u : 1.0f - u) * (b ? v : 1.0f - v) * (c ? w : 1.0f - w);
      g += weight * pointGradient(i + a, j + b, k + c);
    }
    return g;
  }
};

inline float trilinear(const float c[8], float u, float v, float w) {
  const float x00 = c[0] + (c[1] - c[0]) * u, x10 = c[2] + (c[3] - c[2]) * u;
  const float x01 = c[4] + (c[5] - c[4]) * u, x11 = c[6] + (c[7] - c[6]) * u;
  const float y0 = x00 + (x10 - x00) * v, y1 = x01 + (x11 - x01) * v;
  return y0 + (y1 - y0) * w;
}

}  // namespace rs
