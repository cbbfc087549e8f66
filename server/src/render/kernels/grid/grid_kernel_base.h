// What every grid kernel shares: the local frame (planes, clip box), clipping with the
// entry face, cell hit tests for iso and semi iso surfaces, shading with optional shadow
// rays, and the loop over a tile in packets.
#pragma once

#include <algorithm>
#include <limits>
#include <memory>
#include <vector>

#include "render/kernels/grid/grid_factory.h"
#include "render/kernels/grid/grid_view.h"
#include "render/kernels/grid/iso_cubic.h"
#include "render/shading/phong.h"

namespace rs {

// 1 / spacing per axis when every axis has evenly spaced planes (within 1e-5 of a cell),
// else false.
inline bool uniformSpacing(const Volume& v, float inv[3]) {
  for (int a = 0; a < 3; ++a) {
    const auto& p = v.planes[size_t(a)];
    if (p.size() < 2) return false;
    const double h = (p.back() - p.front()) / double(p.size() - 1);
    if (!(h > 0.0)) return false;
    for (size_t i = 0; i < p.size(); ++i)
      if (std::abs(p[i] - (p.front() + double(i) * h)) > 1e-5 * h) return false;
    inv[a] = float(1.0 / h);
  }
  return true;
}


enum class SurfaceKind { kIso, kAbove, kBelow };

inline SurfaceKind surfaceKindOf(RenderMode mode) {
  return mode == RenderMode::kSemiIsoAbove ? SurfaceKind::kAbove
         : mode == RenderMode::kSemiIsoBelow ? SurfaceKind::kBelow
                                             : SurfaceKind::kIso;
}

// Clips [t0, t1] to the box [lo, hi]. entryAxis: the axis whose face gave t0, or -1 when
// t0 stayed (the near plane). Direction components of +-0 are handled. Returns false when
// the clipped interval has no length: a box without interior (a clip box of zero
// thickness) holds nothing, even for rays lying in it, and a ray that only touches the box
// (entering through an edge it leaves by) sees nothing, as in the reference and the tet
// kernels (hard cases: zero-thickness clip boxes; diagonal rays through the box's edges,
// which drew the entry point as a semi-iso solid).
inline bool clipToBox(const Vec3f& o, const Vec3f& d, const Vec3f& lo, const Vec3f& hi, float& t0,
                      float& t1, int& entryAxis) {
  entryAxis = -1;
  for (int a = 0; a < 3; ++a) {
    if (!(lo[a] < hi[a])) return false;
    if (d[a] == 0.0f) {
      if (o[a] < lo[a] || o[a] > hi[a]) return false;
      continue;
    }
    const float inv = 1.0f / d[a];
    float ta = (lo[a] - o[a]) * inv, tb = (hi[a] - o[a]) * inv;
    if (ta > tb) std::swap(ta, tb);
    if (ta > t0) {
      t0 = ta;
      entryAxis = a;
    }
    t1 = std::min(t1, tb);
  }
  return t0 < t1;
}

// First s in [0, sMax] where the cell's trilinear field along the ray meets the surface:
// iso: equals iso (Marmitt et al. 2004); above: >= iso; below: <= iso. c are the corners,
// u0 the entry point in cell coordinates, du the direction in cell units per unit t.
// Whether a cell with these corners can hold the surface at all.
inline bool cellMayHold(const float c[8], float iso, SurfaceKind kind) {
  float lo = c[0], hi = c[0];
  for (int n = 1; n < 8; ++n) {
    lo = std::min(lo, c[n]);
    hi = std::max(hi, c[n]);
  }
  return !((kind != SurfaceKind::kBelow && iso > hi) || (kind != SurfaceKind::kAbove && iso < lo));
}

// As cellSurface, for a cell already known to pass cellMayHold.
inline bool cellSurfaceChecked(const float c[8], const Vec3f& u0, const Vec3f& du, float sMax, float iso,
                               SurfaceKind kind, float& s) {
  const Cubic f = cellCubic(c, u0, du, iso);
  if ((kind == SurfaceKind::kAbove && f.d >= 0.0f) || (kind == SurfaceKind::kBelow && f.d <= 0.0f)) {
    s = 0.0f;
    return true;
  }
  return firstRoot(f, sMax, s);
}

inline bool cellSurface(const float c[8], const Vec3f& u0, const Vec3f& du, float sMax, float iso,
                        SurfaceKind kind, float& s) {
  return cellMayHold(c, iso, kind) && cellSurfaceChecked(c, u0, du, sMax, iso, kind, s);
}

// SIMD pre-filter of cellSurfaceChecked for W rays in one cell: the lanes whose cubic may
// meet the surface in [0, sMax]. The cubic and its extrema are evaluated as the scalar test
// does; values within a small margin of zero count as "may", so that rounding differences
// between the vector and the scalar code can only cost a scalar test, never drop a hit.
template <int W>
simd::Mask<W> cellSurfaceMay(const float c[8], const simd::Float<W> u0[3], const simd::Float<W> du[3],
                             const simd::Float<W>& sMax, float iso, SurfaceKind kind, simd::Mask<W> lanes) {
  using F = simd::Float<W>;
  using M = simd::Mask<W>;
  // cellCubic, vectorized over rays (the corners are shared).
  F e[4], g[4];
  for (int jk = 0; jk < 4; ++jk) {
    const F lo(c[2 * jk]), diff(c[2 * jk + 1] - c[2 * jk]);
    e[jk] = lo + diff * u0[0];
    g[jk] = diff * du[0];
  }
  F q0[2], q1[2], q2[2];
  for (int k = 0; k < 2; ++k) {
    const F e0 = e[2 * k], g0 = g[2 * k], e1 = e[2 * k + 1], g1 = g[2 * k + 1];
    q0[k] = e0 + (e1 - e0) * u0[1];
    q1[k] = g0 + (g1 - g0) * u0[1] + (e1 - e0) * du[1];
    q2[k] = (g1 - g0) * du[1];
  }
  const F d = q0[0] + (q0[1] - q0[0]) * u0[2] - F(iso);
  const F cc = q1[0] + (q1[1] - q1[0]) * u0[2] + (q0[1] - q0[0]) * du[2];
  const F b = q2[0] + (q2[1] - q2[0]) * u0[2] + (q1[1] - q1[0]) * du[2];
  const F a = (q2[1] - q2[0]) * du[2];
  const auto eval = [&](const F& t) { return ((a * t + b) * t + cc) * t + d; };
  float scale = std::abs(iso);
  for (int n = 0; n < 8; ++n) scale = std::max(scale, std::abs(c[n]));
  const F margin(1e-5f * scale + 1e-30f);
  M may(false);
  if (kind == SurfaceKind::kAbove) may = d >= -margin;
  if (kind == SurfaceKind::kBelow) may = d <= margin;
  // Extrema (roots of 3a t^2 + 2b t + c), clamped into [0, sMax].
  const F qa = F(3.0f) * a, qb = F(2.0f) * b;
  const F disc = qb * qb - F(4.0f) * qa * cc;
  const F root = simd::sqrt(simd::max(disc, F(0.0f)));
  const F q = F(-0.5f) * (qb + simd::select(qb < F(0.0f), -root, root));
  const M quad = (qa != F(0.0f)) & (disc > F(0.0f)) & (q != F(0.0f));
  const M lin = (qa == F(0.0f)) & (qb != F(0.0f));
  F r1 = simd::select(quad, q / simd::select(quad, qa, F(1.0f)), simd::select(lin, -cc / simd::select(lin, qb, F(1.0f)), F(0.0f)));
  F r2 = simd::select(quad, cc / simd::select(quad, q, F(1.0f)), r1);
  r1 = simd::min(simd::max(r1, F(0.0f)), sMax);
  r2 = simd::min(simd::max(r2, F(0.0f)), sMax);
  const F x1 = simd::min(r1, r2), x2 = simd::max(r1, r2);
  const F f1 = eval(x1), f2 = eval(x2), f3 = eval(sMax);
  // A sign change between consecutive breakpoints, or a value near zero.
  const auto nearZero = [&](const F& v) { return simd::abs(v) <= margin; };
  const M pos0 = d > F(0.0f), pos1 = f1 > F(0.0f), pos2 = f2 > F(0.0f), pos3 = f3 > F(0.0f);
  may |= (pos0 ^ pos1) | (pos1 ^ pos2) | (pos2 ^ pos3);
  may |= nearZero(d) | nearZero(f1) | nearZero(f2) | nearZero(f3);
  return may & lanes;
}

// Field access for leaves: native scalars, or the exact selection of labels, or a bit
// field (the bit and bitmask trees).
template <typename T>
struct ScalarCorners {
  GridView<T> view;
  void bind(const float* const planes[3]) { view.bind(planes); }
  bool corners(int64_t i, int64_t j, int64_t k, float c[8]) const { return view.corners(i, j, k, c); }
  Vec3f gradient(int64_t i, int64_t j, int64_t k, const Vec3f& u, float* scale = nullptr) const {
    return view.gradient(i, j, k, u.x, u.y, u.z, scale);
  }
};

template <typename T>
class GridKernelBase : public ObjectRenderer {
 public:
  GridKernelBase(std::shared_ptr<const Volume> volume, const ObjectDesc& desc, const std::vector<Light>& lights)
      : volume_(std::move(volume)), desc_(desc), lights_(lights), kind_(surfaceKindOf(desc.mode)) {
    origin_ = volume_->bounds().lo;
    planes_ = LocalPlanes(*volume_, origin_);
    bounds_ = gridObjectBounds(*volume_, desc_);
    clipLo_ = Vec3f(bounds_.lo - origin_);
    clipHi_ = Vec3f(bounds_.hi - origin_);
    for (int a = 0; a < 3; ++a) {
      planePtr_[a] = planes_.p[a].data();
      dims_[a] = volume_->dims[size_t(a)];
    }
    minCell_ = float(volume_->minCellSize());
  }
  Box3d worldBounds() const override { return bounds_; }
  Vec3d localOrigin() const override { return origin_; }
  bool opaque() const override { return desc_.mode != RenderMode::kMip; }

