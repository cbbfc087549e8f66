// Reference for triangle surfaces: the nearest triangle along the ray in double precision
// (Moller-Trumbore whose edge tests accept kEdgeSlack beyond the edges, so a ray through a
// shared edge hits: rounding alone lets it miss both triangles), found
// through a median-split BVH over triangle centroids. Shading follows the fast path's
// conventions (render/kernels/surface/surface_kernels.h): corner normals interpolated by
// the hit's barycentrics (the geometric normal where they cancel), the point field
// interpolated linearly, two-sided Phong, shadow rays from a hundredth of a mean edge off
// the surface on the viewer's side; the clip box and near plane cut the rays.
#include "render/reference/reference_surface.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "accel/tet/tet_locator.h"
#include "render/kernels/surface/surface_kernels.h"
#include "render/shading/colormap.h"
#include "render/shading/phong.h"
#include "util/error.h"

namespace rs {
namespace {

struct Node {
  Box3d box;
  uint32_t first = 0, count = 0;  // leaf: triangles order[first, first + count)
  uint32_t left = 0, right = 0;   // inner: children (count == 0)
};

// [t0, t1] of the ray inside box b, or false.
bool slab(const Box3d& b, const Ray3d& r, double& t0, double& t1) {
  for (int a = 0; a < 3; ++a) {
    if (r.dir[a] == 0.0) {
      if (r.origin[a] < b.lo[a] || r.origin[a] > b.hi[a]) return false;
      continue;
    }
    double ta = (b.lo[a] - r.origin[a]) / r.dir[a], tb = (b.hi[a] - r.origin[a]) / r.dir[a];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
  }
  return t0 <= t1;
}

// A median-split BVH over triangle centroids with Moller-Trumbore tests in double: the
// reference's own, independent of Embree's.
class RefTriangleBvh {
 public:
  struct Hit {
    double t = kInf, u = 0.0, v = 0.0;
    size_t prim = 0;
    Vec3d ng{0.0};  // cross(p1 - p0, p2 - p0): outward for outward-wound triangles
  };

  explicit RefTriangleBvh(const TriMesh& mesh) : mesh_(mesh) { build(); }

  void build() {
    const size_t n = mesh_.triangles.size();
    order_.resize(n);
    std::iota(order_.begin(), order_.end(), 0u);
    centroids_.resize(n);
    for (size_t t = 0; t < n; ++t) {
      const auto& v = mesh_.triangles[t];
      centroids_[t] = (mesh_.points[size_t(v[0])] + mesh_.points[size_t(v[1])] + mesh_.points[size_t(v[2])]) / 3.0;
    }
    nodes_.reserve(2 * n / 2 + 1);
    nodes_.push_back({});
    split(0, 0, uint32_t(n));
    centroids_.clear();
    centroids_.shrink_to_fit();
  }

  void split(uint32_t node, uint32_t first, uint32_t count) {
    Box3d box, cbox;
    for (uint32_t i = first; i < first + count; ++i) {
      const auto& v = mesh_.triangles[order_[i]];
      for (int c = 0; c < 3; ++c) box.extend(mesh_.points[size_t(v[size_t(c)])]);
      cbox.extend(centroids_[order_[i]]);
    }
    nodes_[node].box = box;
    const Vec3d size = cbox.hi - cbox.lo;
    const int axis = size.x >= size.y && size.x >= size.z ? 0 : size.y >= size.z ? 1 : 2;
    if (count <= 4 || !(size[axis] > 0.0)) {
      nodes_[node].first = first;
      nodes_[node].count = count;
      return;
    }
    const uint32_t half = count / 2;
    std::nth_element(order_.begin() + first, order_.begin() + first + half, order_.begin() + first + count,
                     [&](uint32_t a, uint32_t b) { return centroids_[a][axis] < centroids_[b][axis]; });
    const uint32_t l = uint32_t(nodes_.size());
    nodes_.push_back({});
    nodes_.push_back({});
    nodes_[node].left = l;
    nodes_[node].right = l + 1;
    split(l, first, half);
    split(l + 1, first + half, count - half);
  }

  // Barycentrics this far outside a triangle still hit it: a ray through a shared edge or
  // vertex rounds to just outside every triangle there about once in 1e3 pixels with exact
  // (0, 1) limits (rings of misses along the edges of a UV sphere's pole fan); 1e-12 of the
  // triangle moves no hit measurably (double rounding is 1e-16).
  static constexpr double kEdgeSlack = 1e-12;

