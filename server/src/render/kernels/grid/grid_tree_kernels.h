// Grid kernels on the implicit kd-trees (thesis ch. 3): iso and semi iso surfacing (front
// to back, single rays or packets, optional shadow rays through the same tree) and MIP
// (highest maximum first, exact or with discretized grey levels, background threshold).
// Internal to render/kernels: grid_kernels.cpp instantiates these per scalar type.
#pragma once

#include <cmath>
#include <limits>

#include "accel/accel_cache.h"
#include "accel/grid/grid_trees.h"
#include "accel/grid/tree_traversal.h"
#include "render/kernels/grid/grid_kernel_base.h"
#include "render/shading/colormap.h"
#include "util/error.h"

namespace rs {
// Corners of cells as the trees' leaves see them.
// Labels: 1 where the label is selected, else 0; surfaces at 0.5 (thesis 3.10).
template <typename T>
struct LabelCorners {
  const T* data = nullptr;
  const uint8_t* selected = nullptr;  // by label key
  int64_t n[3] = {0, 0, 0};
  const float* planes[3] = {nullptr, nullptr, nullptr};
  void bind(const float* const p[3]) {
    for (int a = 0; a < 3; ++a) planes[a] = p[a];
  }
  float at(int64_t i, int64_t j, int64_t k) const {
    return selected[KeyTraits<T>::key(data[(k * n[1] + j) * n[0] + i])] ? 1.0f : 0.0f;
  }
  bool corners(int64_t i, int64_t j, int64_t k, float c[8]) const {
    for (int m = 0; m < 8; ++m) c[m] = at(i + (m & 1), j + ((m >> 1) & 1), k + ((m >> 2) & 1));
    return true;
  }
  Vec3f gradient(int64_t i, int64_t j, int64_t k, const Vec3f& u, float* scale = nullptr) const {
    return smoothGradient([this](int64_t a, int64_t b, int64_t c) { return at(a, b, c); }, n, planes, i, j, k, u,
                          scale);
  }
  // The selected label nearest to cell-local u (largest trilinear weight).
  T labelAt(int64_t i, int64_t j, int64_t k, const Vec3f& u) const {
    float best = -1.0f;
    T label = 0;
    for (int m = 0; m < 8; ++m) {
      const int a = m & 1, b = (m >> 1) & 1, c = (m >> 2) & 1;
      const T v = data[((k + c) * n[1] + j + b) * n[0] + i + a];
      if (!selected[KeyTraits<T>::key(v)]) continue;
      const float w = (a ? u.x : 1.0f - u.x) * (b ? u.y : 1.0f - u.y) * (c ? u.z : 1.0f - u.z);
      if (w > best) best = w, label = v;
    }
    return label;
  }
};

// Boolean fields kept as bits by the BitTree.
struct BitCorners {
  const BitTree* tree = nullptr;
  int64_t n[3] = {0, 0, 0};
  const float* planes[3] = {nullptr, nullptr, nullptr};
  void bind(const float* const p[3]) {
    for (int a = 0; a < 3; ++a) planes[a] = p[a];
  }
  float at(int64_t i, int64_t j, int64_t k) const { return tree->point(i, j, k) ? 1.0f : 0.0f; }
  bool corners(int64_t i, int64_t j, int64_t k, float c[8]) const {
    for (int m = 0; m < 8; ++m) c[m] = at(i + (m & 1), j + ((m >> 1) & 1), k + ((m >> 2) & 1));
    return true;
  }
  Vec3f gradient(int64_t i, int64_t j, int64_t k, const Vec3f& u, float* scale = nullptr) const {
    return smoothGradient([this](int64_t a, int64_t b, int64_t c) { return at(a, b, c); }, n, planes, i, j, k, u,
                          scale);
  }
};

// The key query of a surface kind at iso (see keys.h).
template <typename T>
KeyQuery surfaceQuery(SurfaceKind kind, double iso) {
  KeyQuery q;
  const uint64_t ceil = keyCeil<T>(iso);
  const int64_t floor = keyFloor<T>(iso);
  q.qLo = kind == SurfaceKind::kBelow ? 0 : ceil;
  q.qHi = kind == SurfaceKind::kAbove ? std::numeric_limits<uint64_t>::max()
          : floor < 0                 ? 0
                                      : uint64_t(floor);
  if (kind != SurfaceKind::kAbove && floor < 0) q.qLo = std::numeric_limits<uint64_t>::max();  // nothing
  return q;
}

// iso / semi iso on Tree, with leaves read through Corners.
template <typename T, typename Tree, typename Corners>
class GridTreeSurface final : public GridKernelBase<T> {
 public:
  using Base = GridKernelBase<T>;
  GridTreeSurface(std::shared_ptr<const Volume> v, const ObjectDesc& d, const std::vector<Light>& l,
                  std::shared_ptr<const Tree> tree, Corners corners, typename Tree::Query query, float iso,
                  std::string name)
      : Base(std::move(v), d, l), tree_(std::move(tree)), field_(corners), query_(std::move(query)), iso_(iso),
        name_(std::move(name)) {
    field_.bind(this->planePtr_);
    if constexpr (std::is_same_v<Corners, LabelCorners<T>>) field_.selected = query_.selected.data();
  }

