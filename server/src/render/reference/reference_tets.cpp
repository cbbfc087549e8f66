// The reference renderer for tetrahedral meshes: every tet a ray may meet (uniform bins
// over the mesh, a superset), tested in double precision against the tet's four face
// planes; fields are linear per tet, so surfaces, MIP maxima and x-ray integrals are
// exact, and volume rendering integrates the exact transfer function by fine midpoint
// steps (error well below the fast path's). Independent of the skd-tree, the records and
// the neighbour walk of the fast path; shares only the conventions (scene.h, phong.h,
// transfer_function.h): see reference_renderer.h.
#include "render/reference/reference_tets.h"

#include <algorithm>
#include <cmath>

#include "render/shading/colormap.h"
#include "render/shading/phong.h"
#include "render/shading/transfer_function.h"
#include "util/error.h"

namespace rs {
namespace {

constexpr int kCutNear = -2;  // the hit is on the near plane
constexpr int kIsoFace = 4;   // the hit is on the iso surface inside the tet
// faces 0..3: the tet's face; -3, -4, -5: the clip box face normal to x, y, z
inline int boxFace(int axis) { return -3 - axis; }

class RefTets final : public ReferenceObject {
 public:
  RefTets(std::shared_ptr<const TetMesh> mesh, const ObjectDesc& desc, const std::vector<Light>& lights)
      : mesh_(std::move(mesh)), desc_(desc), lights_(lights),
        colormap_(objectColorMap(desc)) {
    const MeshField& field = mesh_->field(desc_.field);
    const MeshField& colorField = desc_.tet.colorField.empty() ? field : mesh_->field(desc_.tet.colorField);
    const bool volumetric = isSemiTransparent(desc_.mode);
    const ValueRange r = (desc_.tet.colorField.empty() || volumetric) ? field.range() : colorField.range();
    lo_ = desc_.windowLo.value_or(r.valid() ? r.min : 0.0);
    hi_ = desc_.windowHi.value_or(r.valid() ? r.max : 1.0);
    if (!(hi_ > lo_)) hi_ = lo_ + 1.0;
    meshBox_ = mesh_->bounds();
    cutBox_ = desc_.clipBox.has_value() && !desc_.tet.meshClip;
    bounds_ = meshBox_;
    if (desc_.clipBox) bounds_ = bounds_.intersect(*desc_.clipBox);
    const Vec3d size = bounds_.hi - bounds_.lo;
    empty_ = desc_.clipBox && !(size.x > 0.0 && size.y > 0.0 && size.z > 0.0);  // a clip box without interior
    unitDistance_ = tfUnitDistance(desc_.volume.transferFunction, meshBox_);
    requireModeFor(desc_.mode, DataKind::kTetMesh);
    if (!desc_.labels.empty() && mesh_->regions.empty())
      throw Error("labels: this mesh has no per-tet 'region' cell field to select regions from");
    tets_.resize(mesh_->tets.size());
    double edges = 0.0;
    for (size_t t = 0; t < tets_.size(); ++t) {
      tets_[t] = makeTet(t, field, colorField);
      const auto& v = mesh_->tets[t];
      edges += glm::length(mesh_->points[size_t(v[0])] - mesh_->points[size_t(v[1])]);
    }
    meanEdge_ = tets_.empty() ? 1.0 : edges / double(tets_.size());
    if (mesh_->neighbors.size() == tets_.size())
      for (size_t t = 0; t < tets_.size(); ++t)
        for (int f = 0; f < 4; ++f) tets_[t].neighbor[f] = mesh_->neighbors[t][size_t(f)];
    buildBins();
  }

  Box3d worldBounds() const override { return bounds_; }
  bool opaque() const override { return !isSemiTransparent(desc_.mode); }

  RefFragment trace(const Ray3d& ray, double tNear, double tFar, const RefView& view) const override {
    if (empty_) return {};
    double c0 = tNear, c1 = tFar;
    int cutFace = kCutNear;
    if (!cut(ray, c0, c1, cutFace)) return {};
    std::vector<Segment> segs;
    segments(ray, c0, c1, cutFace, segs);
    if (segs.empty()) return {};
    if (isSemiTransparent(desc_.mode)) return integrate(ray, segs);
    const Surface s = firstSurface(ray, segs);
    if (!(s.t < kInf)) return {};
    return shade(ray, s, view);
  }

