// Unaccelerated grid kernels (accel "none"): 3D DDA over every cell along the ray.
//   iso: exact ray / trilinear-cell intersection (Marmitt et al. 2004), gradient normals,
//        Phong shading;
//   mip: maximum of trilinear samples at the cell exits (thesis 3.17).
// The baseline that the implicit kd-trees (thesis ch. 3) are measured against.
#include <limits>

#include "render/kernels/grid_dda.h"
#include "render/kernels/grid_kernels.h"
#include "render/kernels/grid_view.h"
#include "render/kernels/iso_cubic.h"
#include "render/shading/phong.h"
#include "util/error.h"

namespace rs {
namespace {

constexpr int kPacket = 8;  // 4x2 rays: one AVX2 register per coordinate

// Shared set-up of the grid kernels: local planes, the clip box in the local frame.
template <typename T>
class GridKernelBase : public ObjectRenderer {
 public:
  GridKernelBase(std::shared_ptr<const Volume> volume, const FieldData& field,
                 const ObjectDesc& desc, const std::vector<Light>& lights)
      : volume_(std::move(volume)), desc_(desc), lights_(lights) {
    origin_ = volume_->bounds().lo;
    planes_ = LocalPlanes(*volume_, origin_);
    view_ = GridView<T>(field.as<T>(), *volume_, planes_);
    bounds_ = gridObjectBounds(*volume_, desc_);
    clipLo_ = Vec3f(bounds_.lo - origin_);
    clipHi_ = Vec3f(bounds_.hi - origin_);
    for (int a = 0; a < 3; ++a) planePtr_[a] = planes_.p[a].data();
    for (int a = 0; a < 3; ++a) dims_[a] = volume_->dims[size_t(a)];
  }
  Box3d worldBounds() const override { return bounds_; }
  Vec3d localOrigin() const override { return origin_; }

  void renderTile(const RayGen& gen, const PixelRect& rect, TileFragments& out) const override {
    constexpr int pw = PacketShape<kPacket>::kWidth, ph = PacketShape<kPacket>::kHeight;
    RayPacket<kPacket> packet;
    for (int y = rect.y0; y < rect.y1; y += ph) {
      for (int x = rect.x0; x < rect.x1; x += pw) {
        makePacket(gen, x, y, rect, packet);
        for (int lane = 0; lane < kPacket; ++lane) {
          if (!packet.active[lane]) continue;
          const Vec3f o(packet.ox[lane], packet.oy[lane], packet.oz[lane]);
          const Vec3f d(packet.dx[lane], packet.dy[lane], packet.dz[lane]);
          const size_t pixel = out.index(packet.px[lane], packet.py[lane]);
          const float tFar = out.tFarLimit ? std::min(packet.tFar[lane], out.tFarLimit[pixel])
                                           : packet.tFar[lane];
          trace(o, d, packet.tNear[lane], tFar, pixel, out);
          ++out.rays;
        }
      }
    }
  }

 protected:
  virtual void trace(const Vec3f& o, const Vec3f& d, float tNear, float tFar, size_t pixel,
                     TileFragments& out) const = 0;

  // Clips [tNear, tFar] to the clip box (which lies inside the grid); false: miss.
  bool clip(const Vec3f& o, const Vec3f& d, float& t0, float& t1) const {
    for (int a = 0; a < 3; ++a) {
      if (d[a] == 0.0f) {
        if (o[a] < clipLo_[a] || o[a] > clipHi_[a]) return false;
        continue;
      }
      const float inv = 1.0f / d[a];
      float ta = (clipLo_[a] - o[a]) * inv, tb = (clipHi_[a] - o[a]) * inv;
      if (ta > tb) std::swap(ta, tb);
      t0 = std::max(t0, ta);
      t1 = std::min(t1, tb);
    }
    return t0 <= t1;
  }

  // Cell-local coordinates of point p in cell (i, j, k) and the ray direction per unit.
  // Coordinates within kSnap of a face are put on it: points where the ray crosses a face
  // then interpolate exactly the face's values, so a surface touching a face (iso equal
  // to voxel values, one-voxel sheets) is found at the crossing, not missed by rounding.
  void cellLocal(const CellSpan& s, const Vec3f& p, const Vec3f& d, Vec3f& u, Vec3f& du) const {
    constexpr float kSnap = 1e-5f;  // cell fractions; ~100x float rounding of the entry point
    const int64_t idx[3] = {s.i, s.j, s.k};
    for (int a = 0; a < 3; ++a) {
      const float lo = planePtr_[a][idx[a]], hi = planePtr_[a][idx[a] + 1];
      const float inv = 1.0f / (hi - lo);
      u[a] = (p[a] - lo) * inv;
      if (std::abs(u[a]) < kSnap) u[a] = 0.0f;
      if (std::abs(u[a] - 1.0f) < kSnap) u[a] = 1.0f;
      du[a] = d[a] * inv;
    }
  }

  std::shared_ptr<const Volume> volume_;
  ObjectDesc desc_;
  std::vector<Light> lights_;
  Vec3d origin_;
  LocalPlanes planes_;
  GridView<T> view_;
  Box3d bounds_;
  Vec3f clipLo_, clipHi_;
  const float* planePtr_[3];
  int64_t dims_[3];
};

template <typename T>
class GridIsoDda final : public GridKernelBase<T> {
 public:
  using Base = GridKernelBase<T>;
  GridIsoDda(std::shared_ptr<const Volume> v, const FieldData& f, const ObjectDesc& d,
             const std::vector<Light>& l)
      : Base(std::move(v), f, d, l), iso_(float(d.iso)) {}
  std::string describe() const override { return "grid-iso/none"; }