  // Moller-Trumbore in double; zero-area triangles (det 0) are never hit.
  bool triangle(size_t prim, const Ray3d& r, double t0, double t1, Hit& h) const {
    const auto& v = mesh_.triangles[prim];
    const Vec3d& a = mesh_.points[size_t(v[0])];
    const Vec3d e1 = mesh_.points[size_t(v[1])] - a, e2 = mesh_.points[size_t(v[2])] - a;
    const Vec3d pv = glm::cross(r.dir, e2);
    const double det = glm::dot(e1, pv);
    if (det == 0.0 || !std::isfinite(det)) return false;
    const double inv = 1.0 / det;
    const Vec3d tv = r.origin - a;
    const double u = glm::dot(tv, pv) * inv;
    if (u < -kEdgeSlack || u > 1.0 + kEdgeSlack) return false;
    const Vec3d qv = glm::cross(tv, e1);
    const double w = glm::dot(r.dir, qv) * inv;
    if (w < -kEdgeSlack || u + w > 1.0 + kEdgeSlack) return false;
    const double t = glm::dot(e2, qv) * inv;
    if (!(t >= t0 && t <= t1)) return false;
    h.t = t;
    h.u = u;
    h.v = w;
    h.prim = prim;
    h.ng = glm::cross(e1, e2);
    return true;
  }

  // Every crossing in [t0, t1], sorted by t.
  void all(const Ray3d& r, double t0, double t1, std::vector<Hit>& out) const {
    out.clear();
    if (nodes_.empty()) return;
    std::vector<uint32_t> stack{0};
    while (!stack.empty()) {
      const Node& nd = nodes_[stack.back()];
      stack.pop_back();
      double a = t0, b = t1;
      if (!slab(nd.box, r, a, b)) continue;
      if (nd.count > 0) {
        for (uint32_t i = nd.first; i < nd.first + nd.count; ++i) {
          Hit h;
          if (triangle(order_[i], r, t0, t1, h)) out.push_back(h);
        }
      } else {
        stack.push_back(nd.left);
        stack.push_back(nd.right);
      }
    }
    std::sort(out.begin(), out.end(), [](const Hit& x, const Hit& y) { return x.t < y.t; });
  }

  bool nearest(const Ray3d& r, double t0, double t1, bool any, Hit& best) const {
    if (nodes_.empty()) return false;
    uint32_t stack[128];
    int top = 0;
    stack[top++] = 0;
    bool found = false;
    while (top > 0) {
      const Node& nd = nodes_[stack[--top]];
      double a = t0, b = found ? best.t : t1;
      if (!slab(nd.box, r, a, b)) continue;
      if (nd.count > 0) {
        for (uint32_t i = nd.first; i < nd.first + nd.count; ++i) {
          Hit h;
          if (triangle(order_[i], r, t0, found ? best.t : t1, h) && (!found || h.t < best.t)) {
            best = h;
            found = true;
            if (any) return true;
          }
        }
      } else if (top + 2 <= 128) {
        stack[top++] = nd.left;
        stack[top++] = nd.right;
      }
    }
    return found;
  }


 private:
  const TriMesh& mesh_;
  std::vector<Node> nodes_;
  std::vector<uint32_t> order_;
  std::vector<Vec3d> centroids_;
};

class RefSurface final : public ReferenceObject {
 public:
  RefSurface(std::shared_ptr<const TriMesh> mesh, const ObjectDesc& desc, const std::vector<Light>& lights,
             std::shared_ptr<const Volume> colorVolume, std::shared_ptr<const TetMesh> colorMesh)
      : mesh_(std::move(mesh)), desc_(desc), lights_(lights),
        colormap_(objectColorMap(desc)),
        colorVolume_(std::move(colorVolume)), colorMesh_(std::move(colorMesh)), bvh_(*mesh_) {
    checkSurfaceObject(*mesh_, desc_, colorVolume_.get(), colorMesh_.get());
    if (colorMesh_) {
      tetField_ = &colorMesh_->field(desc_.tet.colorField);
      colorWindow(desc_, tetField_->range(), lo_, hi_);
      for (size_t t = 0; t < colorMesh_->tetCount(); ++t) {
        Box3d b;
        for (int32_t v : colorMesh_->tets[t]) b.extend(colorMesh_->points[size_t(v)]);
        tetBoxes_.push_back(b);
      }
    } else if (colorVolume_) {
      colorStep_ = &colorVolume_->fieldStep(desc_.tet.colorField, desc_.timeStep);
      const ValueRange r = colorStep_->range();
      colorWindow(desc_, r, lo_, hi_);
    } else if (!mesh_->fields.empty()) {
      field_ = &mesh_->field(desc_.field);
      const ValueRange r = field_->range();
      colorWindow(desc_, r, lo_, hi_);
    }
    normals_ = mesh_->cornerNormals();
    meanEdge_ = mesh_->meanEdge();
    bounds_ = surfaceObjectBounds(*mesh_, desc_);
    if (desc_.clipBox) {
      const Vec3d size = mesh_->bounds().intersect(*desc_.clipBox).hi - mesh_->bounds().intersect(*desc_.clipBox).lo;
      empty_ = !(size.x > 0.0 && size.y > 0.0 && size.z > 0.0);
    }
  }

