// The surface renderer (surface_kernels.h): primary rays in packets through Embree's
// rtcIntersect1/4/8, shading per hit, shadow rays as packets through rtcOccluded1/4/8.
#include <embree3/rtcore.h>

#include <algorithm>
#include <cmath>
#include <optional>

#include "accel/accel_cache.h"
#include "accel/surface/surface_bvh.h"
#include "accel/tet/tet_locator.h"
#include "render/kernels/surface/embree_packets.h"
#include "render/kernels/surface/surface_kernels.h"
#include "render/ray_packet.h"
#include "render/shading/colormap.h"
#include "render/shading/phong.h"
#include "util/error.h"

namespace rs {

namespace {

using namespace surface;

// A grid field sampled at world points (color_data): the cell by the axis' scaling where it
// is regular, else by bisection of its planes; trilinear, or the nearest grid point. NaN
// outside the grid and where a corner used is not finite (cells with non-finite corners are
// empty, as in the grid kernels).
class GridSampler {
 public:
  GridSampler(const Volume& v, const FieldData& f, bool nearest) : v_(v), f_(f), nearest_(nearest) {
    for (int a = 0; a < 3; ++a) {
      regular_[a] = v.regular(a);
      lo_[a] = v.planes[size_t(a)].front();
      hi_[a] = v.planes[size_t(a)].back();
      invStep_[a] = double(v.dims[size_t(a)] - 1) / (hi_[a] - lo_[a]);
    }
  }

  double sample(const Vec3d& p) const {
    int64_t c[3];
    double w[3];
    for (int a = 0; a < 3; ++a) {
      if (!(p[a] >= lo_[a] && p[a] <= hi_[a])) return std::numeric_limits<double>::quiet_NaN();
      const auto& pl = v_.planes[size_t(a)];
      const int64_t last = v_.dims[size_t(a)] - 2;
      int64_t k;
      if (regular_[a]) {
        k = std::min<int64_t>(last, int64_t((p[a] - lo_[a]) * invStep_[a]));
      } else {
        k = std::min<int64_t>(last, int64_t(std::upper_bound(pl.begin(), pl.end(), p[a]) - pl.begin()) - 1);
      }
      k = std::max<int64_t>(0, k);
      c[a] = k;
      w[a] = std::clamp((p[a] - pl[size_t(k)]) / (pl[size_t(k) + 1] - pl[size_t(k)]), 0.0, 1.0);
    }
    const int64_t nx = v_.dims[0], nxy = v_.dims[0] * v_.dims[1];
    auto at = [&](int64_t i, int64_t j, int64_t k) { return f_.valueAt(uint64_t(i + nx * j + nxy * k)); };
    if (nearest_) {
      const double x = at(c[0] + (w[0] >= 0.5), c[1] + (w[1] >= 0.5), c[2] + (w[2] >= 0.5));
      return std::isfinite(x) ? x : std::numeric_limits<double>::quiet_NaN();
    }
    double sum = 0.0;
    for (int corner = 0; corner < 8; ++corner) {
      const int dx = corner & 1, dy = (corner >> 1) & 1, dz = corner >> 2;
      const double x = at(c[0] + dx, c[1] + dy, c[2] + dz);
      if (!std::isfinite(x)) return std::numeric_limits<double>::quiet_NaN();
      sum += x * (dx ? w[0] : 1.0 - w[0]) * (dy ? w[1] : 1.0 - w[1]) * (dz ? w[2] : 1.0 - w[2]);
    }
    return sum;
  }

