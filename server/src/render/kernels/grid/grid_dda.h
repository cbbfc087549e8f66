// Cell-by-cell traversal of a rectilinear grid (3D DDA, Amanatides & Woo 1987) as an
// iterator of spans {cell, tEnter, tExit}: the unaccelerated baseline the implicit
// kd-trees must beat. Works on any plane spacing: crossings are computed from the plane
// coordinates each step, so no error accumulates.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "math/types.h"

namespace rs {

struct CellSpan {
  int64_t i, j, k;
  float tEnter, tExit;
};

class GridDda {
 public:
  // planes[a]: n[a] increasing local coordinates; [t0, t1] must already be clipped to
  // the grid's box (the caller clips to the clip box and near/far as well).
  GridDda(const float* const planes[3], const int64_t n[3], const Vec3f& o, const Vec3f& d,
          float t0, float t1)
      : t1_(t1), tEnter_(t0) {
    const Vec3f p = o + t0 * d;
    for (int a = 0; a < 3; ++a) {
      planes_[a] = planes[a];
      last_[a] = n[a] - 2;  // index of the last cell
      // Cell containing the entry point (clamped: the entry lies on the box up to rounding).
      const float* hi = std::upper_bound(planes[a], planes[a] + n[a], p[a]);
      idx_[a] = std::clamp<int64_t>(int64_t(hi - planes[a]) - 1, 0, last_[a]);
      step_[a] = d[a] > 0.0f ? 1 : (d[a] < 0.0f ? -1 : 0);
      o_[a] = o[a];
      inv_[a] = step_[a] != 0 ? 1.0f / d[a] : 0.0f;
      // A denormal component has an infinite reciprocal: crossings (plane - o) * inf are NaN
      // on a plane, no axis ever equals the nearest crossing, and next() never ended (hard
      // case: direction 1e-40). Such an axis is parallel to its planes.
      if (!std::isfinite(inv_[a])) step_[a] = 0, inv_[a] = 0.0f;
      updateNext(a);
    }
    done_ = !(t0 <= t1);
  }

  bool next(CellSpan& span) {
    if (done_) return false;
    const float tCross = std::min({tNext_[0], tNext_[1], tNext_[2]});
    // max(): planes closer than float resolution must not give a span of negative length.
    const float tExit = std::max(tEnter_, std::min(tCross, t1_));
    span = {idx_[0], idx_[1], idx_[2], tEnter_, tExit};
    if (tCross >= t1_) {
      done_ = true;
      return true;
    }
    // Step every axis whose crossing is the nearest (a ray through an edge or a vertex
    // steps two or three axes at once and never visits a cell it only touches).
    for (int a = 0; a < 3; ++a) {
      if (tNext_[a] != tCross) continue;
      idx_[a] += step_[a];
      if (idx_[a] < 0 || idx_[a] > last_[a]) done_ = true;
      updateNext(a);
    }
    tEnter_ = tExit;
    return true;
  }

 private:
  void updateNext(int a) {
    if (step_[a] == 0 || idx_[a] < 0 || idx_[a] > last_[a]) {
      tNext_[a] = kInfF;
      return;
    }
    const float plane = planes_[a][idx_[a] + (step_[a] > 0 ? 1 : 0)];
    tNext_[a] = (plane - o_[a]) * inv_[a];
  }

  const float* planes_[3]{};
  int64_t idx_[3]{}, last_[3]{};
  int step_[3]{};
  float o_[3]{}, inv_[3]{}, tNext_[3]{};
  float t1_, tEnter_;
  bool done_ = false;
};

}  // namespace rs