  Box3d worldBounds() const override { return bounds_; }
  bool opaque() const override { return true; }

  RefFragment trace(const Ray3d& ray, double tNear, double tFar, const RefView& /*view*/) const override {
    RefFragment frag;
    if (empty_) return frag;
    double t0 = std::max(tNear, 0.0), t1 = tFar;
    if (desc_.clipBox && !slab(*desc_.clipBox, ray, t0, t1)) return frag;
    RefTriangleBvh::Hit h;
    if (!bvh_.nearest(ray, t0, t1, false, h)) return frag;
    const auto& tri = mesh_->triangles[h.prim];
    const auto& cn = normals_[h.prim];
    const double w = 1.0 - h.u - h.v;
    const Vec3d toEye = -glm::normalize(ray.dir);
    Vec3d n = w * cn[0] + h.u * cn[1] + h.v * cn[2];
    if (!(glm::length(n) > 1e-6)) n = h.ng;
    n = glm::length(n) > 0.0 ? glm::normalize(n) : toEye;
    Vec3d facing = glm::length(h.ng) > 0.0 ? glm::normalize(h.ng) : toEye;
    if (glm::dot(facing, toEye) < 0.0) facing = -facing;
    double value = std::numeric_limits<double>::quiet_NaN();
    const Vec3d p = ray.origin + h.t * ray.dir;
    if (colorStep_) {
      value = gridValue(p);
    } else if (colorMesh_) {
      value = tetValue(p);
    } else if (field_) {
      const auto& f = field_->values;
      value = w * f[size_t(tri[0])] + h.u * f[size_t(tri[1])] + h.v * f[size_t(tri[2])];
    }
    const Vec3d base = std::isfinite(value) ? colormap_.map((value - lo_) / (hi_ - lo_)) : desc_.material.color;
    std::vector<uint8_t> shadowed(lights_.size(), 0);
    if (desc_.shadows) {
      for (size_t li = 0; li < lights_.size() && li < 8; ++li) {
        if (lights_[li].type != Light::Type::kDirectional) continue;
        const Vec3d towards = -glm::normalize(lights_[li].direction);
        if (glm::dot(facing, towards) <= 0.0) continue;
        RefTriangleBvh::Hit any;
        shadowed[li] = bvh_.nearest(Ray3d{p + (0.01 * meanEdge_) * facing, towards}, 0.0, kInf, true, any);
      }
    }
    const Vec3d color = shadePhong<double>(desc_.material, lights_, n, toEye, base, shadowed.data());
    frag.t = h.t;
    frag.rgba = Vec4d(color, 1.0);
    frag.value = value;
    return frag;
  }