 private:
  const Volume& v_;
  const FieldData& f_;
  bool nearest_;
  bool regular_[3];
  double lo_[3], hi_[3], invStep_[3];
};

class SurfaceRenderer final : public ObjectRenderer {
 public:
  SurfaceRenderer(std::shared_ptr<const TriMesh> mesh, const ObjectDesc& desc, const std::vector<Light>& lights,
                  std::shared_ptr<const SurfaceBvh> bvh, std::shared_ptr<const Volume> colorVolume,
                  std::shared_ptr<const TetLocator> colorMesh)
      : mesh_(std::move(mesh)), desc_(desc), lights_(lights), bvh_(std::move(bvh)),
        colormap_(objectColorMap(desc)),
        colorVolume_(std::move(colorVolume)), locator_(std::move(colorMesh)) {
    checkSurfaceObject(*mesh_, desc_, colorVolume_.get(), locator_ ? &locator_->mesh() : nullptr);
    if (locator_) {
      tetField_ = &locator_->mesh().field(desc_.tet.colorField);
      colorWindow(desc_, tetField_->range(), lo_, hi_);
    } else if (colorVolume_) {
      const FieldData& f = colorVolume_->fieldStep(desc_.tet.colorField, desc_.timeStep);
      sampler_.emplace(*colorVolume_, f, desc_.surface.nearest);
      const ValueRange r = f.range();
      colorWindow(desc_, r, lo_, hi_);
    } else if (!mesh_->fields.empty()) {
      field_ = &mesh_->field(desc_.field);
      const ValueRange r = field_->range();
      colorWindow(desc_, r, lo_, hi_);
    }
    bounds_ = surfaceObjectBounds(*mesh_, desc_);
    origin_ = bvh_->origin();
    if (desc_.clipBox) {
      clip_ = LocalBox{Vec3f(desc_.clipBox->lo - origin_), Vec3f(desc_.clipBox->hi - origin_)};
      const Box3d in = mesh_->bounds().intersect(*desc_.clipBox);
      const Vec3d size = in.hi - in.lo;
      empty_ = !(size.x > 0.0 && size.y > 0.0 && size.z > 0.0);  // as the grid and tet kernels
    }
    shadowOffset_ = float(0.01 * bvh_->meanEdge());
    packet_ = desc_.packet;
  }

  Box3d worldBounds() const override { return bounds_; }
  Vec3d localOrigin() const override { return origin_; }
  std::string describe() const override {
    return std::string("surface-") + renderModeName(desc_.mode) + "/" + SurfaceBvh::kName + " x" +
           std::to_string(packet_);
  }

  void renderTile(const RayGen& gen, const PixelRect& rect, TileFragments& out) const override {
    if (empty_) return;
    const int pw = packet_ == 8 ? 4 : packet_ == 4 ? 2 : 1, ph = packet_ / pw;
    Lanes l;
    l.n = packet_;
    int px[kMaxLanes], py[kMaxLanes];
    int32_t tetHint = -1;
    for (int y = rect.y0; y < rect.y1; y += ph)
      for (int x = rect.x0; x < rect.x1; x += pw) {
        int any = 0;
        for (int i = 0; i < l.n; ++i) {
          px[i] = x + i % pw;
          py[i] = y + i / pw;
          l.valid[i] = 0;
          if (!rect.contains(px[i], py[i])) continue;
          ++out.rays;
          Vec3f o, d;
          float t0, t1;
          pixelRay(gen, px[i], py[i], out, clip_, o, d, t0, t1);
          l.ox[i] = o.x, l.oy[i] = o.y, l.oz[i] = o.z;
          l.dx[i] = d.x, l.dy[i] = d.y, l.dz[i] = d.z;
          l.tnear[i] = t0;
          l.tfar[i] = t1;
          if (l.tnear[i] <= t1) l.valid[i] = -1, any = 1;
        }
        if (!any) continue;
        intersect(bvh_->scene(), l);
        shade(l, px, py, out, tetHint);
      }
  }

 private:
  // tetHint: the tet of the previous hit (color_data a tet mesh), for the locator's walk.
  void shade(const Lanes& l, const int* px, const int* py, TileFragments& out, int32_t& tetHint) const {
    Vec3f point[kMaxLanes], normal[kMaxLanes], toEye[kMaxLanes], facing[kMaxLanes];
    float value[kMaxLanes];
    uint8_t shadowed[kMaxLanes][kMaxLights] = {};
    const auto& normals = bvh_->normals();
    for (int i = 0; i < l.n; ++i) {
      if (l.prim[i] < 0) continue;
      const Vec3f d(l.dx[i], l.dy[i], l.dz[i]);
      const float t = l.tfar[i];
      point[i] = Vec3f(l.ox[i], l.oy[i], l.oz[i]) + t * d;
      toEye[i] = -glm::normalize(d);
      const size_t prim = size_t(l.prim[i]);
      const float u = l.u[i], v = l.v[i], w = 1.0f - u - v;
      const auto& cn = normals[prim];
      Vec3f n = w * cn[0] + u * cn[1] + v * cn[2];
      float len = glm::length(n);
      const Vec3f ng(l.ngx[i], l.ngy[i], l.ngz[i]);
      if (!(len > 1e-6f)) {  // corner normals that cancel: the triangle's own
        n = ng;
        len = glm::length(n);
      }
      normal[i] = len > 0.0f ? n / len : toEye[i];
      const float ngl = glm::length(ng);
      facing[i] = ngl > 0.0f ? ng / ngl : toEye[i];
      if (glm::dot(facing[i], toEye[i]) < 0.0f) facing[i] = -facing[i];
      value[i] = std::numeric_limits<float>::quiet_NaN();
      if (sampler_) {
        value[i] = float(sampler_->sample(origin_ + Vec3d(point[i])));
      } else if (locator_) {
        value[i] = float(locator_->sample(*tetField_, origin_ + Vec3d(point[i]), desc_.surface.nearest, &tetHint));
      } else if (field_) {
        const auto& tri = mesh_->triangles[prim];
        const auto& f = field_->values;
        value[i] = w * f[size_t(tri[0])] + u * f[size_t(tri[1])] + v * f[size_t(tri[2])];
      }
    }
    if (desc_.shadows) shadowRays(l, point, facing, shadowed);
    for (int i = 0; i < l.n; ++i) {
      if (l.prim[i] < 0) continue;
      const bool byValue = (field_ || sampler_ || locator_) && std::isfinite(value[i]);
      const Vec3f base = byValue ? Vec3f(colormap_.map((double(value[i]) - lo_) / (hi_ - lo_)))
                                 : Vec3f(desc_.material.color);
      const Vec3f c = shadePhong<float>(desc_.material, lights_, normal[i], toEye[i], base, shadowed[i]);
      const size_t p = out.index(px[i], py[i]);
      out.depth[p] = l.tfar[i];
      out.rgba[4 * p + 0] = c.r;
      out.rgba[4 * p + 1] = c.g;
      out.rgba[4 * p + 2] = c.b;
      out.rgba[4 * p + 3] = 1.0f;
      out.value[p] = value[i];
    }
  }

