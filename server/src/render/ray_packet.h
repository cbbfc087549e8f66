// Primary rays in an object's local float frame, generated in packets (thesis 2.5.1).
//
// Each object renders in its own frame: world minus a double-precision local origin (its
// bounds' low corner). The subtraction happens once per frame in double, so objects far
// from the world origin (1e6) keep full float precision near the data.
#pragma once

#include <limits>

#include "math/bounding_viewport.h"
#include "math/camera.h"
#include "math/simd/packet.h"

namespace rs {

// Ray through pixel (x, y): origin0 + x*dOriginDx + y*dOriginDy, dir0 + x*dDirDx + y*dDirDy.
// t is the camera's linear depth (math/camera.h) in every frame.
struct RayGen {
  Vec3f origin0, dOriginDx, dOriginDy;
  Vec3f dir0, dDirDx, dDirDy;
  float tNear = 0.0f, tFar = 0.0f;
  bool perspective = true;
  Vec3f viewDir{0.0f, 0.0f, -1.0f};  // unit viewing direction: the near plane's normal
  // Pixels between neighbouring rays: 1, or 4 for the corner lattice of screen interpolation.
  // Features sized in pixels (tet mesh edges, iso lines) take the footprint over this.
  float pixelStep = 1.0f;
  // The same rays in double (local frame), for the few hits that are polished in double:
  // where a ray grazes a surface its depth is ill-conditioned, and the float ray's rounding
  // (1e-7 of the camera distance sideways) alone moves it by 1e-3 cells (issue 23).
  struct Exact {
    Vec3d origin0{0.0}, dOriginDx{0.0}, dOriginDy{0.0}, dir0{0.0}, dDirDx{0.0}, dDirDy{0.0};
    bool operator==(const Exact&) const = default;
  } exact;
  // The same rays (a kernel's cache across frames is keyed by them).
  bool operator==(const RayGen&) const = default;

  static RayGen make(const Camera& camera, const Vec3d& localOrigin);
  // Parallel rays from float vectors (tests): the double rays are the same rays.
  static RayGen parallel(const Vec3f& origin0, const Vec3f& dOriginDx, const Vec3f& dOriginDy, const Vec3f& dir);
  // The rays of every step-th pixel from (x0, y0) on: ray (i, j) is pixel (x0 + step i, y0 + step j).
  RayGen lattice(int x0, int y0, int step) const;
  void ray(int x, int y, Vec3f& origin, Vec3f& dir) const {
    origin = origin0 + float(x) * dOriginDx + float(y) * dOriginDy;
    dir = dir0 + float(x) * dDirDx + float(y) * dDirDy;
  }
  void rayExact(int x, int y, Vec3d& origin, Vec3d& dir) const {
    origin = exact.origin0 + double(x) * exact.dOriginDx + double(y) * exact.dOriginDy;
    dir = exact.dir0 + double(x) * exact.dDirDx + double(y) * exact.dDirDy;
  }
};

// W rays; lanes beyond the tile are inactive. Pixel (x, y) of lane i: px[i], py[i].
template <int W>
struct RayPacket {
  simd::Float<W> ox, oy, oz, dx, dy, dz;
  simd::Float<W> tNear, tFar;
  simd::Mask<W> active;
  int px[W], py[W];
};

// Packet shapes: 2x2 for W = 4 (the thesis' packets), 4x2 for W = 8, 1x1 for W = 1.
template <int W>
struct PacketShape {
  static constexpr int kWidth = W == 1 ? 1 : (W == 4 ? 2 : (W == 8 ? 4 : W));
  static constexpr int kHeight = W / kWidth;
};

// Fills the packet whose top-left pixel is (x0, y0); lanes outside rect are inactive.
template <int W>
void makePacket(const RayGen& gen, int x0, int y0, const PixelRect& rect, RayPacket<W>& p) {
  using F = simd::Float<W>;
  F fx, fy;
  for (int i = 0; i < W; ++i) {
    const int x = x0 + i % PacketShape<W>::kWidth, y = y0 + i / PacketShape<W>::kWidth;
    p.px[i] = x;
    p.py[i] = y;
    p.active.set(i, rect.contains(x, y));
    fx.set(i, float(x));
    fy.set(i, float(y));
  }
  p.ox = F(gen.origin0.x) + fx * F(gen.dOriginDx.x) + fy * F(gen.dOriginDy.x);
  p.oy = F(gen.origin0.y) + fx * F(gen.dOriginDx.y) + fy * F(gen.dOriginDy.y);
  p.oz = F(gen.origin0.z) + fx * F(gen.dOriginDx.z) + fy * F(gen.dOriginDy.z);
  p.dx = F(gen.dir0.x) + fx * F(gen.dDirDx.x) + fy * F(gen.dDirDy.x);
  p.dy = F(gen.dir0.y) + fx * F(gen.dDirDx.y) + fy * F(gen.dDirDy.y);
  p.dz = F(gen.dir0.z) + fx * F(gen.dDirDx.z) + fy * F(gen.dDirDy.z);
  // Denormal direction components (|d| < FLT_MIN) become 0 (hard case: directions like
  // (1e-40, -1e-40, -1)): their reciprocals overflow to inf, and a crossing
  // (plane - o) * inf is NaN for a ray starting on the plane, which stalled the DDA and sent
  // packets down wrong children. The ray turns by less than 1e-38 radians.
  const F tiny(std::numeric_limits<float>::min());
  p.dx = simd::select(simd::abs(p.dx) < tiny, F(0.0f), p.dx);
  p.dy = simd::select(simd::abs(p.dy) < tiny, F(0.0f), p.dy);
  p.dz = simd::select(simd::abs(p.dz) < tiny, F(0.0f), p.dz);
  p.tNear = F(gen.tNear);
  p.tFar = F(gen.tFar);
}

}  // namespace rs