 private:
  // A tet mesh's color_data at a world point: every tet whose box holds the point (with the
  // fast path's slack) is tested; the one whose smallest barycentric coordinate is largest,
  // if within TetLocator::kOutside, gives the P1 value (or its nearest vertex's).
  double tetValue(const Vec3d& p) const {
    const TetMesh& m = *colorMesh_;
    const Vec3d pad = TetLocator::kBoundsPad * (m.bounds().hi - m.bounds().lo);
    double best = -kInf;
    std::array<double, 4> w{}, bw{};
    int64_t found = -1;
    for (size_t t = 0; t < m.tetCount(); ++t) {
      const Box3d& b = tetBoxes_[t];
      if (p.x < b.lo.x - pad.x || p.y < b.lo.y - pad.y || p.z < b.lo.z - pad.z || p.x > b.hi.x + pad.x ||
          p.y > b.hi.y + pad.y || p.z > b.hi.z + pad.z)
        continue;
      const auto& v = m.tets[t];
      if (!tetBarycentric(m.points[size_t(v[0])], m.points[size_t(v[1])], m.points[size_t(v[2])],
                          m.points[size_t(v[3])], p, w))
        continue;
      const double worst = std::min({w[0], w[1], w[2], w[3]});
      if (worst > best) best = worst, bw = w, found = int64_t(t);
    }
    if (found < 0 || best < -TetLocator::kOutside) return std::numeric_limits<double>::quiet_NaN();
    if (best < 0.0) {
      double sum = 0.0;
      for (double& x : bw) sum += (x = std::max(x, 0.0));
      for (double& x : bw) x /= sum;
    }
    const auto& v = m.tets[size_t(found)];
    double r = 0.0;
    if (desc_.surface.nearest) {
      r = tetField_->values[size_t(v[size_t(std::max_element(bw.begin(), bw.end()) - bw.begin())])];
    } else {
      for (int k = 0; k < 4; ++k) r += bw[size_t(k)] * double(tetField_->values[size_t(v[size_t(k)])]);
    }
    return std::isfinite(r) ? r : std::numeric_limits<double>::quiet_NaN();
  }

  // color_data at a world point: per axis the cell whose planes enclose it (lower_bound),
  // then the trilinear blend as nested lerps along x, y, z (or the nearest point's value);
  // NaN outside the grid and where a corner used is not finite.
  double gridValue(const Vec3d& p) const {
    const Volume& v = *colorVolume_;
    int64_t c[3];
    double f[3];
    for (int a = 0; a < 3; ++a) {
      const auto& pl = v.planes[size_t(a)];
      if (p[a] < pl.front() || p[a] > pl.back() || !std::isfinite(p[a])) return std::numeric_limits<double>::quiet_NaN();
      auto it = std::lower_bound(pl.begin() + 1, pl.end(), p[a]);  // first plane >= p past the first
      c[a] = int64_t(it - pl.begin()) - 1;
      f[a] = (p[a] - pl[size_t(c[a])]) / (pl[size_t(c[a]) + 1] - pl[size_t(c[a])]);
    }
    auto at = [&](int dx, int dy, int dz) {
      return colorStep_->valueAt(uint64_t((c[0] + dx) + v.dims[0] * ((c[1] + dy) + v.dims[1] * (c[2] + dz))));
    };
    double r;
    if (desc_.surface.nearest) {
      r = at(f[0] >= 0.5, f[1] >= 0.5, f[2] >= 0.5);
    } else {
      double yz[2][2];
      for (int dz = 0; dz < 2; ++dz)
        for (int dy = 0; dy < 2; ++dy) yz[dz][dy] = at(0, dy, dz) + f[0] * (at(1, dy, dz) - at(0, dy, dz));
      const double z0 = yz[0][0] + f[1] * (yz[0][1] - yz[0][0]), z1 = yz[1][0] + f[1] * (yz[1][1] - yz[1][0]);
      r = z0 + f[2] * (z1 - z0);
    }
    return std::isfinite(r) ? r : std::numeric_limits<double>::quiet_NaN();
  }