 private:
  struct Tet {
    bool valid = false;
    Vec3d v0;             // planes and fields are relative to vertex 0
    Vec3d n[4];           // inward unit face normals: n . (p - v0) + c = distance to the face
    double c[4];
    Vec3d grad, cgrad;    // gradients of the field and of the colour field
    double f0 = 0.0, cf0 = 0.0;
    bool on = true;       // region selected and not mesh-clipped
    int32_t neighbor[4] = {-1, -1, -1, -1};  // across face i (mesh.neighbors), -1: the boundary
    Box3d box;
    double valueAt(const Vec3d& p) const { return f0 + glm::dot(grad, p - v0); }
    double colorAt(const Vec3d& p) const { return cf0 + glm::dot(cgrad, p - v0); }
  };
  struct Segment {
    double tin, tout;
    int face;  // entry: 0..3, or a cut (kCutNear, boxFace(a))
    const Tet* tet;
    bool crease = false;  // entering through an edge or vertex of faces that meet at an angle
  };
  struct Surface {
    double t = kInf;
    int face = -1;
    const Tet* tet = nullptr;
    bool crease = false;  // on an edge of the surface: no normal (faces the viewer)
  };
  // Unit normals (either orientation) that meet at an angle (as kCreaseCos, render/kernels/tet/tet_kernels.cpp).
  static bool creased(const Vec3d& a, const Vec3d& b) {
    const double la = glm::length(a), lb = glm::length(b);
    return la > 0.0 && lb > 0.0 && std::abs(glm::dot(a, b)) / (la * lb) < 1.0 - 1e-4;
  }

  Tet makeTet(size_t t, const MeshField& field, const MeshField& colorField) const {
    Tet tet;
    const auto& ids = mesh_->tets[t];
    Vec3d v[4];
    double f[4], cf[4];
    for (int i = 0; i < 4; ++i) {
      v[i] = mesh_->points[size_t(ids[size_t(i)])];
      f[i] = field.values[size_t(ids[size_t(i)])];
      cf[i] = colorField.values[size_t(ids[size_t(i)])];
      tet.box.extend(v[i]);
    }
    tet.v0 = v[0];
    for (int i = 0; i < 4; ++i) v[i] -= tet.v0;
    const glm::dmat3 m(v[1], v[2], v[3]);  // columns
    const double det = glm::determinant(m);
    const double scale = glm::length(v[1]) * glm::length(v[2]) * glm::length(v[3]);
    if (!(std::abs(det) > 1e-14 * scale) || !std::isfinite(det)) return tet;  // degenerate
    for (int face = 0; face < 4; ++face) {
      const Vec3d& a = v[(face + 1) % 4];
      const Vec3d& b = v[(face + 2) % 4];
      const Vec3d& c = v[(face + 3) % 4];
      Vec3d n = glm::normalize(glm::cross(b - a, c - a));
      if (glm::dot(n, v[face] - a) < 0.0) n = -n;
      tet.n[face] = n;
      tet.c[face] = -glm::dot(n, a);
    }
    // grad solves (v_i - v_0) . grad = f_i - f_0 for i = 1..3.
    const glm::dmat3 inv = glm::inverse(glm::transpose(m));
    tet.grad = inv * Vec3d(f[1] - f[0], f[2] - f[0], f[3] - f[0]);
    tet.cgrad = inv * Vec3d(cf[1] - cf[0], cf[2] - cf[0], cf[3] - cf[0]);
    tet.f0 = f[0];
    tet.cf0 = cf[0];
    bool finite = true;
    for (int i = 0; i < 4; ++i) finite = finite && std::isfinite(f[i]) && std::isfinite(cf[i]);
    tet.valid = finite;
    if (!desc_.labels.empty())
      tet.on = std::find(desc_.labels.begin(), desc_.labels.end(), int64_t(mesh_->regions[t])) != desc_.labels.end();
    if (desc_.tet.meshClip && desc_.clipBox)
      for (int32_t id : ids) tet.on = tet.on && desc_.clipBox->contains(mesh_->points[size_t(id)]);
    return tet;
  }

