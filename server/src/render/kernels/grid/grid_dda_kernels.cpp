// Unaccelerated grid kernels (accel "none"): 3D DDA over every cell along the ray.
//   iso, semi iso: exact ray / trilinear-cell intersection (Marmitt et al. 2004),
//                  gradient normals, Phong shading, optional shadow rays (also by DDA);
//   mip:           maximum of trilinear samples at the cell exits (thesis 3.17).
// The baseline that the implicit kd-trees (thesis ch. 3) are measured against.
#include <limits>

#include "render/kernels/grid/grid_dda.h"
#include "render/kernels/grid/grid_kernel_base.h"
#include "render/kernels/grid/grid_dda_kernels.h"

namespace rs {
namespace {

constexpr int kPacket = 8;  // rays are generated 4x2; the DDA walks them one by one

template <typename T>
class GridSurfaceDda final : public GridKernelBase<T> {
 public:
  using Base = GridKernelBase<T>;
  GridSurfaceDda(std::shared_ptr<const Volume> v, const FieldData& f, const ObjectDesc& d,
                 const std::vector<Light>& l)
      : Base(std::move(v), d, l), iso_(float(d.iso.value)) {
    field_.view = GridView<T>(f.as<T>(), *this->volume_);
    field_.bind(this->planePtr_);
  }
  std::string describe() const override {
    return std::string("grid-") + renderModeName(this->desc_.mode) + "/none";
  }

  void renderTile(const RayGen& gen, const PixelRect& rect, TileFragments& out) const override {
    this->template forEachRay<kPacket>(gen, rect, out, [&](const Vec3f& o, const Vec3f& d, float t0, float t1,
                                                           int face, size_t pixel) {
      float t;
      Vec3f u;
      int64_t cell[3];
      if (!firstHit(o, d, t0, t1, this->kind_, t, u, cell)) return;
      const int clipFace = this->kind_ != SurfaceKind::kIso && t == t0 ? face : -1;
      this->writeHit(field_, pixel, out, o, d, t, cell[0], cell[1], cell[2], u, clipFace, gen, iso_,
                     Vec3f(this->desc_.material.color),
                     [&](const Vec3f& p, const Vec3f& dir) { return occluded(p, dir); });
      out.value[pixel] = iso_;
    });
  }

 private:
  bool firstHit(const Vec3f& o, const Vec3f& d, float t0, float t1, SurfaceKind kind, float& t, Vec3f& u,
                int64_t cell[3]) const {
    GridDda dda(this->planePtr_, this->dims_, o, d, t0, t1);
    CellSpan s;
    while (dda.next(s)) {
      if (this->hitCell(field_, s.i, s.j, s.k, o, d, s.tEnter, s.tExit, iso_, kind, t, u)) {
        cell[0] = s.i;
        cell[1] = s.j;
        cell[2] = s.k;
        return true;
      }
    }
    return false;
  }

  bool occluded(const Vec3f& p, const Vec3f& dir) const {
    float t0 = 0.0f, t1 = std::numeric_limits<float>::infinity();
    int face;
    if (!clipToBox(p, dir, this->clipLo_, this->clipHi_, t0, t1, face)) return false;
    float t;
    Vec3f u;
    int64_t cell[3];
    return firstHit(p, dir, t0, t1, this->kind_, t, u, cell);
  }

  ScalarCorners<T> field_;
  float iso_;
};

template <typename T>
class GridMipDda final : public GridKernelBase<T> {
 public:
  using Base = GridKernelBase<T>;
  GridMipDda(std::shared_ptr<const Volume> v, const FieldData& f, const ObjectDesc& d,
             const std::vector<Light>& l)
      : Base(std::move(v), d, l) {
    view_ = GridView<T>(f.as<T>(), *this->volume_, this->planes_);
    double lo, hi;
    valueWindow(f.range(), d, lo, hi);
    lo_ = float(lo);
    scale_ = hi > lo ? float(1.0 / (hi - lo)) : 0.0f;
  }
  std::string describe() const override { return "grid-mip/none"; }

  void renderTile(const RayGen& gen, const PixelRect& rect, TileFragments& out) const override {
    this->template forEachRay<kPacket>(gen, rect, out, [&](const Vec3f& o, const Vec3f& d, float t0, float t1,
                                                           int, size_t pixel) {
      GridDda dda(this->planePtr_, this->dims_, o, d, t0, t1);
      CellSpan s;
      float c[8];
      float best = -std::numeric_limits<float>::infinity(), bestT = 0.0f;
      bool first = true;
      while (dda.next(s)) {
        if (!view_.corners(s.i, s.j, s.k, c)) continue;
        Vec3f u, du;
        // Samples at the cell exits (and at the very first entry), thesis 3.17.
        if (first) {
          this->cellLocal(s.i, s.j, s.k, o + s.tEnter * d, d, u, du);
          u = glm::clamp(u, Vec3f(0.0f), Vec3f(1.0f));
          const float v = trilinear(c, u.x, u.y, u.z);
          if (v > best) best = v, bestT = s.tEnter;
          first = false;
        }
        this->cellLocal(s.i, s.j, s.k, o + s.tExit * d, d, u, du);
        u = glm::clamp(u, Vec3f(0.0f), Vec3f(1.0f));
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
    });
  }

 private:
  GridView<T> view_;
  float lo_ = 0.0f, scale_ = 1.0f;
};

}  // namespace

std::unique_ptr<ObjectRenderer> makeGridDdaRenderer(std::shared_ptr<const Volume> volume, const FieldData& field,
                                                    const ObjectDesc& desc, const std::vector<Light>& lights) {
  return visitScalar(field.type(), [&](auto tag) -> std::unique_ptr<ObjectRenderer> {
    using T = decltype(tag);
    if (desc.mode == RenderMode::kMip) return std::make_unique<GridMipDda<T>>(volume, field, desc, lights);
    return std::make_unique<GridSurfaceDda<T>>(volume, field, desc, lights);
  });
}

}  // namespace rs