  std::shared_ptr<const TriMesh> mesh_;
  ObjectDesc desc_;
  std::vector<Light> lights_;
  ColorMap colormap_;
  const MeshField* field_ = nullptr;
  std::shared_ptr<const Volume> colorVolume_;
  std::shared_ptr<const TetMesh> colorMesh_;
  const MeshField* tetField_ = nullptr;
  std::vector<Box3d> tetBoxes_;
  const FieldData* colorStep_ = nullptr;
  double lo_ = 0.0, hi_ = 1.0;
  std::vector<std::array<Vec3d, 3>> normals_;
  double meanEdge_ = 0.0;
  Box3d bounds_;
  bool empty_ = false;
  RefTriangleBvh bvh_;
};

// Mode casting (render/kernels/surface/casting_renderer.cpp says what it shows): every
// crossing of the mold in double, the metal found by samples a 32nd of the smallest cell
// apart along the ray and bisection of the step where it starts (metal_field >= metal_iso
// in a cell of an active region), boundary cells by the same definition (the cells a
// triangle's box overlaps, grown by a hundredth of a cell), the mapping decided on the
// cells of those samples.
class RefCasting final : public ReferenceObject {
 public:
  RefCasting(std::shared_ptr<const TriMesh> mesh, const ObjectDesc& desc, const std::vector<Light>& lights,
             std::shared_ptr<const Volume> grid)
      : mesh_(std::move(mesh)), desc_(desc), lights_(lights),
        colormap_(objectColorMap(desc)), grid_(std::move(grid)),
        bvh_(*mesh_) {
    checkSurfaceObject(*mesh_, desc_, grid_.get());
    metal_ = &grid_->fieldStep(desc_.casting.metalField, desc_.timeStep);
    result_ = &grid_->fieldStep(desc_.tet.colorField, desc_.timeStep);
    iso_ = castingMetalIso(*grid_, desc_);
    const ValueRange r = result_->range();
    colorWindow(desc_, r, lo_, hi_);
    normals_ = mesh_->cornerNormals();
    bounds_ = surfaceObjectBounds(*mesh_, desc_);
    if (desc_.clipBox) {
      const Box3d in = mesh_->bounds().intersect(*desc_.clipBox);
      const Vec3d size = in.hi - in.lo;
      empty_ = !(size.x > 0.0 && size.y > 0.0 && size.z > 0.0);
    }
    same_ = 1e-7 * mesh_->bounds().diagonal();
    const Volume& g = *grid_;
    boundary_.assign(size_t(g.cellCount()), 0);
    const double pad = 0.01 * g.minCellSize();
    for (const auto& tri : mesh_->triangles) {
      Vec3d lo(kInf), hi(-kInf);
      for (int32_t v : tri) lo = glm::min(lo, mesh_->points[size_t(v)]), hi = glm::max(hi, mesh_->points[size_t(v)]);
      lo -= Vec3d(pad);
      hi += Vec3d(pad);
      int64_t a[3], b[3];
      bool out = false;
      for (int ax = 0; ax < 3; ++ax) {
        const auto& pl = g.planes[size_t(ax)];
        if (hi[ax] < pl.front() || lo[ax] > pl.back()) out = true;
        a[ax] = cellOf(ax, std::max(lo[ax], pl.front()));
        b[ax] = cellOf(ax, std::min(hi[ax], pl.back()));
      }
      if (out) continue;
      for (int64_t k = a[2]; k <= b[2]; ++k)
        for (int64_t j = a[1]; j <= b[1]; ++j)
          for (int64_t i = a[0]; i <= b[0]; ++i) boundary_[size_t(i + (g.dims[0] - 1) * (j + (g.dims[1] - 1) * k))] = 1;
    }
  }

  Box3d worldBounds() const override { return bounds_; }
  bool opaque() const override { return false; }

  RefFragment trace(const Ray3d& ray, double tNear, double tFar, const RefView& /*view*/) const override {
    RefFragment frag;
    if (empty_) return frag;
    double t0 = std::max(tNear, 0.0), t1 = tFar;
    if (desc_.clipBox && !slab(*desc_.clipBox, ray, t0, t1)) return frag;
    std::vector<RefTriangleBvh::Hit> all, hits;
    bvh_.all(ray, t0, kInf, all);
    std::vector<bool> enters;
    for (const auto& h : all) {
      const bool e = glm::dot(h.ng, ray.dir) < 0.0;
      if (!hits.empty() && enters.back() == e && h.t - hits.back().t <= same_) continue;  // an edge: one crossing
      hits.push_back(h);
      enters.push_back(e);
    }
    const Vec3d toEye = -glm::normalize(ray.dir);
    Vec4d acc(0.0);
    double depth = kInf, value = std::numeric_limits<double>::quiet_NaN();
    bool inside = !hits.empty() && !enters[0];
    double start = t0;
    int startHit = -1;
    for (size_t k = 0; k <= hits.size() && acc.a < 0.999; ++k) {
      const bool past = k == hits.size() || hits[k].t > t1;
      const double tk = past ? t1 : hits[k].t;
      if (inside && tk > start) {
        double tm, v;
        bool mapped;
        Vec3d n;
        if (metalHit(ray, start, tk, startHit >= 0, tm, v, mapped, n)) {
          const Vec3d base = colormap_.map((v - lo_) / (hi_ - lo_));
          const Vec3d c = mapped ? moldColor(hits[size_t(startHit)], toEye, base)
                                 : shadePhong<double>(desc_.material, lights_, n, toEye, base);
          const double w = 1.0 - acc.a;
          acc += Vec4d(w * c, w);
          if (!(depth < kInf)) depth = mapped ? hits[size_t(startHit)].t : tm;
          value = v;
          break;
        }
      }
      if (past) break;
      const double alpha = desc_.casting.moldOpacity;
      if (alpha > 0.0) {
        const Vec3d c = moldColor(hits[k], toEye, desc_.material.color);
        const double w = (1.0 - acc.a) * alpha;
        acc += Vec4d(w * c, w);
        if (!(depth < kInf)) depth = hits[k].t;
      }
      inside = enters[k];
      start = hits[k].t;
      startHit = int(k);
    }
    if (!(acc.a > 0.0)) return frag;
    frag.t = depth;
    frag.rgba = acc;
    frag.value = value;
    return frag;
  }