  // The ray's interval after the near plane and the clip box (a cut: hits may start on it).
  bool cut(const Ray3d& ray, double& c0, double& c1, int& cutFace) const {
    if (!cutBox_) return c0 <= c1;
    const Box3d& b = *desc_.clipBox;
    for (int a = 0; a < 3; ++a) {
      if (ray.dir[a] == 0.0) {
        if (ray.origin[a] < b.lo[a] || ray.origin[a] > b.hi[a]) return false;
        continue;
      }
      double t0 = (b.lo[a] - ray.origin[a]) / ray.dir[a], t1 = (b.hi[a] - ray.origin[a]) / ray.dir[a];
      if (t0 > t1) std::swap(t0, t1);
      if (t0 > c0) c0 = t0, cutFace = boxFace(a);
      c1 = std::min(c1, t1);
    }
    return c0 <= c1;
  }

  // Every selected tet's part of [c0, c1], sorted by entry.
  void segments(const Ray3d& ray, double c0, double c1, int cutFace, std::vector<Segment>& out) const {
    std::vector<int32_t> candidates;
    gatherCandidates(ray, c0, c1, candidates);
    for (int32_t id : candidates) {
      const Tet& tet = tets_[size_t(id)];
      if (!tet.valid || !tet.on) continue;
      double tEnter = -kInf, tExit = kInf, tIn[4];
      int face = -1;
      bool miss = false;
      for (int f = 0; f < 4 && !miss; ++f) {
        const double num = glm::dot(tet.n[f], ray.origin - tet.v0) + tet.c[f];
        double den = glm::dot(tet.n[f], ray.dir);
        if (std::abs(den) <= 1e-20 * glm::length(ray.dir)) den = 0.0;  // turning towards it by < 1e-20 rad
        tIn[f] = den > 0.0 ? -num / den : kInf;
        if (den == 0.0) {
          // Parallel: inside the face's half space. A ray lying in the plane (a shared
          // face, hard case: lattice rays) has num ~ 1e-17 of either sign; it is on the face,
          // which both tets sharing it then hold (integrate counts the overlap once).
          miss = num < -1e-12 * (glm::length(ray.origin - tet.v0) + std::abs(tet.c[f]));
        } else if (den > 0.0) {
          if (tIn[f] > tEnter) tEnter = tIn[f], face = f;
        } else {
          tExit = std::min(tExit, -num / den);
        }
      }
      if (miss) continue;
      // Faces tying with the entry (the ray enters through their edge or vertex): the one
      // met most head-on, as the fast path (render/kernels/tet/tet_kernels.cpp, hitNormal) decides; a crease where
      // their normals differ.
      const double tie = 1e-4 * meanEdge_ / glm::length(ray.dir);
      bool crease = false;
      const int first = face;
      for (int f = 0; f < 4; ++f) {
        if (f == first || !(std::abs(tIn[f] - tEnter) <= tie)) continue;
        crease = crease || creased(tet.n[f], tet.n[first]);
        if (glm::dot(tet.n[f], ray.dir) > glm::dot(tet.n[face], ray.dir)) face = f;
      }
      Segment s{std::max(tEnter, c0), std::min(tExit, c1), tEnter >= c0 ? face : cutFace, &tet,
                tEnter >= c0 && crease};
      // A point (an edge grazed, a clip box of zero thickness) holds nothing: segments shorter
      // than the tie tolerance, as in the fast path (hard case: lattice rays through the edges
      // of tets they do not enter, which rounding left 1e-16 long and drew as hits).
      if (s.tout - s.tin > tie || (s.tin < s.tout && tExit >= c1)) out.push_back(s);
    }
    std::sort(out.begin(), out.end(), [](const Segment& a, const Segment& b) { return a.tin < b.tin; });
  }