 protected:
  // Cell-local coordinates of p in cell (i, j, k) and the direction per unit t. Values
  // within kSnap of a face are put on it, so that crossings interpolate the face exactly
  // (surfaces that touch a face: iso equal to voxel values, one-voxel sheets).
  void cellLocal(int64_t i, int64_t j, int64_t k, const Vec3f& p, const Vec3f& d, Vec3f& u, Vec3f& du) const {
    const int64_t idx[3] = {i, j, k};
    for (int a = 0; a < 3; ++a) {
      const float lo = planePtr_[a][idx[a]], hi = planePtr_[a][idx[a] + 1];
      const float inv = 1.0f / (hi - lo);
      u[a] = (p[a] - lo) * inv;
      du[a] = d[a] * inv;
    }
    snapToFaces(u);
  }
  static void snapToFaces(Vec3f& u) {
    constexpr float kSnap = 1e-5f;  // cell fractions; ~100x float rounding of the entry point
    for (int a = 0; a < 3; ++a) {
      if (std::abs(u[a]) < kSnap) u[a] = 0.0f;
      if (std::abs(u[a] - 1.0f) < kSnap) u[a] = 1.0f;
    }
  }

  // Surface test of one cell span; on a hit gives t and the cell coordinates there.
  template <typename Corners>
  bool hitCell(const Corners& field, int64_t i, int64_t j, int64_t k, const Vec3f& o, const Vec3f& d,
               float tEnter, float tExit, float iso, SurfaceKind kind, float& t, Vec3f& u) const {
    float c[8];
    if (!field.corners(i, j, k, c) || !cellMayHold(c, iso, kind)) return false;
    return hitCorners(c, i, j, k, o, d, tEnter, tExit, iso, kind, t, u);
  }