 private:
  Vec3d moldColor(const RefTriangleBvh::Hit& h, const Vec3d& toEye, const Vec3d& base) const {
    const auto& cn = normals_[h.prim];
    Vec3d n = (1.0 - h.u - h.v) * cn[0] + h.u * cn[1] + h.v * cn[2];
    n = glm::length(n) > 1e-6 ? glm::normalize(n) : toEye;
    return shadePhong<double>(desc_.material, lights_, n, toEye, base);
  }

  int64_t cellOf(int ax, double x) const {
    const auto& pl = grid_->planes[size_t(ax)];
    const int64_t k = int64_t(std::upper_bound(pl.begin(), pl.end(), x) - pl.begin()) - 1;
    return std::clamp<int64_t>(k, 0, grid_->dims[size_t(ax)] - 2);
  }

  struct Cell {
    int64_t c[3];
    double f[3];  // position in the cell, [0, 1]
  };
  bool locate(const Vec3d& p, Cell& cell) const {
    for (int ax = 0; ax < 3; ++ax) {
      const auto& pl = grid_->planes[size_t(ax)];
      if (!(p[ax] >= pl.front() && p[ax] <= pl.back())) return false;
      cell.c[ax] = cellOf(ax, p[ax]);
      const double a = pl[size_t(cell.c[ax])], b = pl[size_t(cell.c[ax]) + 1];
      cell.f[ax] = std::clamp((p[ax] - a) / (b - a), 0.0, 1.0);
    }
    return true;
  }
  double at(const FieldData& f, const Cell& c, int corner) const {
    const int64_t i = c.c[0] + (corner & 1), j = c.c[1] + ((corner >> 1) & 1), k = c.c[2] + (corner >> 2);
    return f.valueAt(uint64_t(i + grid_->dims[0] * (j + grid_->dims[1] * k)));
  }
  static double weight(const Cell& c, int corner) {
    return ((corner & 1) ? c.f[0] : 1.0 - c.f[0]) * (((corner >> 1) & 1) ? c.f[1] : 1.0 - c.f[1]) *
           ((corner >> 2) ? c.f[2] : 1.0 - c.f[2]);
  }
  // Metal here, in a cell whose metal corners hold a result of an active region.
  bool metalAt(const Vec3d& p) const {
    Cell c;
    if (!locate(p, c)) return false;
    uint32_t mask = 0;
    double m = 0.0;
    for (int q = 0; q < 8; ++q) {
      const double mv = at(*metal_, c, q), rv = at(*result_, c, q);
      m += weight(c, q) * mv;
      if (mv >= iso_ && std::isfinite(rv)) mask |= 1u << castingBin(rv, lo_, hi_);
    }
    return (mask & desc_.casting.regionMask) && m >= iso_;
  }
  bool boundaryAt(const Vec3d& p) const {
    Cell c;
    if (!locate(p, c)) return false;
    return boundary_[size_t(c.c[0] + (grid_->dims[0] - 1) * (c.c[1] + (grid_->dims[1] - 1) * c.c[2]))];
  }