  // The mode's first surface: opaque the entry, iso the crossing, semi iso the first point
  // at or above (below) the iso value.
  Surface firstSurface(const Ray3d& ray, const std::vector<Segment>& segs) const {
    Surface best;
    const double iso = desc_.iso.value;
    const double tie = 1e-4 * meanEdge_ / glm::length(ray.dir);
    for (const Segment& s : segs) {
      if (s.tin > best.t + tie) break;  // sorted by entry: nothing later can be nearer
      const Vec3d pin = ray.origin + s.tin * ray.dir, pout = ray.origin + s.tout * ray.dir;
      double a = s.tet->valueAt(pin) - iso;
      double b = s.tet->valueAt(pout) - iso;
      // Values within double rounding of the iso value are on it (hard cases: a plateau at
      // the iso value, iso at the field's extreme on the mesh's face, where a = +-1e-17
      // decided hit or miss): 1e-12 of the terms' size.
      const auto onIso = [&](const Vec3d& p) {
        return 1e-12 * (std::abs(s.tet->f0) + glm::length(s.tet->grad) * glm::length(p - s.tet->v0) + std::abs(iso));
      };
      if (std::abs(a) <= onIso(pin)) a = 0.0;
      if (std::abs(b) <= onIso(pout)) b = 0.0;
      const double cross = a == b ? s.tin : s.tin + (s.tout - s.tin) * (a / (a - b));
      Surface hit;
      switch (desc_.mode) {
        case RenderMode::kOpaque: hit = {s.tin, s.face, s.tet, s.crease}; break;
        case RenderMode::kIso:
          if (a == 0.0) hit = {s.tin, kIsoFace, s.tet};
          else if ((a < 0.0) != (b < 0.0) || b == 0.0) hit = {cross, kIsoFace, s.tet};
          break;
        case RenderMode::kSemiIsoAbove:
          if (a >= 0.0) hit = {s.tin, s.face, s.tet, s.crease};
          else if (b >= 0.0) hit = {cross, kIsoFace, s.tet};
          break;
        case RenderMode::kSemiIsoBelow:
          if (a <= 0.0) hit = {s.tin, s.face, s.tet, s.crease};
          else if (b <= 0.0) hit = {cross, kIsoFace, s.tet};
          break;
        default: break;
      }
      if (!(hit.t < kInf)) continue;
      // Hits that tie (on a shared edge or vertex): the surface met most head-on, as the
      // fast path (render/kernels/tet/tet_kernels.cpp, testTet) decides.
      if (std::abs(hit.t - best.t) <= tie) {
        const bool faces = hit.face >= 0 && hit.face < 4 && best.face >= 0 && best.face < 4;  // not iso patches
        const bool crease = faces && creased(normalOf(hit), normalOf(best));
        if (facing(ray, hit) > facing(ray, best))
          best = Surface{std::min(hit.t, best.t), hit.face, hit.tet, hit.crease || crease};
        else
          best.crease = best.crease || crease;
      } else if (hit.t < best.t) {
        best = hit;
      }
    }
    return best;
  }

  // A hit's normal (face or iso gradient; zero for cuts) and |cos| of its angle to the ray.
  static Vec3d normalOf(const Surface& s) {
    if (s.face >= 0 && s.face < 4) return s.tet->n[s.face];
    if (s.face == kIsoFace) return s.tet->grad;
    return Vec3d(0.0);
  }
  static double facing(const Ray3d& ray, const Surface& s) {
    const Vec3d n = normalOf(s);
    const double len = glm::length(n) * glm::length(ray.dir);
    return len > 0.0 ? std::abs(glm::dot(n, ray.dir)) / len : 0.0;
  }