  std::string describe() const override { return name_; }

  void renderTile(const RayGen& gen, const PixelRect& rect, TileFragments& out) const override {
    switch (this->desc_.packet) {
      case 1: return renderSingle(gen, rect, out);
      case 4: return renderPackets<4>(gen, rect, out);
      default: return renderPackets<8>(gen, rect, out);
    }
  }

 private:
  // Front-to-back traversal to the first leaf with a surface.
  bool firstHit(const Vec3f& o, const Vec3f& d, float t0, float t1, float& t, Vec3f& u, int32_t cell[3]) const {
    bool hit = false;
    traverseFrontToBack(*tree_, this->planePtr_, o, d, t0, t1, query_, [&](const LeafSpan& s) {
      if (!this->hitCell(field_, s.i, s.j, s.k, o, d, s.tEnter, s.tExit, iso_, this->kind_, t, u)) return false;
      cell[0] = s.i;
      cell[1] = s.j;
      cell[2] = s.k;
      hit = true;
      return true;
    });
    return hit;
  }

  bool occluded(const Vec3f& p, const Vec3f& dir) const {
    float t0 = 0.0f, t1 = std::numeric_limits<float>::infinity();
    int face;
    if (!clipToBox(p, dir, this->clipLo_, this->clipHi_, t0, t1, face)) return false;
    float t;
    Vec3f u;
    int32_t cell[3];
    return firstHit(p, dir, t0, t1, t, u, cell);
  }

  void shade(const RayGen& gen, TileFragments& out, size_t pixel, const Vec3f& o, const Vec3f& d, float t,
             float t0, int face, const int32_t cell[3], const Vec3f& u) const {
    const int clipFace = this->kind_ != SurfaceKind::kIso && t == t0 ? face : -1;
    Vec3f base(this->desc_.material.color);
    if constexpr (std::is_same_v<Corners, LabelCorners<T>>) {
      const T label = field_.labelAt(cell[0], cell[1], cell[2], u);
      base = objectLabelColor(this->desc_, int64_t(label));
      out.value[pixel] = float(label);
    } else {
      out.value[pixel] = iso_;
    }
    this->writeHit(field_, pixel, out, o, d, t, cell[0], cell[1], cell[2], u, clipFace, gen, iso_, base,
                   [&](const Vec3f& p, const Vec3f& dir) { return occluded(p, dir); });
  }

  void renderSingle(const RayGen& gen, const PixelRect& rect, TileFragments& out) const {
    this->template forEachRay<8>(gen, rect, out, [&](const Vec3f& o, const Vec3f& d, float t0, float t1, int face,
                                                     size_t pixel) {
      float t;
      Vec3f u;
      int32_t cell[3];
      if (firstHit(o, d, t0, t1, t, u, cell)) shade(gen, out, pixel, o, d, t, t0, face, cell, u);
    });
  }