  bool metalHit(const Ray3d& ray, double a, double b, bool fromMold, double& t, double& value, bool& mapped,
                Vec3d& n) const {
    const double step = grid_->minCellSize() / 32.0 / glm::length(ray.dir);
    bool allBoundary = fromMold;
    double prev = a;
    for (double s = a;; s = std::min(b, s + step)) {
      const Vec3d p = ray.origin + s * ray.dir;
      // Outside the grid the wall is not known: not mapped (as the fast path's DDA).
      Cell probe;
      if (!locate(p, probe)) allBoundary = false;
      else allBoundary = allBoundary && boundaryAt(p);
      if (metalAt(p)) {
        double lo = prev, hi = s;
        if (s == a) {
          lo = hi = a;
        } else {
          for (int i = 0; i < 80; ++i) {
            const double mid = 0.5 * (lo + hi);
            (metalAt(ray.origin + mid * ray.dir) ? hi : lo) = mid;
          }
        }
        t = hi;
        const Vec3d q = ray.origin + t * ray.dir;
        Cell c;
        locate(q, c);
        value = resultAt(c);
        mapped = allBoundary;
        n = s == a ? -glm::normalize(ray.dir) : metalNormal(c, ray.dir);
        return true;
      }
      if (s >= b) return false;
      prev = s;
    }
  }

  double resultAt(const Cell& c) const {
    double sum = 0.0, w = 0.0, best = kInf, nearest = std::numeric_limits<double>::quiet_NaN();
    for (int q = 0; q < 8; ++q) {
      const double mv = at(*metal_, c, q), rv = at(*result_, c, q);
      if (!(mv >= iso_) || !std::isfinite(rv)) continue;
      const double d2 = std::pow(c.f[0] - (q & 1), 2) + std::pow(c.f[1] - ((q >> 1) & 1), 2) +
                        std::pow(c.f[2] - (q >> 2), 2);
      if (d2 < best) best = d2, nearest = rv;
      sum += weight(c, q) * rv;
      w += weight(c, q);
    }
    if (desc_.surface.nearest) return nearest;
    return w > 0.0 ? sum / w : std::numeric_limits<double>::quiet_NaN();
  }

  // Minus the metal field's gradient (the trilinear interpolant's, differentiated per axis);
  // one below kCastingGradientCancel of the corners' scale (inside solid metal, at a region's
  // cell face) is none: the surface faces the viewer.
  Vec3d metalNormal(const Cell& c, const Vec3d& dir) const {
    Vec3d g(0.0);
    double scale = 0.0;
    for (int ax = 0; ax < 3; ++ax) {
      double d = 0.0;
      for (int q = 0; q < 8; ++q) {
        Cell e = c;
        e.f[ax] = ((q >> ax) & 1) ? 1.0 : 0.0;  // weight of q without its factor along ax
        const double w = weight(e, q);
        d += (((q >> ax) & 1) ? w : -w) * at(*metal_, c, q);
      }
      const auto& pl = grid_->planes[size_t(ax)];
      const double edge = pl[size_t(c.c[ax]) + 1] - pl[size_t(c.c[ax])];
      g[ax] = d / edge;
      for (int q = 0; q < 8; ++q) scale = std::max(scale, std::abs(at(*metal_, c, q)) / edge);
    }
    return glm::length(g) > kCastingGradientCancel * scale ? -glm::normalize(g) : -glm::normalize(dir);
  }

  std::shared_ptr<const TriMesh> mesh_;
  ObjectDesc desc_;
  std::vector<Light> lights_;
  ColorMap colormap_;
  std::shared_ptr<const Volume> grid_;
  RefTriangleBvh bvh_;
  const FieldData* metal_ = nullptr;
  const FieldData* result_ = nullptr;
  double iso_ = 0.5, lo_ = 0.0, hi_ = 1.0, same_ = 0.0;
  std::vector<std::array<Vec3d, 3>> normals_;
  std::vector<uint8_t> boundary_;
  Box3d bounds_;
  bool empty_ = false;
};

}  // namespace

std::unique_ptr<ReferenceObject> makeReferenceSurface(std::shared_ptr<const TriMesh> mesh, const ObjectDesc& desc,
                                                      const std::vector<Light>& lights,
                                                      std::shared_ptr<const Volume> colorVolume,
                                                      std::shared_ptr<const TetMesh> colorMesh) {
  if (desc.mode == RenderMode::kCasting) {
    checkSurfaceObject(*mesh, desc, colorVolume.get(), colorMesh.get());
    return std::make_unique<RefCasting>(std::move(mesh), desc, lights, std::move(colorVolume));
  }
  return std::make_unique<RefSurface>(std::move(mesh), desc, lights, std::move(colorVolume), std::move(colorMesh));
}

}  // namespace rs