  RefFragment shade(const Ray3d& ray, const Surface& s, const RefView& view) const {
    const Tet& tet = *s.tet;
    const Vec3d p = ray.origin + s.t * ray.dir;
    const Vec3d toEye = -glm::normalize(ray.dir);
    Vec3d n;
    // Entering through a face whose neighbour is drawn too: the ray meets the surface at an
    // edge or vertex, where it has no normal: face the viewer (as render/kernels/tet/tet_kernels.cpp).
    const int32_t nb = s.face >= 0 && s.face < 4 ? tet.neighbor[s.face] : -1;
    if (s.crease || (nb >= 0 && tets_[size_t(nb)].valid && tets_[size_t(nb)].on)) n = -view.viewDir;
    else if (s.face >= 0 && s.face < 4) n = tet.n[s.face];
    else if (s.face == kIsoFace) n = tet.grad;
    else if (s.face == kCutNear) n = -view.viewDir;
    else n = Vec3d(0.0), n[-3 - s.face] = 1.0;
    const double len = glm::length(n);
    n = len > 0.0 ? n / len : toEye;
    const bool byValue = desc_.mode == RenderMode::kOpaque || !desc_.tet.colorField.empty();
    const double value = tet.colorAt(p);
    const double x = (value - lo_) / (hi_ - lo_);
    const Vec3d base = byValue ? colormap_.map(x) : Vec3d(desc_.material.color);
    std::vector<uint8_t> shadowed(lights_.size(), 0);
    if (desc_.shadows) {
      const Vec3d facing = glm::dot(n, toEye) < 0.0 ? -n : n;
      for (size_t li = 0; li < lights_.size(); ++li) {
        if (lights_[li].type != Light::Type::kDirectional) continue;
        const Vec3d towards = -glm::normalize(Vec3d(lights_[li].direction));
        if (glm::dot(facing, towards) <= 0.0) continue;
        shadowed[li] = occluded(p + (0.01 * meanEdge_) * facing, towards);
      }
    }
    Vec3d color = shadePhong<double>(desc_.material, lights_, n, toEye, base, shadowed.data());
    const double footprint = view.footprint(s.t);
    if (desc_.tet.isoLines > 0) {
      const double step = 1.0 / desc_.tet.isoLines;
      const double dv = std::abs(x - step * std::round(x / step));
      const double gx = glm::length(tet.cgrad) / (hi_ - lo_);
      const double dist = gx > 0.0 ? dv / gx : kInf;
      color = glm::mix(color, Vec3d(0.0), 0.8 * coverage(dist, footprint));
    }
    if (desc_.tet.meshEdges) {
      double dist = kInf;  // to the nearest other face: the distance to the face's edges
      for (int i = 0; i < 4; ++i)
        if (i != s.face) dist = std::min(dist, std::max(glm::dot(tet.n[i], p - tet.v0) + tet.c[i], 0.0));
      color = glm::mix(color, Vec3d(0.08, 0.08, 0.1), 0.85 * coverage(dist, footprint));
    }
    RefFragment frag;
    frag.t = s.t;
    frag.rgba = Vec4d(color, 1.0);
    frag.value = value;
    return frag;
  }

  static double coverage(double dist, double footprint) {
    return std::clamp(1.5 - dist / std::max(footprint, 1e-300), 0.0, 1.0);
  }

  bool occluded(const Vec3d& start, const Vec3d& dir) const {
    const Ray3d ray{start, dir};
    double c0 = 0.0, c1 = kInf;
    int cutFace = kCutNear;
    if (!cut(ray, c0, c1, cutFace)) return false;
    std::vector<Segment> segs;
    segments(ray, c0, c1, cutFace, segs);
    return !segs.empty() && firstSurface(ray, segs).t < kInf;
  }

