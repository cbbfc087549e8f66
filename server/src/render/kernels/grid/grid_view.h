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

// A gradient whose terms cancel to below this fraction of their size (scale, below) has no
// direction in float arithmetic: its direction is rounding noise. Kernels then shade the
// surface facing the viewer, as they do for a zero gradient (a plateau), and so does the
// reference with the same threshold (hard case: checkerboards, whose central differences
// vanish inside and nearly cancel on the faces). Float rounding of the sum is ~1e-7 of the
// scale: 1e-4 leaves three digits of margin.
inline constexpr float kGradientCancel = 1e-4f;

// Smooth gradient at cell-local u of cell (i, j, k): central differences at the 8 corners
// (one-sided at the border, any plane spacing) interpolated trilinearly. at(i, j, k) gives
// the value at a grid point. scale (if given): the sum of the terms' lengths, |weight *
// corner gradient|, the size of what cancels in the result.
template <typename At>
Vec3f smoothGradient(const At& at, const int64_t n[3], const float* const planes[3], int64_t i,
                     int64_t j, int64_t k, const Vec3f& u, float* scale = nullptr) {
  const auto pointGradient = [&](int64_t x, int64_t y, int64_t z) {
    const int64_t p[3] = {x, y, z};
    Vec3f g;
    for (int a = 0; a < 3; ++a) {
      int64_t lo[3] = {x, y, z}, hi[3] = {x, y, z};
      lo[a] = p[a] > 0 ? p[a] - 1 : p[a];
      hi[a] = p[a] < n[a] - 1 ? p[a] + 1 : p[a];
      g[a] = (at(hi[0], hi[1], hi[2]) - at(lo[0], lo[1], lo[2])) / (planes[a][hi[a]] - planes[a][lo[a]]);
    }
    return g;
  };
  Vec3f g(0.0f);
  float sum = 0.0f;
  for (int c = 0; c < 8; ++c) {
    const int a = c & 1, b = (c >> 1) & 1, d = (c >> 2) & 1;
    const float weight = (a ? u.x : 1.0f - u.x) * (b ? u.y : 1.0f - u.y) * (d ? u.z : 1.0f - u.z);
    const Vec3f term = weight * pointGradient(i + a, j + b, k + d);
    g += term;
    sum += glm::length(term);
  }
  if (scale) *scale = sum;
  return g;
}

template <typename T>
struct GridView {
  const T* data = nullptr;
  int64_t nx = 0, ny = 0, nz = 0;  // points per axis
  const float* px = nullptr;       // local plane coordinates per axis
  const float* py = nullptr;
  const float* pz = nullptr;

  GridView() = default;
  // Planes bound later (bind), e.g. by the kernel that owns them.
  GridView(const T* d, const Volume& v) : data(d), nx(v.dims[0]), ny(v.dims[1]), nz(v.dims[2]) {}
  void bind(const float* const planes[3]) {
    px = planes[0];
    py = planes[1];
    pz = planes[2];
  }
  GridView(const T* d, const Volume& v, const LocalPlanes& planes)
      : data(d), nx(v.dims[0]), ny(v.dims[1]), nz(v.dims[2]),
        px(planes.p[0].data()), py(planes.p[1].data()), pz(planes.p[2].data()) {}

  float at(int64_t i, int64_t j, int64_t k) const { return float(data[(k * ny + j) * nx + i]); }

  // c[a + 2b + 4c] = value at point (i + a, j + b, k + c). Returns false when a corner
  // is NaN or infinite: such cells are treated as empty by every kernel.
  __attribute__((always_inline)) bool corners(int64_t i, int64_t j, int64_t k, float c[8]) const {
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

  // Smooth gradient (see smoothGradient) in local world units.
  Vec3f gradient(int64_t i, int64_t j, int64_t k, float u, float v, float w, float* scale = nullptr) const {
    const int64_t n[3] = {nx, ny, nz};
    const float* const planes[3] = {px, py, pz};
    return smoothGradient([this](int64_t a, int64_t b, int64_t c) { return at(a, b, c); }, n, planes, i, j, k,
                          Vec3f(u, v, w), scale);
  }
};

__attribute__((always_inline)) inline float trilinear(const float c[8], float u, float v, float w) {
  const float x00 = c[0] + (c[1] - c[0]) * u, x10 = c[2] + (c[3] - c[2]) * u;
  const float x01 = c[4] + (c[5] - c[4]) * u, x11 = c[6] + (c[7] - c[6]) * u;
  const float y0 = x00 + (x10 - x00) * v, y1 = x01 + (x11 - x01) * v;
  return y0 + (y1 - y0) * w;
}

}  // namespace rs
