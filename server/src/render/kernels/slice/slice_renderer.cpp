#include "render/kernels/slice/slice_renderer.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "accel/tet/tet_locator.h"
#include "data/grid_sample.h"
#include "render/kernels/surface/surface_kernels.h"
#include "render/transformed_renderer.h"
#include "util/error.h"

namespace rs {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// A point a rounding outside the box is on its face (planes through a face, rays along it).
bool insideBox(const Box3d& b, const Vec3d& p) {
  for (int a = 0; a < 3; ++a) {
    const double pad = 1e-9 * std::max(1.0, std::abs(b.hi[a] - b.lo[a]));
    if (!(p[a] >= b.lo[a] - pad && p[a] <= b.hi[a] + pad)) return false;
  }
  return true;
}

Vec3d clampToBox(const Box3d& b, Vec3d p) {
  for (int a = 0; a < 3; ++a) p[a] = std::clamp(p[a], b.lo[a], b.hi[a]);
  return p;
}

void window(const ValueRange& r, const ObjectDesc& d, double& lo, double& hi) {
  lo = d.windowLo.value_or(r.valid() ? r.min : 0.0);
  hi = d.windowHi.value_or(r.valid() ? r.max : 1.0);
  if (!(hi > lo)) hi = lo + 1.0;
}

class SliceRenderer final : public ObjectRenderer {
 public:
  SliceRenderer(SliceSampler sampler, const ObjectDesc& desc)
      : sampler_(std::move(sampler)), planes_(slicePlanesOf(desc, sampler_.box())) {}

  Box3d worldBounds() const override {
    // The planes' parts inside the box: the box, cut to the plane's thickness for axis planes.
    Box3d b;
    for (const SlicePlane& s : planes_) {
      Box3d part = sampler_.box();
      if (s.axis >= 0) {
        const double v = s.point[size_t(s.axis)];
        if (!(v >= part.lo[s.axis] && v <= part.hi[s.axis])) continue;
        part.lo[s.axis] = part.hi[s.axis] = v;
      }
      b.extend(part);
    }
    return b;
  }

  void renderTile(const RayGen& gen, const PixelRect& rect, TileFragments& out) const override {
    const Vec3d origin = localOrigin();
    for (int y = rect.y0; y < rect.y1; ++y) {
      int32_t hint = -1;
      for (int x = rect.x0; x < rect.x1; ++x) {
        Vec3d o, d;
        gen.rayExact(x, y, o, d);
        o += origin;
        const size_t i = out.index(x, y);
        double tFar = double(gen.tFar);
        if (out.tFarLimit) tFar = std::min(tFar, double(out.tFarLimit[i]));
        double best = kInf, value = kNaN;
        for (const SlicePlane& s : planes_) {
          const double t = slicePlaneHit(s, o, d);
          if (!(t >= double(gen.tNear) && t <= tFar && t < best)) continue;
          const Vec3d p = o + t * d;
          const double v = sampler_.sample(p, hint);
          if (std::isnan(v)) continue;
          best = t;
          value = v;
        }
        ++out.rays;
        if (!(best < kInf)) continue;
        const Vec4d c = sampler_.color(value);
        out.depth[i] = float(best);
        for (int ch = 0; ch < 4; ++ch) out.rgba[i * 4 + size_t(ch)] = float(c[ch]);
        out.value[i] = float(value);
      }
    }
  }

  std::string describe() const override { return std::string(sampler_.labels() ? "slice/labels" : "slice"); }

 private:
  SliceSampler sampler_;
  std::vector<SlicePlane> planes_;
};

}  // namespace

std::vector<SlicePlane> slicePlanesOf(const ObjectDesc& desc, const Box3d& box) {
  if (!desc.slices.empty() || box.empty()) return desc.slices;
  std::vector<SlicePlane> out;
  for (int a = 0; a < 3; ++a) {
    SlicePlane s;
    s.axis = a;
    s.normal = Vec3d(0.0);
    s.normal[a] = 1.0;
    s.point = box.center();
    out.push_back(s);
  }
  return out;
}