  // Volume rendering, MIP and x-ray over the sorted segments (non-convex meshes: gaps
  // between them add nothing).
  RefFragment integrate(const Ray3d& ray, const std::vector<Segment>& segs) const {
    const double dlen = glm::length(ray.dir);
    const double span = hi_ - lo_;
    double tr = 1.0, best = -kInf, bestT = kInf, first = kInf, sum = 0.0;
    Vec3d c(0.0);
    // Segments overlap where a ray runs inside a face or along an edge that several tets
    // share (hard case: lattice rays): each part of the ray counts once.
    double covered = -kInf;
    for (const Segment& seg : segs) {
      Segment s = seg;
      s.tin = std::max(s.tin, covered);
      if (!(s.tin < s.tout)) continue;
      covered = s.tout;
      const double vin = s.tet->valueAt(ray.origin + s.tin * ray.dir);
      const double vout = s.tet->valueAt(ray.origin + s.tout * ray.dir);
      const double len = (s.tout - s.tin) * dlen;
      switch (desc_.mode) {
        case RenderMode::kMip:
          if (vin > best) best = vin, bestT = s.tin;
          if (vout > best) best = vout, bestT = s.tout;
          break;
        case RenderMode::kXray: {
          const double add = clampedIntegral((vin - lo_) / span, (vout - lo_) / span) * len;
          if (add > 0.0 && first == kInf) first = s.tin;
          sum += add;
          break;
        }
        default: {
          const double xin = (vin - lo_) / span, xout = (vout - lo_) / span;
          const int n = int(std::clamp(std::ceil(std::max(std::abs(xout - xin) * 1024.0, len / unitDistance_ * 256.0)),
                                       1.0, 1e5));
          const double h = len / n, dt = (s.tout - s.tin) / n;
          for (int k = 0; k < n && tr > 1e-12; ++k) {
            const TfSample e = evalTransferFunction(desc_.volume.transferFunction, colormap_, xin + (xout - xin) * (k + 0.5) / n);
            const double alpha = 1.0 - std::exp(-extinction(e.opacity, unitDistance_) * h);
            if (!(alpha > 0.0)) continue;
            if (first == kInf) first = s.tin + dt * k;
            c += tr * alpha * e.rgb;
            tr *= 1.0 - alpha;
          }
          break;
        }
      }
    }
    RefFragment frag;
    if (desc_.mode == RenderMode::kVolume) {
      if (!(tr < 1.0)) return frag;
      frag.t = first;
      frag.rgba = Vec4d(c, 1.0 - tr);
    } else if (desc_.mode == RenderMode::kMip) {
      const double g = std::clamp((best - lo_) / span, 0.0, 1.0);
      if (!(g > 0.0)) return frag;
      frag.t = bestT;
      frag.rgba = Vec4d(g);
      frag.value = best;
    } else {
      const double g = 1.0 - std::exp(-sum / unitDistance_);
      if (!(g > 0.0)) return frag;
      frag.t = first;
      frag.rgba = Vec4d(g);
    }
    return frag;
  }

  // Mean over [0, 1] of clamp(a + (b - a) s, 0, 1): exact, split where it meets 0 and 1.
  static double clampedIntegral(double a, double b) {
    if (a > b) std::swap(a, b);
    if (b <= 0.0) return 0.0;
    if (a >= 1.0) return 1.0;
    if (b == a) return std::clamp(a, 0.0, 1.0);
    // piecewise over x in [a, b]: integral of clamp(x) dx / (b - a)
    auto prim = [](double x) {  // antiderivative of clamp(x, 0, 1)
      if (x <= 0.0) return 0.0;
      if (x <= 1.0) return 0.5 * x * x;
      return 0.5 + (x - 1.0);
    };
    return (prim(b) - prim(a)) / (b - a);
  }

  // Uniform bins over the mesh bounds listing the tets whose boxes overlap them; a ray
  // tests the tets of the bins it passes (a superset of the tets it hits).
  void buildBins() {
    const double cells = std::max(1.0, double(tets_.size()) / 4.0);
    const int per = std::clamp(int(std::cbrt(cells)), 1, 128);
    nb_ = Vec3i(per);
    binSize_ = meshBox_.size() / Vec3d(nb_);
    for (int a = 0; a < 3; ++a)
      if (!(binSize_[a] > 0.0)) binSize_[a] = 1.0, nb_[a] = 1;
    std::vector<std::vector<int32_t>> bins(size_t(nb_.x) * size_t(nb_.y) * size_t(nb_.z));
    // Boxes grown by a hair so a tet touching a bin boundary is listed on both sides.
    const Vec3d pad = 1e-9 * meshBox_.size() + Vec3d(1e-300);
    for (size_t t = 0; t < tets_.size(); ++t) {
      const Vec3i lo = binOf(tets_[t].box.lo - pad), hi = binOf(tets_[t].box.hi + pad);
      for (int z = lo.z; z <= hi.z; ++z)
        for (int y = lo.y; y <= hi.y; ++y)
          for (int x = lo.x; x <= hi.x; ++x) bins[size_t((z * nb_.y + y) * nb_.x + x)].push_back(int32_t(t));
    }
    binStart_.assign(bins.size() + 1, 0);
    for (size_t b = 0; b < bins.size(); ++b) binStart_[b + 1] = binStart_[b] + bins[b].size();
    binTets_.reserve(binStart_.back());
    for (const auto& b : bins) binTets_.insert(binTets_.end(), b.begin(), b.end());
  }