  // W rays through the tree together (thesis 3.15: 2x2 packets); packets whose rays do not
  // share direction signs (near the axes) fall back to single rays.
  template <int W>
  void renderPackets(const RayGen& gen, const PixelRect& rect, TileFragments& out) const {
    using F = simd::Float<W>;
    using M = simd::Mask<W>;
    constexpr int pw = PacketShape<W>::kWidth, ph = PacketShape<W>::kHeight;
    RayPacket<W> packet;
    for (int y = rect.y0; y < rect.y1; y += ph) {
      for (int x = rect.x0; x < rect.x1; x += pw) {
        makePacket(gen, x, y, rect, packet);
        F n = packet.tNear, f = packet.tFar;
        M active = packet.active;
        int faces[W];
        size_t pixels[W];
        Vec3f os[W], ds[W];
        for (int lane = 0; lane < W; ++lane) {
          if (!active[lane]) continue;
          os[lane] = Vec3f(packet.ox[lane], packet.oy[lane], packet.oz[lane]);
          ds[lane] = Vec3f(packet.dx[lane], packet.dy[lane], packet.dz[lane]);
          pixels[lane] = out.index(packet.px[lane], packet.py[lane]);
          float t0 = n[lane], t1 = f[lane];
          if (out.tFarLimit) t1 = std::min(t1, out.tFarLimit[pixels[lane]]);
          ++out.rays;
          if (!clipToBox(os[lane], ds[lane], this->clipLo_, this->clipHi_, t0, t1, faces[lane])) {
            active.set(lane, false);
            continue;
          }
          if (faces[lane] < 0) faces[lane] = -2;
          n.set(lane, t0);
          f.set(lane, t1);
        }
        if (simd::none(active)) continue;
        const F o[3] = {packet.ox, packet.oy, packet.oz}, d[3] = {packet.dx, packet.dy, packet.dz};
        const F t0s = n;
        if (!packetTraversable<W>(d, active)) {
          for (int lane = 0; lane < W; ++lane) {
            if (!active[lane]) continue;
            float t;
            Vec3f u;
            int32_t cell[3];
            if (firstHit(os[lane], ds[lane], n[lane], f[lane], t, u, cell))
              shade(gen, out, pixels[lane], os[lane], ds[lane], t, t0s[lane], faces[lane], cell, u);
          }
          continue;
        }
        float hitT[W];
        Vec3f hitU[W];
        int32_t hitCellIdx[W][3];
        M hit(false);
        traversePacket<W>(*tree_, this->planePtr_, o, d, n, f, active, query_,
                          [&](const LeafSpan& s, const F& nn, const F& ff, M lanes) {
                            M done(false);
                            float c[8];  // one load of the corners for all rays
                            if (!field_.corners(s.i, s.j, s.k, c) || !cellMayHold(c, iso_, this->kind_))
                              return done;
                            F u0[3], du[3];
                            this->template cellLocalPacket<W>(s.i, s.j, s.k, o, d, nn, u0, du);
                            const M may = cellSurfaceMay<W>(c, u0, du, ff - nn, iso_, this->kind_, lanes);
                            for (int lane = 0; lane < W; ++lane) {
                              if (!may[lane]) continue;
                              float t;
                              Vec3f u;
                              if (!this->hitCorners(c, s.i, s.j, s.k, os[lane], ds[lane], nn[lane], ff[lane], iso_,
                                                    this->kind_, t, u))
                                continue;
                              hitT[lane] = t;
                              hitU[lane] = u;
                              hitCellIdx[lane][0] = s.i;
                              hitCellIdx[lane][1] = s.j;
                              hitCellIdx[lane][2] = s.k;
                              done.set(lane, true);
                            }
                            hit |= done;
                            return done;
                          });
        for (int lane = 0; lane < W; ++lane)
          if (hit[lane])
            shade(gen, out, pixels[lane], os[lane], ds[lane], hitT[lane], t0s[lane], faces[lane], hitCellIdx[lane],
                  hitU[lane]);
      }
    }
  }