  // Cell coordinates of the entry points of W rays and their directions per unit t.
  template <int W>
  void cellLocalPacket(int64_t i, int64_t j, int64_t k, const simd::Float<W> o[3], const simd::Float<W> d[3],
                       const simd::Float<W>& t, simd::Float<W> u[3], simd::Float<W> du[3]) const {
    const int64_t idx[3] = {i, j, k};
    for (int a = 0; a < 3; ++a) {
      const float lo = planePtr_[a][idx[a]], hi = planePtr_[a][idx[a] + 1];
      const simd::Float<W> inv(1.0f / (hi - lo));
      u[a] = (o[a] + t * d[a] - simd::Float<W>(lo)) * inv;
      du[a] = d[a] * inv;
    }
  }

  // The same with the corners loaded (and checked with cellMayHold) once for many rays.
  bool hitCorners(const float c[8], int64_t i, int64_t j, int64_t k, const Vec3f& o, const Vec3f& d, float tEnter,
                  float tExit, float iso, SurfaceKind kind, float& t, Vec3f& u) const {
    Vec3f u0, du;
    cellLocal(i, j, k, o + tEnter * d, d, u0, du);
    float s;
    if (!cellSurfaceChecked(c, u0, du, tExit - tEnter, iso, kind, s)) return false;
    t = tEnter + s;
    // A hit at the exit face is on it exactly too (hard case: iso equal to the values of a
    // one-voxel sheet, hit where the ray leaves the cell above it: u 1e-7 off the face gave
    // the neighbours' gradient a weight, and the plane a normal the reference has not).
    u = glm::clamp(u0 + s * du, Vec3f(0.0f), Vec3f(1.0f));
    snapToFaces(u);
    return true;
  }