  Vec3i binOf(const Vec3d& p) const {
    Vec3i b;
    for (int a = 0; a < 3; ++a)
      b[a] = std::clamp(int(std::floor((p[a] - meshBox_.lo[a]) / binSize_[a])), 0, nb_[a] - 1);
    return b;
  }

  // Bins along the ray by a 3D DDA on the uniform bin grid; every tet of those bins.
  void gatherCandidates(const Ray3d& ray, double t0, double t1, std::vector<int32_t>& out) const {
    double tm0 = t0, tm1 = t1;
    // The mesh box grown by a hair: rays along its faces still see the boundary tets.
    Box3d box = meshBox_;
    const Vec3d pad = 1e-9 * meshBox_.size() + Vec3d(1e-300);
    box.lo -= pad;
    box.hi += pad;
    if (!clipRayToBox(ray.origin, ray.dir, box, tm0, tm1)) return;
    Vec3i b = binOf(ray.origin + tm0 * ray.dir);
    Vec3i step;
    Vec3d tNext, tDelta;
    for (int a = 0; a < 3; ++a) {
      step[a] = ray.dir[a] > 0.0 ? 1 : (ray.dir[a] < 0.0 ? -1 : 0);
      if (step[a] == 0) {
        tNext[a] = kInf;
        tDelta[a] = kInf;
        continue;
      }
      const double edge = meshBox_.lo[a] + (b[a] + (step[a] > 0 ? 1 : 0)) * binSize_[a];
      tNext[a] = (edge - ray.origin[a]) / ray.dir[a];
      tDelta[a] = binSize_[a] / std::abs(ray.dir[a]);
    }
    for (;;) {
      const size_t id = size_t((int64_t(b.z) * nb_.y + b.y) * nb_.x + b.x);
      out.insert(out.end(), binTets_.begin() + int64_t(binStart_[id]), binTets_.begin() + int64_t(binStart_[id + 1]));
      const int a = tNext.x <= tNext.y ? (tNext.x <= tNext.z ? 0 : 2) : (tNext.y <= tNext.z ? 1 : 2);
      if (tNext[a] > tm1) break;
      b[a] += step[a];
      if (b[a] < 0 || b[a] >= nb_[a]) break;
      tNext[a] += tDelta[a];
    }
    std::sort(out.begin(), out.end());
    out.erase(std::unique(out.begin(), out.end()), out.end());
  }

  std::shared_ptr<const TetMesh> mesh_;
  ObjectDesc desc_;
  std::vector<Light> lights_;
  ColorMap colormap_;
  double lo_ = 0.0, hi_ = 1.0, unitDistance_ = 1.0, meanEdge_ = 1.0;
  bool cutBox_ = false, empty_ = false;
  Box3d bounds_, meshBox_;
  std::vector<Tet> tets_;
  Vec3i nb_{1};
  Vec3d binSize_{1.0};
  std::vector<size_t> binStart_;
  std::vector<int32_t> binTets_;
};

}  // namespace

std::unique_ptr<ReferenceObject> makeReferenceTets(std::shared_ptr<const TetMesh> mesh, const ObjectDesc& desc,
                                                   const std::vector<Light>& lights) {
  return std::make_unique<RefTets>(std::move(mesh), desc, lights);
}

}  // namespace rs