  // One packet of shadow rays per directional light, from the hits that face it; each starts
  // a hundredth of a mean triangle edge off the surface on the viewer's side (as the tet
  // kernels and the reference), so a triangle does not shadow itself.
  void shadowRays(const Lanes& l, const Vec3f* point, const Vec3f* facing,
                  uint8_t (*shadowed)[kMaxLights]) const {
    for (size_t li = 0; li < lights_.size() && li < kMaxLights; ++li) {
      if (lights_[li].type != Light::Type::kDirectional) continue;
      Vec3f towards = -glm::normalize(Vec3f(lights_[li].direction));
      for (int a = 0; a < 3; ++a)
        if (std::abs(towards[a]) < std::numeric_limits<float>::min()) towards[a] = 0.0f;
      Lanes s;
      s.n = l.n;
      bool any = false;
      for (int i = 0; i < l.n; ++i) {
        s.valid[i] = 0;
        if (l.prim[i] < 0 || glm::dot(facing[i], towards) <= 0.0f) continue;
        const Vec3f start = point[i] + shadowOffset_ * facing[i];
        s.ox[i] = start.x, s.oy[i] = start.y, s.oz[i] = start.z;
        s.dx[i] = towards.x, s.dy[i] = towards.y, s.dz[i] = towards.z;
        s.tnear[i] = 0.0f;
        s.tfar[i] = kInfF;
        s.valid[i] = -1;
        any = true;
      }
      if (!any) continue;
      uint8_t blocked[kMaxLanes];
      occluded(bvh_->scene(), s, blocked);
      for (int i = 0; i < l.n; ++i) shadowed[i][li] = blocked[i];
    }
  }