  // Hits where the ray meets the surface at less than this cosine are polished in double.
  // At a silhouette the depth's sensitivity to the ray grows without bound, and two float
  // roundings of about 1e-7 decide it: the ray's (origin and direction from the pixel's
  // coordinates) and the cell cubic's coefficients and root. On a strongly graded grid they
  // put silhouette pixels 5e-3 smallest cells off (issue 23). 0.2 is 78 degrees from facing
  // the viewer: about 2 % of the hit pixels of a smooth surface.
  static constexpr float kPolishCos = 0.2f;

  // The depth of a hit in cell (i, j, k) again, in double: the pixel's ray from the camera in
  // double, the cell's planes in double (the float planes are rounded), the cubic and its
  // first root in double. Keeps t where the double ray has no root in the cell (a touch that
  // rounding made a crossing, or a root in the next cell).
  template <typename Corners>
  float polishedDepth(const Corners& field, size_t pixel, const TileFragments& out, const RayGen& gen, int64_t i,
                      int64_t j, int64_t k, float iso, float t) const {
    float c[8];
    if (!field.corners(i, j, k, c)) return t;
    const int x = out.x0 + int(pixel % size_t(out.stride)), y = out.y0 + int(pixel / size_t(out.stride));
    Vec3d o, d;
    gen.rayExact(x, y, o, d);
    const int64_t idx[3] = {i, j, k};
    Vec3d lo, inv;
    double tEnter = double(gen.tNear), tExit = std::numeric_limits<double>::infinity();
    for (int a = 0; a < 3; ++a) {
      lo[a] = volume_->planes[a][size_t(idx[a])] - origin_[a];
      const double hi = volume_->planes[a][size_t(idx[a] + 1)] - origin_[a];
      inv[a] = 1.0 / (hi - lo[a]);
      const double spanLo = std::max(lo[a], double(clipLo_[a])), spanHi = std::min(hi, double(clipHi_[a]));
      if (d[a] == 0.0) {
        if (o[a] < spanLo || o[a] > spanHi) return t;
        continue;
      }
      double ta = (spanLo - o[a]) / d[a], tb = (spanHi - o[a]) / d[a];
      if (ta > tb) std::swap(ta, tb);
      tEnter = std::max(tEnter, ta);
      tExit = std::min(tExit, tb);
    }
    if (!(tEnter < tExit)) return t;
    Vec3d u0, du;
    for (int a = 0; a < 3; ++a) {
      u0[a] = std::clamp((o[a] + tEnter * d[a] - lo[a]) * inv[a], 0.0, 1.0);
      du[a] = d[a] * inv[a];
    }
    const CubicT<double> f = cellCubic(c, u0, du, double(iso));
    double s = 0.0;
    const bool inside = (kind_ == SurfaceKind::kAbove && f.d >= 0.0) || (kind_ == SurfaceKind::kBelow && f.d <= 0.0);
    if (!inside && !firstRoot(f, tExit - tEnter, s)) return t;
    return float(tEnter + s);
  }

