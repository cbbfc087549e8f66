// Reference slices (render/kernels/slice/slice_renderer.h): per ray every plane intersected in
// double, the nearest inside the object's box (clip box applied, a relative 1e-9 of slack)
// where the field has a value; the value by data/grid_sample.h (grids) or by barycentric
// weights recomputed here in the tet the locator finds (tets); the colour map evaluated at
// the value. Its own ray-plane test, box test, label selection and colouring.
#include <algorithm>
#include <cmath>
#include <set>

#include "accel/tet/tet_locator.h"
#include "data/grid_sample.h"
#include "render/kernels/slice/slice_renderer.h"
#include "render/reference/reference_renderer.h"
#include "render/shading/colormap.h"
#include "render/transformed_renderer.h"

namespace rs {

namespace {

class RefSlice final : public ReferenceObject {
 public:
  RefSlice(const DataSet& data, const ObjectDesc& desc)
      : desc_(desc), volume_(data.volume), colormap_(objectColorMap(desc)) {
    ValueRange r;
    if (volume_) {
      field_ = &volume_->fieldStep(desc.field, desc.timeStep);
      r = field_->range();
      box_ = volume_->bounds();
      labels_ = !desc.labels.empty();
    } else {
      locator_ = std::make_shared<const TetLocator>(TetLocator::build(data.mesh));
      meshField_ = &data.mesh->field(desc.field);
      r = meshField_->range();
      box_ = data.mesh->bounds();
      regions_ = !data.mesh->regions.empty() && !desc.labels.empty();
    }
    shown_.insert(desc.labels.begin(), desc.labels.end());
    if (desc.clipBox) box_ = box_.intersect(*desc.clipBox);
    lo_ = desc.windowLo.value_or(r.valid() ? r.min : 0.0);
    hi_ = desc.windowHi.value_or(r.valid() ? r.max : 1.0);
    if (!(hi_ > lo_)) hi_ = lo_ + 1.0;
    worldBox_ = volume_ && volume_->worldFromGrid ? boxToWorld(box_, *volume_->worldFromGrid) : box_;
    planes_ = slicePlanesOf(desc, worldBox_);
  }

  Box3d worldBounds() const override { return worldBox_; }
  bool opaque() const override { return true; }

  RefFragment trace(const Ray3d& ray, double tNear, double tFar, const RefView&) const override {
    RefFragment best;
    for (const SlicePlane& s : planes_) {
      const double dn = s.normal.x * ray.dir.x + s.normal.y * ray.dir.y + s.normal.z * ray.dir.z;
      if (dn == 0.0) continue;
      const Vec3d q = s.point - ray.origin;
      const double t = (s.normal.x * q.x + s.normal.y * q.y + s.normal.z * q.z) / dn;
      if (!(t >= tNear && t <= tFar && t < best.t)) continue;
      Vec3d p = ray.origin + t * ray.dir;
      if (volume_) p = volume_->gridPoint(p);  // the grid's own frame
      bool inside = true;
      for (int a = 0; a < 3; ++a) {
        const double slack = 1e-9 * std::max(1.0, box_.hi[a] - box_.lo[a]);
        if (p[a] < box_.lo[a] - slack || p[a] > box_.hi[a] + slack) inside = false;
        p[a] = std::min(std::max(p[a], box_.lo[a]), box_.hi[a]);
      }
      if (!inside) continue;
      const double v = value(p);
      if (std::isnan(v)) continue;
      best.t = t;
      best.value = v;
      const Vec3d rgb = labels_ ? Vec3d(objectLabelColor(desc_, int64_t(v))) : colormap_.map((v - lo_) / (hi_ - lo_));
      best.rgba = Vec4d(rgb, 1.0);
    }
    return best;
  }

 private:
  double value(const Vec3d& p) const {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    if (volume_) {
      if (!labels_) return sampleTrilinear(*volume_, *field_, p);
      const double v = sampleNearest(*volume_, *field_, p);
      return std::isfinite(v) && shown_.count(int64_t(v)) ? v : nan;
    }
    int32_t tet = -1;
    std::array<double, 4> unused{};
    if (!locator_->locate(p, tet, unused)) return nan;
    const TetMesh& m = locator_->mesh();
    if (regions_ && !shown_.count(int64_t(m.regions[size_t(tet)]))) return nan;
    const auto& t = m.tets[size_t(tet)];
    std::array<double, 4> w{};
    if (!tetBarycentric(m.points[size_t(t[0])], m.points[size_t(t[1])], m.points[size_t(t[2])],
                        m.points[size_t(t[3])], p, w))
      return nan;
    double v = 0.0;
    for (int k = 0; k < 4; ++k) {
      const double x = double(meshField_->values[size_t(t[size_t(k)])]);
      if (!std::isfinite(x)) return nan;
      v += w[size_t(k)] * x;
    }
    return v;
  }

  ObjectDesc desc_;
  std::shared_ptr<const Volume> volume_;
  const FieldData* field_ = nullptr;
  std::shared_ptr<const TetLocator> locator_;
  const MeshField* meshField_ = nullptr;
  bool labels_ = false, regions_ = false;
  std::set<int64_t> shown_;
  Box3d box_, worldBox_;
  double lo_ = 0.0, hi_ = 1.0;
  ColorMap colormap_;
  std::vector<SlicePlane> planes_;
};

}  // namespace

std::unique_ptr<ReferenceObject> makeReferenceSlice(const DataSet& data, const ObjectDesc& desc) {
  return std::make_unique<RefSlice>(data, desc);
}

}  // namespace rs