  std::shared_ptr<const Tree> tree_;
  Corners field_;
  typename Tree::Query query_;
  float iso_;
  std::string name_;
};

// MIP on a tree holding maxima (thesis 3.17, Alg. 11): the exact maximum of the trilinear
// field in every cell visited (the thesis samples at cell exits; the DDA baseline still
// does), highest maximum first; with N grey levels nodes that cannot raise the displayed
// level are skipped.
template <typename T, typename Tree>
class GridTreeMip final : public GridKernelBase<T> {
 public:
  using Base = GridKernelBase<T>;
  GridTreeMip(std::shared_ptr<const Volume> v, const FieldData& field, const ObjectDesc& d,
              const std::vector<Light>& l, std::shared_ptr<const Tree> tree, std::string name)
      : Base(std::move(v), d, l), tree_(std::move(tree)), name_(std::move(name)) {
    view_ = GridView<T>(field.as<T>(), *this->volume_, this->planes_);
    double lo, hi;
    valueWindow(field.range(), d, lo, hi);
    lo_ = float(lo);
    hi_ = float(hi);
    scale_ = hi > lo ? float(1.0 / (hi - lo)) : 0.0f;
    levels_ = d.mip.levels;
    threshold_ = d.mip.threshold ? float(*d.mip.threshold) : -std::numeric_limits<float>::infinity();
    fieldMax_ = float(field.range().max);
    uniform_ = uniformSpacing(*this->volume_, inv_);
  }
  std::string describe() const override { return name_; }

  void renderTile(const RayGen& gen, const PixelRect& rect, TileFragments& out) const override {
    this->template forEachRay<8>(gen, rect, out, [&](const Vec3f& o, const Vec3f& d, float t0, float t1, int,
                                                     size_t pixel) { trace(o, d, t0, t1, pixel, out); });
  }

 private:
  // The field at o + t d (trilinear in the cell holding it), or -inf outside data.
  float valueAt(const Vec3f& o, const Vec3f& d, float t) const {
    const Vec3f p = o + t * d;
    int64_t cell[3];
    for (int a = 0; a < 3; ++a) {
      const float* pl = this->planePtr_[a];
      // Uniform planes: the cell from the grid coordinate (a neighbour at a face by rounding
      // gives the same value: the field is continuous and u is clamped to the cell).
      const int64_t i = uniform_ ? int64_t(std::floor((p[a] - pl[0]) * inv_[a]))
                                 : int64_t(std::upper_bound(pl, pl + this->dims_[a], p[a]) - pl) - 1;
      cell[a] = std::clamp<int64_t>(i, 0, this->dims_[a] - 2);
    }
    float c[8];
    if (!view_.corners(cell[0], cell[1], cell[2], c)) return -std::numeric_limits<float>::infinity();
    Vec3f u, du;
    this->cellLocal(cell[0], cell[1], cell[2], p, d, u, du);
    u = glm::clamp(u, Vec3f(0.0f), Vec3f(1.0f));
    return trilinear(c, u.x, u.y, u.z);
  }

  // Grey levels (thesis 3.17): the window is cut into N levels of width w and a maximum
  // is shown as the lower boundary of its level, so a ray only needs nodes whose maximum
  // reaches the next boundary. That prunes values within a level (background noise below
  // the first boundary among them) and absorbs the one-bit rounding of the optimized
  // trees' maxima. Error: less than one level (w), never more.
  float levelOf(float v) const {  // lower boundary of v's level
    const float x = std::floor((v - lo_) * scale_ * float(levels_));
    return lo_ + std::max(0.0f, x) / (scale_ * float(levels_));
  }

  // Keys of nodes that can still change the result: maximum > current (exact), or >= the
  // next level boundary. The optimized trees round maxima up by up to one key step (the
  // bit they store the child flag in); exact MIP on them skips nodes that could raise the
  // maximum by at most that step, so its error bound grows by one key step (1/255 of
  // the range for uint8, an ulp for float32), well below the cell-exit sampling error.
  uint64_t needed(float current) const {
    const uint64_t exact = uint64_t(keyFloor<T>(current) + 1 + Tree::kMaxSlack);
    if (levels_ <= 0 || scale_ == 0.0f) return exact;
    const float next = levelOf(current) + 1.0f / (scale_ * float(levels_));
    return std::max(exact, keyCeil<T>(double(next) - 1e-6 * double(hi_ - lo_)));
  }