  // Shades a hit and writes the pixel. entryAxis >= 0 with t == rayT0: the ray entered a
  // solid (semi iso) through a face of the clip box: that face is the normal; -2: through
  // the near plane. occluded(p, towardsLight) answers shadow rays.
  // iso: the surface's value in field (for the polish of grazing hits).
  template <typename Corners, typename Occluded>
  void writeHit(const Corners& field, size_t pixel, TileFragments& out, const Vec3f& o, const Vec3f& d,
                float t, int64_t i, int64_t j, int64_t k, const Vec3f& u, int clipFace, const RayGen& gen,
                float iso, const Vec3f& base, Occluded&& occluded) const {
    const Vec3f toEye = -glm::normalize(d);
    Vec3f n;
    if (clipFace >= 0) {
      n = Vec3f(0.0f);
      n[clipFace] = d[clipFace] > 0.0f ? -1.0f : 1.0f;
    } else if (clipFace == -2) {
      n = -gen.viewDir;
    } else {
      float scale = 0.0f;
      const Vec3f g = field.gradient(i, j, k, u, &scale);
      const float len = glm::length(g);
      n = len > kGradientCancel * scale ? g / len : toEye;  // plateau, cancelled terms: face the viewer
      if (len > kGradientCancel * scale && std::abs(glm::dot(n, toEye)) < kPolishCos)
        t = polishedDepth(field, pixel, out, gen, i, j, k, iso, t);
    }
    uint8_t shadowed[8] = {};
    if (desc_.shadows) {
      const Vec3f p = o + t * d;
      const Vec3f facing = glm::dot(n, toEye) < 0.0f ? -n : n;
      for (size_t li = 0; li < lights_.size() && li < 8; ++li) {
        if (lights_[li].type != Light::Type::kDirectional) continue;
        const Vec3f towards = flushDenormals(-glm::normalize(Vec3f(lights_[li].direction)));
        if (glm::dot(facing, towards) <= 0.0f) continue;  // facing away: unlit anyway
        // Start a hundredth of a cell off the surface (towards the light's side) so the
        // shadow ray does not find the surface it starts on.
        const Vec3f start = p + (0.01f * minCell_) * facing;
        shadowed[li] = occluded(start, towards);
      }
    }
    const Vec3f color = shadePhong<float>(desc_.material, lights_, n, toEye, base, shadowed);
    out.depth[pixel] = t;
    out.rgba[pixel * 4 + 0] = color.r;
    out.rgba[pixel * 4 + 1] = color.g;
    out.rgba[pixel * 4 + 2] = color.b;
    out.rgba[pixel * 4 + 3] = 1.0f;
  }

  // Loops over the tile's pixels in packets; calls trace(o, d, t0, t1, clipFace, pixel).
  template <int W, typename Trace>
  void forEachRay(const RayGen& gen, const PixelRect& rect, TileFragments& out, Trace&& trace) const {
    constexpr int pw = PacketShape<W>::kWidth, ph = PacketShape<W>::kHeight;
    RayPacket<W> packet;
    for (int y = rect.y0; y < rect.y1; y += ph) {
      for (int x = rect.x0; x < rect.x1; x += pw) {
        makePacket(gen, x, y, rect, packet);
        for (int lane = 0; lane < W; ++lane) {
          if (!packet.active[lane]) continue;
          const Vec3f o(packet.ox[lane], packet.oy[lane], packet.oz[lane]);
          const Vec3f d(packet.dx[lane], packet.dy[lane], packet.dz[lane]);
          const size_t pixel = out.index(packet.px[lane], packet.py[lane]);
          float t0 = packet.tNear[lane];
          float t1 = out.tFarLimit ? std::min(packet.tFar[lane], out.tFarLimit[pixel]) : packet.tFar[lane];
          int face;
          ++out.rays;
          if (!clipToBox(o, d, clipLo_, clipHi_, t0, t1, face)) continue;
          trace(o, d, t0, t1, face < 0 ? -2 : face, pixel);
        }
      }
    }
  }

  std::shared_ptr<const Volume> volume_;
  ObjectDesc desc_;
  std::vector<Light> lights_;
  SurfaceKind kind_;
  Vec3d origin_;
  LocalPlanes planes_;
  Box3d bounds_;
  Vec3f clipLo_, clipHi_;
  const float* planePtr_[3];
  int64_t dims_[3];
  float minCell_ = 1.0f;
};

}  // namespace rs