double slicePlaneHit(const SlicePlane& s, const Vec3d& origin, const Vec3d& dir) {
  const double denom = glm::dot(s.normal, dir);
  if (denom == 0.0 || !std::isfinite(denom)) return kNaN;
  return glm::dot(s.normal, s.point - origin) / denom;
}

SliceSampler::SliceSampler(std::shared_ptr<const Volume> volume, const ObjectDesc& desc)
    : volume_(std::move(volume)),
      colormap_(objectColorMap(desc)) {
  const FieldData& f = volume_->fieldStep(desc.field, desc.timeStep);
  field_ = &f;
  labels_ = !desc.labels.empty();
  labelColors_ = desc.labelColors;
  shown_ = desc.labels;
  std::sort(shown_.begin(), shown_.end());
  box_ = volume_->bounds();
  if (desc.clipBox) box_ = box_.intersect(*desc.clipBox);
  worldBox_ = volume_->worldFromGrid ? boxToWorld(box_, *volume_->worldFromGrid) : box_;
  window(f.range(), desc, lo_, hi_);
}

SliceSampler::SliceSampler(std::shared_ptr<const TetLocator> locator, const ObjectDesc& desc)
    : locator_(std::move(locator)),
      colormap_(objectColorMap(desc)) {
  const MeshField& f = locator_->mesh().field(desc.field);
  field_ = &f;
  if (!locator_->mesh().regions.empty()) shown_ = desc.labels;
  std::sort(shown_.begin(), shown_.end());
  box_ = locator_->mesh().bounds();
  if (desc.clipBox) box_ = box_.intersect(*desc.clipBox);
  worldBox_ = box_;
  window(f.range(), desc, lo_, hi_);
}

double SliceSampler::sample(const Vec3d& world, int32_t& hint) const {
  // In the data's frame (a grid placed by its qform / sform), cut to its box.
  Vec3d p = volume_ ? volume_->gridPoint(world) : world;
  if (!insideBox(box_, p)) return kNaN;
  p = clampToBox(box_, p);
  if (volume_) {
    const FieldData& f = *static_cast<const FieldData*>(field_);
    if (!labels_) return sampleTrilinear(*volume_, f, p);
    const double v = sampleNearest(*volume_, f, p);
    if (!std::isfinite(v) || !std::binary_search(shown_.begin(), shown_.end(), int64_t(v))) return kNaN;
    return v;
  }
  int32_t tet = -1;
  std::array<double, 4> w{};
  if (!locator_->locate(p, tet, w, hint)) return kNaN;
  hint = tet;
  const TetMesh& m = locator_->mesh();
  if (!shown_.empty() && !std::binary_search(shown_.begin(), shown_.end(), int64_t(m.regions[size_t(tet)])))
    return kNaN;
  const MeshField& f = *static_cast<const MeshField*>(field_);
  const auto& t = m.tets[size_t(tet)];
  double v = 0.0;
  for (int k = 0; k < 4; ++k) {
    const double x = double(f.values[size_t(t[size_t(k)])]);
    if (!std::isfinite(x)) return kNaN;
    v += w[size_t(k)] * x;
  }
  return v;
}

Vec4d SliceSampler::color(double value) const {
  Vec3d rgb;
  if (labels_) {
    const Vec3f c = labelColors_.size() == 256 ? labelColors_[size_t(uint64_t(int64_t(value)) & 255u)] : labelColor(int64_t(value));
    rgb = Vec3d(c);
  } else {
    rgb = colormap_->map((value - lo_) / (hi_ - lo_));
  }
  return Vec4d(rgb, 1.0);
}

std::unique_ptr<ObjectRenderer> makeGridSliceRenderer(std::shared_ptr<const Volume> volume, const ObjectDesc& desc) {
  return std::make_unique<SliceRenderer>(SliceSampler(std::move(volume), desc), desc);
}

std::unique_ptr<ObjectRenderer> makeTetSliceRenderer(std::shared_ptr<const TetMesh> mesh, const ObjectDesc& desc,
                                                     AccelCache& cache) {
  mesh->field(desc.field);  // throws with the names that exist
  return std::make_unique<SliceRenderer>(SliceSampler(tetLocatorFor(mesh, cache), desc), desc);
}

}  // namespace rs