 private:
  void trace(const Vec3f& o, const Vec3f& d, float t0, float t1, size_t pixel,
             TileFragments& out) const override {
    if (!this->clip(o, d, t0, t1)) return;
    GridDda dda(this->planePtr_, this->dims_, o, d, t0, t1);
    CellSpan s;
    float c[8];
    while (dda.next(s)) {
      if (!this->view_.corners(s.i, s.j, s.k, c)) continue;
      float lo = c[0], hi = c[0];
      for (int n = 1; n < 8; ++n) {
        lo = std::min(lo, c[n]);
        hi = std::max(hi, c[n]);
      }
      if (iso_ < lo || iso_ > hi) continue;
      Vec3f u0, du;
      this->cellLocal(s, o + s.tEnter * d, d, u0, du);
      float root;
      if (!firstRoot(cellCubic(c, u0, du, iso_), s.tExit - s.tEnter, root)) continue;
      const float t = s.tEnter + root;
      const Vec3f u = glm::clamp(u0 + root * du, Vec3f(0.0f), Vec3f(1.0f));
      Vec3f g = this->view_.gradient(s.i, s.j, s.k, u.x, u.y, u.z);
      const Vec3f toEye = -glm::normalize(d);
      const float len = glm::length(g);
      const Vec3f n = len > 0.0f ? g / len : toEye;  // plateau: face the viewer
      const Vec3f color = shadePhong<float>(this->desc_.material, this->lights_, n, toEye,
                                            Vec3f(this->desc_.material.color));
      out.depth[pixel] = t;
      out.rgba[pixel * 4 + 0] = color.r;
      out.rgba[pixel * 4 + 1] = color.g;
      out.rgba[pixel * 4 + 2] = color.b;
      out.rgba[pixel * 4 + 3] = 1.0f;
      out.value[pixel] = iso_;
      return;
    }
  }

  float iso_;
};

template <typename T>
class GridMipDda final : public GridKernelBase<T> {
 public:
  using Base = GridKernelBase<T>;
  GridMipDda(std::shared_ptr<const Volume> v, const FieldData& f, const ObjectDesc& d,
             const std::vector<Light>& l)
      : Base(std::move(v), f, d, l) {
    double lo, hi;
    valueWindow(f.range(), d, lo, hi);
    lo_ = float(lo);
    scale_ = hi > lo ? float(1.0 / (hi - lo)) : 0.0f;
  }
  std::string describe() const override { return "grid-mip/none"; }
  bool opaque() const override { return false; }

 private:
  void trace(const Vec3f& o, const Vec3f& d, float t0, float t1, size_t pixel,
             TileFragments& out) const override {
    if (!this->clip(o, d, t0, t1)) return;
    GridDda dda(this->planePtr_, this->dims_, o, d, t0, t1);
    CellSpan s;
    float c[8];
    float best = -std::numeric_limits<float>::infinity(), bestT = 0.0f;
    bool first = true;
    while (dda.next(s)) {
      if (!this->view_.corners(s.i, s.j, s.k, c)) continue;
      Vec3f u0, du;
      // Samples at the cell exits (and at the very first entry), thesis 3.17.
      if (first) {
        this->cellLocal(s, o + s.tEnter * d, d, u0, du);
        const Vec3f u = glm::clamp(u0, Vec3f(0.0f), Vec3f(1.0f));
        const float v = trilinear(c, u.x, u.y, u.z);
        if (v > best) best = v, bestT = s.tEnter;
        first = false;
      }
      this->cellLocal(s, o + s.tExit * d, d, u0, du);
      const Vec3f u = glm::clamp(u0, Vec3f(0.0f), Vec3f(1.0f));
      const float v = trilinear(c, u.x, u.y, u.z);
      if (v > best) best = v, bestT = s.tExit;
    }
    if (first) return;  // no valid cell
    const float g = std::clamp((best - lo_) * scale_, 0.0f, 1.0f);
    if (g <= 0.0f) return;
    out.depth[pixel] = bestT;
    // White emission with coverage g (premultiplied): over black it is the grey level.
    for (int ch = 0; ch < 4; ++ch) out.rgba[pixel * 4 + size_t(ch)] = g;
    out.value[pixel] = best;
  }

  float lo_ = 0.0f, scale_ = 1.0f;
};

}  // namespace

Box3d gridObjectBounds(const Volume& volume, const ObjectDesc& desc) {
  Box3d b = volume.bounds();
  if (desc.clipBox) b = b.intersect(*desc.clipBox);
  return b;
}

void valueWindow(const ValueRange& range, const ObjectDesc& desc, double& lo, double& hi) {
  lo = desc.windowLo.value_or(range.valid() ? range.min : 0.0);
  hi = desc.windowHi.value_or(range.valid() ? range.max : 1.0);
}

std::unique_ptr<ObjectRenderer> makeGridRenderer(std::shared_ptr<const Volume> volume,
                                                 const ObjectDesc& desc,
                                                 const std::vector<Light>& lights) {
  const FieldData& field = volume->fieldStep(desc.field, desc.timeStep);
  if (desc.accel != AccelKind::kNone && desc.accel != AccelKind::kAuto)
    throw errorf("accel '", accelName(desc.accel), "' is not available for grids");
  return visitScalar(field.type(), [&](auto tag) -> std::unique_ptr<ObjectRenderer> {
    using T = decltype(tag);
    switch (desc.mode) {
      case RenderMode::kIso:
        return std::make_unique<GridIsoDda<T>>(volume, field, desc, lights);
      case RenderMode::kMip:
        return std::make_unique<GridMipDda<T>>(volume, field, desc, lights);
      default:
        throw errorf("mode '", renderModeName(desc.mode), "' is not available for grids (iso, mip)");
    }
  });
}

}  // namespace rs
