// The bounding viewport (thesis 2.5.4): the smallest pixel rectangle that holds the
// projection of a box clipped to the view frustum. Pixels outside it cannot see the box.
#pragma once

#include "math/camera.h"
#include "math/types.h"

namespace rs {

// Half-open pixel rectangle [x0, x1) x [y0, y1), y down.
struct PixelRect {
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  bool empty() const { return x1 <= x0 || y1 <= y0; }
  int width() const { return std::max(0, x1 - x0); }
  int height() const { return std::max(0, y1 - y0); }
  bool contains(int x, int y) const { return x >= x0 && x < x1 && y >= y0 && y < y1; }
  bool overlaps(const PixelRect& r) const {
    return x0 < r.x1 && r.x0 < x1 && y0 < r.y1 && r.y0 < y1;
  }
};

// Clipping is done as the thesis says: near/far in eye space (where depth is linear),
// left/right/top/bottom after projection. The result is conservative by at most one
// pixel on each side (it covers every pixel whose centre ray can reach the box).
PixelRect boundingViewport(const Camera& camera, const Box3d& worldBox);

}  // namespace rs
