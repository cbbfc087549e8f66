#include "data/grid_sample.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace rs {

double sampleTrilinear(const Volume& g, const FieldData& f, const Vec3d& p) {
  int64_t c[3];
  double w[3];
  for (int a = 0; a < 3; ++a) {
    const auto& pl = g.planes[size_t(a)];
    if (!(p[a] >= pl.front() && p[a] <= pl.back())) return std::numeric_limits<double>::quiet_NaN();
    int64_t k = int64_t(std::upper_bound(pl.begin(), pl.end(), p[a]) - pl.begin()) - 1;
    k = std::clamp<int64_t>(k, 0, g.dims[size_t(a)] - 2);
    c[a] = k;
    w[a] = (p[a] - pl[size_t(k)]) / (pl[size_t(k) + 1] - pl[size_t(k)]);
  }
  double sum = 0.0;
  for (int corner = 0; corner < 8; ++corner) {
    const int dx = corner & 1, dy = (corner >> 1) & 1, dz = corner >> 2;
    const uint64_t i = uint64_t((c[0] + dx) + g.dims[0] * ((c[1] + dy) + g.dims[1] * (c[2] + dz)));
    const double v = f.valueAt(i);
    if (!std::isfinite(v)) return std::numeric_limits<double>::quiet_NaN();
    sum += v * (dx ? w[0] : 1.0 - w[0]) * (dy ? w[1] : 1.0 - w[1]) * (dz ? w[2] : 1.0 - w[2]);
  }
  return sum;
}

double sampleNearest(const Volume& g, const FieldData& f, const Vec3d& p) {
  uint64_t idx[3];
  for (int a = 0; a < 3; ++a) {
    const auto& pl = g.planes[size_t(a)];
    const auto it = std::lower_bound(pl.begin(), pl.end(), p[a]);
    size_t k = size_t(it - pl.begin());
    if (k == pl.size() || (k > 0 && p[a] - pl[k - 1] <= pl[k] - p[a])) k = k > 0 ? k - 1 : 0;
    idx[a] = k;
  }
  return f.valueAt(idx[0] + uint64_t(g.dims[0]) * (idx[1] + uint64_t(g.dims[1]) * idx[2]));
}

}  // namespace rs