  std::shared_ptr<const TriMesh> mesh_;
  ObjectDesc desc_;
  std::vector<Light> lights_;
  std::shared_ptr<const SurfaceBvh> bvh_;
  ColorMap colormap_;
  const MeshField* field_ = nullptr;
  std::shared_ptr<const Volume> colorVolume_;
  std::optional<GridSampler> sampler_;
  std::shared_ptr<const TetLocator> locator_;  // color_data a tet mesh: its point locator
  const MeshField* tetField_ = nullptr;
  double lo_ = 0.0, hi_ = 1.0;
  Box3d bounds_;
  Vec3d origin_{0.0};
  std::optional<LocalBox> clip_;
  bool empty_ = false;
  float shadowOffset_ = 0.0f;
  int packet_ = 8;
};

}  // namespace

void checkSurfaceObject(const TriMesh& mesh, const ObjectDesc& desc, const Volume* colorVolume,
                        const TetMesh* colorMesh) {
  requireModeFor(desc.mode, DataKind::kSurface);
  if (desc.accel != AccelKind::kAuto)
    throw errorf("accel '", accelName(desc.accel), "' is for grids; surfaces use Embree's BVH (accel auto)");
  if (!desc.labels.empty()) throw Error("labels: surfaces have no regions");
  if (!desc.labelData.empty()) throw Error("label_data is for grids");
  if (desc.mode == RenderMode::kCasting) {
    if (colorMesh) throw Error("mode casting needs a grid as color_data (the filling simulation), not a tet mesh");
    if (!colorVolume) throw Error("mode casting needs color_data: the grid of the filling simulation");
    if (desc.shadows) throw Error("shadows: mode casting has no shadows yet");
    colorVolume->fieldStep(desc.casting.metalField, desc.timeStep);  // throws with the names / steps that exist
  }
  if (colorMesh) {
    colorMesh->field(desc.tet.colorField);  // throws with the names that exist
    if (desc.timeStep != 0)
      throw errorf("tet meshes have one time step; 'time' ", desc.timeStep, " does not exist (color_data is a tet mesh)");
  } else if (colorVolume) {
    colorVolume->fieldStep(desc.tet.colorField, desc.timeStep);  // throws with the names / steps that exist
  } else {
    if (!desc.surface.colorData.empty()) throw Error("color_data: the grid or tet mesh was not loaded");
    if (desc.timeStep != 0)
      throw errorf("surfaces have one time step; 'time' ", desc.timeStep, " does not exist (it picks color_data's)");
    if (!desc.tet.colorField.empty())
      throw Error("color_field of a surface names a field of its color_data; the surface's own point field is 'field'");
    if (desc.surface.nearest) throw Error("color_interpolation is for surfaces with color_data");
  }
  if (desc.tet.isoLines != 0 || desc.tet.meshEdges || desc.tet.meshClip)
    throw Error("iso_lines, mesh_edges and mesh_clip are for tet meshes");
  if (desc.packet != 1 && desc.packet != 4 && desc.packet != 8)
    throw errorf("packet ", desc.packet, ": surfaces trace packets of 1, 4 or 8 rays");
  if (mesh.fields.empty()) {
    if (!desc.field.empty())
      throw errorf("field '", desc.field, "': surface '", mesh.source, "' has no fields (it is drawn in its material colour)");
  } else {
    mesh.field(desc.field);  // throws with the names that exist
  }
}

Box3d surfaceObjectBounds(const TriMesh& mesh, const ObjectDesc& desc) {
  Box3d b = mesh.bounds();
  if (desc.clipBox) b = b.intersect(*desc.clipBox);
  return b;
}

std::shared_ptr<const SurfaceBvh> surfaceBvhFor(const std::shared_ptr<const TriMesh>& mesh, AccelCache& cache) {
  const std::string name = std::string(SurfaceBvh::kName) + " " + mesh->source;
  return cache.get<SurfaceBvh>(std::shared_ptr<const void>(mesh), nullptr, 0, name,
                               [&] { return SurfaceBvh::build(*mesh, mesh->bounds().lo); });
}

std::shared_ptr<const TetLocator> tetLocatorFor(const std::shared_ptr<const TetMesh>& mesh, AccelCache& cache) {
  return cache.get<TetLocator>(std::shared_ptr<const void>(mesh), nullptr, 0, "tet-locator " + mesh->source,
                               [&] { return TetLocator::build(mesh); });
}

std::unique_ptr<ObjectRenderer> makeSurfaceRenderer(std::shared_ptr<const TriMesh> mesh, const ObjectDesc& desc,
                                                    const std::vector<Light>& lights, AccelCache& cache,
                                                    std::shared_ptr<const Volume> colorVolume,
                                                    std::shared_ptr<StepShare> share,
                                                    std::shared_ptr<const TetMesh> colorMesh) {
  checkSurfaceObject(*mesh, desc, colorVolume.get(), colorMesh.get());
  auto bvh = surfaceBvhFor(mesh, cache);
  auto locator = colorMesh ? tetLocatorFor(colorMesh, cache) : nullptr;
  return makeSurfaceRenderer(std::move(mesh), desc, lights, std::move(bvh), std::move(colorVolume), std::move(share),
                             std::move(locator));
}

std::unique_ptr<ObjectRenderer> makeSurfaceRenderer(std::shared_ptr<const TriMesh> mesh, const ObjectDesc& desc,
                                                    const std::vector<Light>& lights,
                                                    std::shared_ptr<const SurfaceBvh> bvh,
                                                    std::shared_ptr<const Volume> colorVolume,
                                                    std::shared_ptr<StepShare> share,
                                                    std::shared_ptr<const TetLocator> colorMesh) {
  if (desc.mode == RenderMode::kCasting) {
    if (colorMesh) checkSurfaceObject(*mesh, desc, colorVolume.get(), &colorMesh->mesh());  // the clear error
    return makeCastingRenderer(std::move(mesh), desc, lights, std::move(bvh), std::move(colorVolume),
                               std::move(share));
  }
  return std::make_unique<SurfaceRenderer>(std::move(mesh), desc, lights, std::move(bvh), std::move(colorVolume),
                                           std::move(colorMesh));
}

}  // namespace rs