  // The maximum of the trilinear field along the ray inside a cell: the cubic of
  // Marmitt et al. at the segment's ends and its interior extrema (exact, unlike samples
  // at the cell exits; the traversal visits few cells, so it costs little). t: where.
  float cellMax(const float c[8], int64_t i, int64_t j, int64_t k, const Vec3f& o, const Vec3f& d, float tEnter,
                float tExit, float& t) const {
    Vec3f u0, du;
    this->cellLocal(i, j, k, o + tEnter * d, d, u0, du);
    const Cubic f = cellCubic(c, u0, du, 0.0f);
    const float sMax = tExit - tEnter;
    float best = f.eval(0.0f), at = 0.0f;
    const float e = f.eval(sMax);
    if (e > best) best = e, at = sMax;
    const float qa = 3.0f * f.a, qb = 2.0f * f.b, qc = f.c;
    float crit[2];
    int n = 0;
    if (qa != 0.0f) {
      const float disc = qb * qb - 4.0f * qa * qc;
      if (disc >= 0.0f) {
        const float q = -0.5f * (qb + std::copysign(std::sqrt(disc), qb));
        crit[n++] = q / qa;
        if (q != 0.0f) crit[n++] = qc / q;
      }
    } else if (qb != 0.0f) {
      crit[n++] = -qc / qb;
    }
    for (int m = 0; m < n; ++m) {
      if (!(crit[m] > 0.0f && crit[m] < sMax)) continue;
      const float v = f.eval(crit[m]);
      if (v > best) best = v, at = crit[m];
    }
    t = tEnter + at;
    // The trilinear field never leaves the corners' range: clamp rounding overshoot.
    float lo = c[0], hi = c[0];
    for (int m = 1; m < 8; ++m) lo = std::min(lo, c[m]), hi = std::max(hi, c[m]);
    return std::clamp(best, lo, hi);
  }

  void trace(const Vec3f& o, const Vec3f& d, float t0, float t1, size_t pixel, TileFragments& out) const {
    // A lower bound of the ray's maximum to start from: any value on the ray is one. Alg. 11
    // starts from the value at the ray's entry; the values at the depths where the
    // neighbouring rays found their maxima are usually far higher (neighbouring rays pass by
    // the same bright structure), so the traversal skips from the start every node that
    // cannot exceed them.
    float best = valueAt(o, d, t0), bestT = t0;
    auto seed = [&](float t) {
      if (!(t > t0 && t < t1)) return;
      const float v = valueAt(o, d, t);
      if (v > best) best = v, bestT = t;
    };
    // The pixels left of and above this one in the tile, rendered before it (depth: where
    // their maximum is; +inf where they showed nothing).
    const size_t stride = size_t(out.stride);
    if (pixel % stride != 0) seed(out.depth[pixel - 1]);
    if (pixel >= stride) seed(out.depth[pixel - stride]);
    // current: what a node must exceed to matter (the running maximum, at least the
    // background threshold).
    float current = std::max(best, threshold_);
    KeyQuery q;
    q.qHi = std::numeric_limits<uint64_t>::max();
    q.qLo = needed(current);
    // A ray whose maximum reached the field's maximum (or its level) is done: nothing can
    // raise it, although stored maxima are rounded up.
    const float done = levels_ > 0 ? levelOf(fieldMax_) : fieldMax_;
    if (current >= done) q.qLo = q.qHi;
    traverseMaxFirst(*tree_, this->planePtr_, o, d, t0, t1, q, [](const auto& node) { return node.hi; },
                     [&](const LeafSpan& s) {
                       float c[8];
                       if (!view_.corners(s.i, s.j, s.k, c)) return false;
                       float at;
                       const float v = cellMax(c, s.i, s.j, s.k, o, d, s.tEnter, s.tExit, at);
                       if (v > best) best = v, bestT = at;
                       if (v > current) {
                         current = v;
                         q.qLo = needed(current);
                       }
                       return (levels_ > 0 ? levelOf(current) : current) >= done;
                     });
    if (!(best > threshold_)) return;
    const float shown = levels_ > 0 ? levelOf(best) : best;
    const float g = std::clamp((shown - lo_) * scale_, 0.0f, 1.0f);
    if (g <= 0.0f) return;
    out.depth[pixel] = bestT;
    for (int ch = 0; ch < 4; ++ch) out.rgba[pixel * 4 + size_t(ch)] = g;
    out.value[pixel] = shown;
  }

  std::shared_ptr<const Tree> tree_;
  std::string name_;
  GridView<T> view_;
  float lo_ = 0.0f, hi_ = 1.0f, scale_ = 1.0f, threshold_ = 0.0f, fieldMax_ = 0.0f;
  int levels_ = 0;
  bool uniform_ = false;
  float inv_[3] = {1.0f, 1.0f, 1.0f};  // 1 / spacing per axis when uniform_
};

}  // namespace rs
