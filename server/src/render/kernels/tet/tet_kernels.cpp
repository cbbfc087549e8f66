#include "render/kernels/tet/tet_kernels.h"

#include <algorithm>
#include <cmath>

#include "accel/accel_cache.h"
#include "accel/tet/tet_accel.h"
#include "math/simd/packet.h"
#include "render/kernels/grid/grid_kernel_base.h"
#include "render/kernels/kernel_isa.h"
#include "render/kernels/tet/tet_composite.h"
#include "render/kernels/tet/tet_rays.h"
#include "render/shading/colormap.h"
#include "render/shading/phong.h"
#include "render/shading/transfer_function.h"
#include "util/error.h"

namespace rs {
namespace {
using namespace tet;  // rays, tolerances (tet_rays.h)

template <int W>
class TetRenderer final : public ObjectRenderer {
  using F = simd::Float<W>;
  using I = simd::Int<W>;
  using M = simd::Mask<W>;

 public:
  TetRenderer(std::shared_ptr<const TetMesh> mesh, const ObjectDesc& desc, const std::vector<Light>& lights,
              std::shared_ptr<const TetAccel> shared)
      : mesh_(std::move(mesh)), desc_(desc), lights_(lights), shared_(std::move(shared)),
        colormap_(ColorMap::preset(desc.colormap).value_or(*ColorMap::preset("viridis"))) {
    const MeshField& field = mesh_->field(desc_.field);
    const ValueRange r = field.range();
    colorField_ = desc_.colorField.empty() ? &field : &mesh_->field(desc_.colorField);
    const ValueRange cr = colorField_->range();
    const bool ownWindow = desc_.colorField.empty() || isVolumetric();
    const ValueRange& wr = ownWindow ? r : cr;
    lo_ = desc_.windowLo.value_or(wr.valid() ? wr.min : 0.0);
    hi_ = desc_.windowHi.value_or(wr.valid() ? wr.max : 1.0);
    if (!(hi_ > lo_)) hi_ = lo_ + 1.0;
    bounds_ = tetObjectBounds(*mesh_, desc_);
    origin_ = shared_->origin();
    const Box3d meshBox = mesh_->bounds();
    meshLo_ = Vec3f(meshBox.lo - origin_);
    meshHi_ = Vec3f(meshBox.hi - origin_);
    cutBox_ = desc_.clipBox.has_value() && !desc_.meshClip;
    if (cutBox_) {
      clipLo_ = Vec3f(desc_.clipBox->lo - origin_);
      clipHi_ = Vec3f(desc_.clipBox->hi - origin_);
    }
    // A clip box without interior (zero thickness) holds nothing, also for the rays lying
    // in it, which the slab cuts kept (hard case; as the grid kernels and the reference).
    if (desc_.clipBox) {
      const Vec3d size = meshBox.intersect(*desc_.clipBox).hi - meshBox.intersect(*desc_.clipBox).lo;
      empty_ = !(size.x > 0.0 && size.y > 0.0 && size.z > 0.0);
    }
    meanEdge_ = float(shared_->meanEdge());
    unitDistance_ = tfUnitDistance(desc_.transferFunction, meshBox);
    table_ = TransferTable(desc_.transferFunction, colormap_, unitDistance_);
    interest_ = desc_.mode == RenderMode::kIso            ? Interest::kIso
                : desc_.mode == RenderMode::kSemiIsoAbove ? Interest::kAbove
                : desc_.mode == RenderMode::kSemiIsoBelow ? Interest::kBelow
                                                          : Interest::kAll;
    // Regions of interest and mesh clipping are importance bits of this renderer's copy
    // of the tree (the records stay shared).
    const bool regions = !desc_.labels.empty();
    if (regions || (desc_.meshClip && desc_.clipBox)) {
      if (regions && mesh_->regions.empty())
        throw Error("labels: this mesh has no per-tet 'region' cell field to select regions from");
      auto own = std::make_shared<TetAccel>(*shared_);
      own->setImportance([&](uint32_t t) {
        if (regions && std::find(desc_.labels.begin(), desc_.labels.end(), int64_t(mesh_->regions[t])) ==
                           desc_.labels.end())
          return false;
        if (desc_.meshClip && desc_.clipBox) {
          for (int32_t v : mesh_->tets[t])
            if (!desc_.clipBox->contains(mesh_->points[size_t(v)])) return false;
        }
        return true;
      });
      acc_ = own;
    } else {
      acc_ = shared_;
    }
  }

  Box3d worldBounds() const override { return bounds_; }
  Vec3d localOrigin() const override { return origin_; }
  bool opaque() const override { return !isVolumetric(); }
  std::string describe() const override {
    return std::string("tet-") + renderModeName(desc_.mode) + "/skd-tree x" + std::to_string(W);
  }

  void renderTile(const RayGen& gen, const PixelRect& rect, TileFragments& out) const override {
    if (empty_) return;
    constexpr int pw = PacketShape<W>::kWidth, ph = PacketShape<W>::kHeight;
    RayPacket<W> packet;
    for (int y = rect.y0; y < rect.y1; y += ph)
      for (int x = rect.x0; x < rect.x1; x += pw) {
        makePacket(gen, x, y, rect, packet);
        tracePacket(gen, packet, out);
      }
  }

 private:
  bool isVolumetric() const { return isSemiTransparent(desc_.mode); }

  // Per-lane cut interval (near plane, clip box, far limit) and the culling interval (the
  // cut interval inside the mesh bounds).
  struct Setup {
    Rays<W> rays;
    F cut0, cut1;      // the real cuts: hits may start at cut0 (then their face is the cut)
    I cutFace;         // -2 near plane, 0..2 the clip box face's axis
    F cull0, cull1;    // cut interval inside the mesh box
    F tieTol;          // hits this close in t tie (kFaceTie tet sizes along the ray)
    M active;
    size_t pixel[W];
  };
  void setTieTolerance(Setup& s) const {
    const F len = simd::sqrt(s.rays.d[0] * s.rays.d[0] + s.rays.d[1] * s.rays.d[1] + s.rays.d[2] * s.rays.d[2]);
    s.tieTol = F(kFaceTie * meanEdge_) / simd::max(len, F(1e-30f));
  }

  bool setup(const RayGen& gen, const RayPacket<W>& p, TileFragments& out, Setup& s) const {
    s.rays.o[0] = p.ox;
    s.rays.o[1] = p.oy;
    s.rays.o[2] = p.oz;
    s.rays.d[0] = p.dx;
    s.rays.d[1] = p.dy;
    s.rays.d[2] = p.dz;
    for (int a = 0; a < 3; ++a) {
      s.rays.inv[a] = F(1.0f) / s.rays.d[a];
      s.rays.dZero[a] = s.rays.d[a] == F(0.0f);
      s.rays.dPos[a] = s.rays.d[a] >= F(0.0f);
    }
    s.rays.setNorm(acc_->maxFaceNorm1());
    (void)gen;
    s.cut0 = p.tNear;
    s.cut1 = p.tFar;
    s.cutFace = I(-2);
    for (int lane = 0; lane < W; ++lane) {
      s.pixel[lane] = p.active[lane] ? out.index(p.px[lane], p.py[lane]) : 0;
      if (out.tFarLimit && p.active[lane]) s.cut1.set(lane, std::min(s.cut1[lane], out.tFarLimit[s.pixel[lane]]));
    }
    if (cutBox_) {
      for (int a = 0; a < 3; ++a) {
        F t0 = -F(kInfF), t1 = F(kInfF);
        clipToPlane(s.rays, a, clipLo_[a], 1, t0, t1);
        clipToPlane(s.rays, a, clipHi_[a], 0, t0, t1);
        const M later = t0 > s.cut0;
        s.cut0 = simd::select(later, t0, s.cut0);
        s.cutFace = simd::select(later, I(a), s.cutFace);
        s.cut1 = simd::min(s.cut1, t1);
      }
    }
    s.cull0 = s.cut0;
    s.cull1 = s.cut1;
    setTieTolerance(s);
    for (int a = 0; a < 3; ++a) {
      clipToPlane(s.rays, a, meshLo_[a], 1, s.cull0, s.cull1);
      clipToPlane(s.rays, a, meshHi_[a], 0, s.cull0, s.cull1);
    }
    s.active = p.active & (s.cull0 <= s.cull1);
    uint32_t n = 0;
    for (int lane = 0; lane < W; ++lane) n += p.active[lane];
    out.rays += n;
    return simd::any(s.active);
  }

  // --- the barycentric ray-tet test (thesis Alg. 12 / 13) for W rays against one tet ---
  struct Planes {
    F beta[4], gamma[4];  // b_i(t) = beta_i + t gamma_i
  };
  RS_INLINE void planes(const TetRecord& r, const Rays<W>& ray, Planes& pl) const {
    for (int i = 0; i < 4; ++i) {
      const F nx(r.nx[i]), ny(r.ny[i]), nz(r.nz[i]);
      pl.beta[i] = nx * ray.o[0] + ny * ray.o[1] + nz * ray.o[2] + F(r.c[i]);
      pl.gamma[i] = nx * ray.d[0] + ny * ray.d[1] + nz * ray.d[2];
    }
  }
  // [near, far] of the rays inside the tet, starting from [t0, t1]; face: the face that
  // gave near (kFaceCut: near stayed t0). Returns the lanes with near < far.
  RS_INLINE M enterExit(const Planes& pl, const TetRecord& r, const Rays<W>& ray, F t0, F t1, F& nearT, F& farT,
                        I& face) const {
    nearT = t0;
    farT = t1;
    face = I(kFaceCut);
    M miss(false);
    for (int i = 0; i < 4; ++i) {
      const F ti = -pl.beta[i] / pl.gamma[i];
      // Parallel: |gamma| <= kParallel |n|_1 |d|_1, screened with the mesh's largest |n|_1
      // (ray.parMax) so that only faces (nearly) containing the ray pay for the exact test.
      M parallel = simd::abs(pl.gamma[i]) <= ray.parMax;
      if (simd::any(parallel)) {  // inside the face's half space up to the rounding of beta
        const float n1 = std::abs(r.nx[i]) + std::abs(r.ny[i]) + std::abs(r.nz[i]);
        parallel &= simd::abs(pl.gamma[i]) <= F(kParallel * n1) * ray.dNorm1;
        const F err = F(kPlaneRounding) * (simd::abs(F(r.nx[i]) * ray.o[0]) + simd::abs(F(r.ny[i]) * ray.o[1]) +
                                           simd::abs(F(r.nz[i]) * ray.o[2]) + F(std::abs(r.c[i])));
        miss |= parallel & (pl.beta[i] < -err);
      }
      const M enter = (pl.gamma[i] > F(0.0f)) & !parallel, leave = (pl.gamma[i] < F(0.0f)) & !parallel;
      const M later = enter & (ti > nearT);
      nearT = simd::select(later, ti, nearT);
      face = simd::select(later, I(i), face);
      farT = simd::select(leave & (ti < farT), ti, farT);
    }
    return (!miss) & (nearT < farT);
  }

  // --- first hits: opaque, iso, semi iso (and the entry tets of the volume modes) ---
  struct Hit {
    F t;
    I tet, face;
    M crease{false};  // ties with another tet's hit of a different normal (testTet)
  };

  // Traverses the tree for the lanes `active` within [cull0, cull1]; tests tets against
  // [cut0, cut1]; keeps the nearest hit per lane in h (h.t = +inf: none). anyHit: stop
  // at the first hit (shadow rays).
  void firstHit(const Setup& s, const F& cut0, const F& cut1, M active, Interest interest, Hit& h,
                bool anyHit = false) const {
    const TetAccel& acc = *acc_;
    const SkdNode* nodes = acc.nodeData();
    const TetRecord* recs = acc.records();
    const uint32_t* ids = acc.ids();
    const float iso = float(desc_.iso);
    struct Entry {
      uint32_t node;
      float lo, hi;
      F t0, t1;
    };
    Entry stack[kStackSize];
    int sp = 0;
    uint32_t node = 0;
    float nlo = acc.rootMin(), nhi = acc.rootMax();
    F t0 = simd::max(s.cull0, cut0), t1 = simd::min(s.cull1, cut1);
    const F rel(1e-6f);
    for (;;) {
      const M alive = active & (t0 <= t1) & (t0 <= h.t + s.tieTol);  // ties with h.t: see testTet
      const SkdNode& nd = nodes[node];
      bool visit = simd::any(alive) && (nd.info & skd::kImportant) && interesting(interest, nlo, nhi, iso);
      if (visit && skd::kind(nd.info) == skd::kLeaf) {
        F l0 = t0, l1 = t1;
        for (int k = 0; k < 2; ++k) {
          const int axis = int((nd.info >> (4 + 3 * k)) & 3u), side = int((nd.info >> (6 + 3 * k)) & 1u);
          clipToPlane(s.rays, axis, nd.plane[k], side, l0, l1);
        }
        l0 = l0 - rel * simd::abs(l0);
        l1 = l1 + rel * simd::abs(l1);
        const M in = alive & (l0 <= l1);
        if (simd::any(in)) {
          const bool all = (nd.info & skd::kAllImportant) != 0;
          const uint32_t end = nd.offset + skd::count(nd.info);
          for (uint32_t k = nd.offset; k < end; ++k) {
            if (!all && !(ids[k] & skd::kIdImportant)) continue;
            testTet(recs[k], int32_t(k), s, cut0, cut1, in, interest, iso, h);
          }
          if (anyHit && simd::all((!active) | (h.t < F(kInfF)))) return;
        }
        visit = false;
      }
      if (visit) {
        const int axis = int(skd::kind(nd.info));
        F lt0 = t0, lt1 = t1, rt0 = t0, rt1 = t1;
        clipToPlane(s.rays, axis, nd.plane[0], 0, lt0, lt1);
        clipToPlane(s.rays, axis, nd.plane[1], 1, rt0, rt1);
        lt0 = lt0 - rel * simd::abs(lt0);
        lt1 = lt1 + rel * simd::abs(lt1);
        rt0 = rt0 - rel * simd::abs(rt0);
        rt1 = rt1 + rel * simd::abs(rt1);
        float clo[2], chi[2];
        acc.childRanges(nd.info, nlo, nhi, clo, chi);
        // Near child first, by the direction of the packet's first live ray.
        int firstLane = 0;
        const uint32_t bits = alive.bits();
        firstLane = __builtin_ctz(bits);
        const bool leftFirst = s.rays.d[axis][firstLane] >= 0.0f;
        const int nearChild = leftFirst ? 0 : 1;
        const F& n0 = leftFirst ? lt0 : rt0;
        const F& n1 = leftFirst ? lt1 : rt1;
        const F& f0 = leftFirst ? rt0 : lt0;
        const F& f1 = leftFirst ? rt1 : lt1;
        if (sp < kStackSize) stack[sp++] = {nd.offset + uint32_t(1 - nearChild), clo[1 - nearChild], chi[1 - nearChild], f0, f1};
        node = nd.offset + uint32_t(nearChild);
        nlo = clo[nearChild];
        nhi = chi[nearChild];
        t0 = n0;
        t1 = n1;
        continue;
      }
      if (sp == 0) return;
      const Entry& e = stack[--sp];
      node = e.node;
      nlo = e.lo;
      nhi = e.hi;
      t0 = e.t0;
      t1 = e.t1;
    }
  }

  RS_INLINE void testTet(const TetRecord& r, int32_t id, const Setup& s, const F& cut0, const F& cut1, M lanes,
                         Interest interest, float iso, Hit& h) const {
    if (interest != Interest::kAll) {
      const float lo = std::min(std::min(r.s[0], r.s[1]), std::min(r.s[2], r.s[3]));
      const float hi = std::max(std::max(r.s[0], r.s[1]), std::max(r.s[2], r.s[3]));
      if (!interesting(interest, lo, hi, iso)) return;
    }
    Planes pl;
    planes(r, s.rays, pl);
    F nearT, farT;
    I face;
    const F limit = simd::min(cut1, h.t + s.tieTol);
    M hit = lanes & enterExit(pl, r, s.rays, cut0, limit, nearT, farT, face);
    // A segment shorter than the tie tolerance is a point: the ray only touches the tet at
    // an edge or vertex (hard case: lattice rays), which rounding left 1e-7 long and made a
    // hit with the touched tet's normal.
    hit &= (farT - nearT > s.tieTol) | (farT >= limit);
    if (simd::none(hit)) return;
    if (desc_.meshClip) hit &= !((face == I(kFaceCut)) & (s.cutFace == I(-2)));  // straddles the near plane
    F t = nearT;
    if (interest != Interest::kAll) {
      // The field along the ray is linear in the tet: v(t) = a + b t.
      F a(0.0f), b(0.0f);
      for (int i = 0; i < 4; ++i) {
        a += F(r.s[i]) * pl.beta[i];
        b += F(r.s[i]) * pl.gamma[i];
      }
      const F vin = a + b * nearT, vout = a + b * farT, fiso(iso);
      const F cross = simd::select(b != F(0.0f), (fiso - a) / simd::select(b != F(0.0f), b, F(1.0f)), nearT);
      const F tc = simd::min(simd::max(cross, nearT), farT);
      // v = sum s_i b_i carries the rounding of the b_i (large terms that cancel): a
      // crossing on a shared face may round to neither side in both tets (a pinhole), and a
      // value equal to the iso value at the entry rounds off it. Within that rounding err of
      // the iso value counts as on it: at the exit as reached (the hit is then on the exit
      // face; refineHit's Newton step puts it on the surface), at the entry as inside (hard
      // cases: a plateau at the iso value, iso at the field's extreme on the mesh's face,
      // where the rounding made half the rays miss and the others hit at a random depth).
      F err(0.0f);
      for (int i = 0; i < 4; ++i) err += simd::abs(F(r.s[i]) * pl.beta[i]);
      err = err * F(kIsoSlack);
      const F dIn = vin - fiso, dOut = vout - fiso;
      M inside, reaches;
      if (interest == Interest::kAbove) {
        inside = dIn >= -err;
        reaches = dOut >= -err;
      } else if (interest == Interest::kBelow) {
        inside = dIn <= err;
        reaches = dOut <= err;
      } else {
        inside = simd::abs(dIn) <= err;
        reaches = ((dIn < F(0.0f)) & (dOut >= -err)) | ((dIn > F(0.0f)) & (dOut <= err));
      }
      hit &= inside | reaches;
      t = simd::select(inside, nearT, tc);
      face = simd::select(inside, interest == Interest::kIso ? I(kFaceIso) : face, I(kFaceIso));
    }
    M better = hit & (t < h.t);
    // Hits of two tets that tie (the ray meets the surface on a shared edge or vertex, hard
    // case: lattice rays): the one whose face or iso surface the ray meets most head-on
    // gives the normal, as in the reference; rare, so per lane.
    M crease = h.crease & !better;
    const M close = hit & (simd::abs(t - h.t) <= s.tieTol);
    if (simd::any(close)) {
      const TetRecord* recs = acc_->records();
      for (int lane = 0; lane < W; ++lane) {
        if (!close[lane]) continue;
        const Vec3f o(s.rays.o[0][lane], s.rays.o[1][lane], s.rays.o[2][lane]);
        const Vec3f d(s.rays.d[0][lane], s.rays.d[1][lane], s.rays.d[2][lane]);
        const HitNormal a = hitNormal(r, o, d, t[lane], face[lane], s.tieTol[lane]);
        const HitNormal b = hitNormal(recs[h.tet[lane]], o, d, h.t[lane], h.face[lane], s.tieTol[lane]);
        const Vec3f dn = glm::normalize(d);
        const bool wins = std::abs(glm::dot(a.n, dn)) > std::abs(glm::dot(b.n, dn));
        better.set(lane, wins);
        // Faces meeting at an angle are an edge of the surface; iso patches of neighbouring
        // tets always differ a little (a piecewise linear field): the winner's gradient.
        const bool faces = face[lane] >= 0 && face[lane] < 4 && h.face[lane] >= 0 && h.face[lane] < 4;
        crease.set(lane, (wins ? a.crease : h.crease[lane]) || (faces && creased(a.n, b.n)));
        if (wins) t.set(lane, std::min(t[lane], h.t[lane]));
      }
    }
    h.t = simd::select(better, t, h.t);
    h.tet = simd::select(better, I(id), h.tet);
    h.face = simd::select(better, face, h.face);
    h.crease = crease;
  }

  // Whether face f of a tet has a neighbour that is drawn too (of interest, not empty).
  bool innerFace(const TetRecord& r, int f) const {
    const int32_t nb = r.neighbor[f];
    if (nb < 0) return false;
    const int32_t id = nb & kNeighborIdMask;
    const TetRecord& other = acc_->records()[id];
    const bool flat = other.c[0] == -1.0f && other.nx[0] == 0.0f && other.ny[0] == 0.0f && other.nz[0] == 0.0f;
    return !flat && (acc_ == shared_ || (acc_->ids()[id] & skd::kIdImportant));
  }

  // The unit normal of a hit's surface (0 for cuts: one plane for all tets) and whether the
  // hit lies on a crease of it. Face hits: the entry face; where several faces tie (the ray
  // enters through their edge or vertex) the one met most head-on, on a crease if their
  // normals differ. Iso hits: the gradient.
  struct HitNormal {
    Vec3f n{0.0f};
    bool crease = false;
    int face = -1;
  };
  // tol: kFaceTie tet sizes in t (Setup::tieTol); unit = false leaves h.n unnormalized
  // (shade needs only the face and the crease).
  HitNormal hitNormal(const TetRecord& r, const Vec3f& o, const Vec3f& d, float t, int face, float tol,
                      bool unit = true) const {
    HitNormal h;
    h.face = face;
    Vec3f n(0.0f);
    if (face >= 0 && face < 4) {
      // The entry faces (gamma > 0; flat faces have gamma 0) whose planes the ray crosses
      // within tol of t: |-beta / gamma - t| <= tol, as |beta + t gamma| <= tol gamma, for
      // the four faces at once (this runs for every shaded pixel).
      using F4 = simd::Float<4>;
      const F4 nx = F4::load(r.nx), ny = F4::load(r.ny), nz = F4::load(r.nz);
      const F4 gamma = nx * F4(d.x) + ny * F4(d.y) + nz * F4(d.z);
      const F4 beta = nx * F4(o.x) + ny * F4(o.y) + nz * F4(o.z) + F4::load(r.c);
      const simd::Mask<4> tie = (gamma > F4(0.0f)) & (simd::abs(beta + F4(t) * gamma) <= F4(tol) * gamma);
      int tied[4], ties = 0;
      for (unsigned bits = tie.bits(); bits != 0; bits &= bits - 1) tied[ties++] = __builtin_ctz(bits);
      if (ties == 0) {
        n = Vec3f(r.nx[face], r.ny[face], r.nz[face]);
      } else if (ties == 1) {  // the common case: no edge or vertex, no comparison
        h.face = tied[0];
        n = Vec3f(r.nx[h.face], r.ny[h.face], r.nz[h.face]);
      } else {
        float facing = -1.0f;
        for (int k = 0; k < ties; ++k) {
          const int i = tied[k];
          const Vec3f ni(r.nx[i], r.ny[i], r.nz[i]);
          const float len = glm::length(ni), cosine = glm::dot(ni, d) / len;
          if (facing >= 0.0f && creased(n, ni / len)) h.crease = true;
          if (cosine > facing) facing = cosine, h.face = i, n = ni / len;
        }
      }
    } else if (face == kFaceIso) {
      n = gradientOf(r, r.s);
    }
    if (!unit) {
      h.n = n;
      return h;
    }
    const float len = glm::length(n);
    h.n = len > 0.0f ? n / len : Vec3f(0.0f);
    return h;
  }
  // Unit normals (either orientation) of two surfaces that meet at an angle.
  static bool creased(const Vec3f& a, const Vec3f& b) {
    return glm::length(a) > 0.0f && glm::length(b) > 0.0f && std::abs(glm::dot(a, b)) < 1.0f - kCreaseCos;
  }

  // --- the packet: surfaces shaded, volume modes marched ---
  void tracePacket(const RayGen& gen, const RayPacket<W>& p, TileFragments& out) const {
    Setup s;
    if (!setup(gen, p, out, s)) return;
    if (isVolumetric()) {
      march(gen, s, out);
      return;
    }
    Hit h{F(kInfF), I(-1), I(kFaceCut)};
    firstHit(s, s.cut0, s.cut1, s.active, interest_, h);
    for (int lane = 0; lane < W; ++lane) {
      if (!s.active[lane] || !(h.t[lane] < kInfF)) continue;
      shade(gen, s, lane, h.t[lane], h.tet[lane], h.face[lane], h.crease[lane], out);
    }
  }

  // Barycentrics of lane's ray in tet at t.
  void barycentric(const TetRecord& r, const Vec3f& o, const Vec3f& d, float t, float b[4]) const {
    const Vec3f p = o + t * d;
    for (int i = 0; i < 4; ++i) b[i] = r.nx[i] * p.x + r.ny[i] * p.y + r.nz[i] * p.z + r.c[i];
  }
  float fieldAt(const MeshField& f, int32_t tet, const float b[4]) const {
    const auto& v = mesh_->tets[acc_->ids()[tet] & ~skd::kIdImportant];
    float s = 0.0f;
    for (int i = 0; i < 4; ++i) s += b[i] * f.values[size_t(v[size_t(i)])];
    return s;
  }
  // sum s_i n_i, as sum (s_i - s_0) n_i (the n_i sum to 0): exactly 0 for a constant field,
  // where the plain sum left rounding noise that shaded plateaus in random directions (hard
  // case: a plateau at the iso value; the reference's gradient is exactly 0 there).
  Vec3f gradientOf(const TetRecord& r, const float s[4]) const {
    Vec3f g(0.0f);
    for (int i = 1; i < 4; ++i) g += (s[i] - s[0]) * Vec3f(r.nx[i], r.ny[i], r.nz[i]);
    return g;
  }

  // One Newton step on the hit, relative to a vertex of the tet. The traversal's t comes
  // from b_i = n_i . o + c_i with the camera far away: |n_i| ~ 1 / tet size makes that
  // cancel, leaving errors of ~1e-2 tet sizes at 1 M tets. Evaluated at the hit relative
  // to a vertex on the surface, the residual is exact to float rounding of a tet-sized
  // difference: depth errors drop below 1e-4 tet sizes (tests, bench errors).
  float refineHit(const TetRecord& r, int32_t tet, int face, const Vec3f& o, const Vec3f& d, float t) const {
    if (face != kFaceIso && !(face >= 0 && face < 4)) return t;  // cuts: exact planes already
    const auto& verts = mesh_->tets[acc_->ids()[tet] & ~skd::kIdImportant];
    const Vec3f p = o + t * d;
    float residual, slope;
    if (face == kFaceIso) {
      const Vec3f v0(mesh_->points[size_t(verts[0])] - origin_);
      const Vec3f g = gradientOf(r, r.s);
      residual = r.s[0] + glm::dot(g, p - v0) - float(desc_.iso);
      slope = glm::dot(g, d);
    } else {
      const Vec3f vj(mesh_->points[size_t(verts[size_t((face + 1) % 4)])] - origin_);  // on the face
      const Vec3f n(r.nx[face], r.ny[face], r.nz[face]);
      residual = glm::dot(n, p - vj);
      slope = glm::dot(n, d);
    }
    if (!(slope != 0.0f)) return t;
    const float dt = -residual / slope;
    // A real correction is a small fraction of a tet; anything else is a degenerate case.
    return std::abs(dt) * glm::length(d) < 0.05f * meanEdge_ ? t + dt : t;
  }

  // Where the ray enters through an edge or a vertex, several faces tie; float rounding
  // picked one of them, often an inner face whose normal means nothing for the surface (hard
  // case: lattice rays entering the mesh through its faces' edges and vertices). Of the faces
  // (and, in testTet, the tets' hits) that tie within kFaceTie tet sizes, the one met most
  // head-on gives the hit; where their normals differ the hit is on a crease (an edge of the
  // surface, or of the iso surface across a shared face), which has no normal: it faces the
  // viewer, as a hit entering through an inner face does. The reference decides alike.
  void shade(const RayGen& gen, const Setup& s, int lane, float t, int32_t tet, int face, bool crease,
             TileFragments& out) const {
    const TetRecord& r = acc_->records()[tet];
    const Vec3f o(s.rays.o[0][lane], s.rays.o[1][lane], s.rays.o[2][lane]);
    const Vec3f d(s.rays.d[0][lane], s.rays.d[1][lane], s.rays.d[2][lane]);
    const Vec3f toEye = -glm::normalize(d);
    if (face >= 0 && face < 4) {
      const HitNormal hn = hitNormal(r, o, d, t, face, s.tieTol[lane], false);
      face = hn.face;
      crease = crease || hn.crease;
    }
    t = refineHit(r, tet, face, o, d, t);
    float b[4];
    barycentric(r, o, d, t, b);
    if (face >= 0 && face < 4) b[face] = 0.0f;  // on that face exactly (thesis 4.6.4.1)
    Vec3f n;
    if (crease || (face >= 0 && face < 4 && innerFace(r, face))) {
      // On a crease, or entering through a face whose neighbour is drawn as well (the ray
      // meets the mesh's surface exactly at an edge or a vertex of it): no normal.
      n = -gen.viewDir;
    } else if (face >= 0 && face < 4) {
      n = Vec3f(r.nx[face], r.ny[face], r.nz[face]);
    } else if (face == kFaceIso) {
      n = gradientOf(r, r.s);
    } else {
      const int cf = s.cutFace[lane];
      n = Vec3f(0.0f);
      if (cf >= 0) n[cf] = d[cf] > 0.0f ? -1.0f : 1.0f;
      else n = -gen.viewDir;
    }
    const float len = glm::length(n);
    n = len > 0.0f ? n / len : toEye;
    // Colour: opaque by the field (or colour field); surfaces by the material unless a
    // colour field is given.
    const bool byValue = desc_.mode == RenderMode::kOpaque || !desc_.colorField.empty();
    float cs[4];
    const auto& verts = mesh_->tets[acc_->ids()[tet] & ~skd::kIdImportant];
    for (int i = 0; i < 4; ++i) cs[i] = colorField_->values[size_t(verts[size_t(i)])];
    float value = 0.0f;
    for (int i = 0; i < 4; ++i) value += b[i] * cs[i];
    const float x = float((value - lo_) / (hi_ - lo_));
    Vec3f base = byValue ? Vec3f(colormap_.map(x)) : Vec3f(desc_.material.color);
    uint8_t shadowed[8] = {};
    if (desc_.shadows) shadowRays(o + t * d, n, toEye, shadowed);
    Vec3f color = shadePhong<float>(desc_.material, lights_, n, toEye, base, shadowed);
    // Iso lines and mesh edges, about a pixel wide at any distance (thesis 4.7.1.3, 4.7.2).
    // A pixel's size at depth t: rays are affine in the pixel (thesis 2.5.1).
    const float footprint =
        (gen.perspective ? glm::length(gen.dDirDx) * t : glm::length(gen.dOriginDx)) / gen.pixelStep;
    if (desc_.isoLines > 0) {
      const float step = 1.0f / float(desc_.isoLines);
      const float dv = std::abs(x - step * std::round(x / step));
      const float gx = glm::length(gradientOf(r, cs)) / float(hi_ - lo_);
      const float dist = gx > 0.0f ? dv / gx : kInfF;
      color = glm::mix(color, Vec3f(0.0f), 0.8f * coverage(dist, footprint));
    }
    if (desc_.meshEdges) {
      // Distance to the nearest other face of the tet: the surface point's distance to
      // the edges of the face it lies on.
      float dist = kInfF;
      for (int i = 0; i < 4; ++i) {
        if (i == face) continue;
        const float nl = glm::length(Vec3f(r.nx[i], r.ny[i], r.nz[i]));
        if (nl > 0.0f) dist = std::min(dist, std::max(b[i], 0.0f) / nl);
      }
      color = glm::mix(color, Vec3f(0.08f, 0.08f, 0.1f), 0.85f * coverage(dist, footprint));
    }
    const size_t px = s.pixel[lane];
    out.depth[px] = t;
    out.rgba[px * 4 + 0] = color.r;
    out.rgba[px * 4 + 1] = color.g;
    out.rgba[px * 4 + 2] = color.b;
    out.rgba[px * 4 + 3] = 1.0f;
    out.value[px] = value;
  }

  // A line of the given world distance from the point covers the pixel by this much: 1
  // within half a footprint, fading to 0 at one and a half.
  static float coverage(float dist, float footprint) {
    return std::clamp(1.5f - dist / std::max(footprint, 1e-30f), 0.0f, 1.0f);
  }

  void shadowRays(const Vec3f& p, const Vec3f& n, const Vec3f& toEye, uint8_t shadowed[8]) const {
    const Vec3f facing = glm::dot(n, toEye) < 0.0f ? -n : n;
    for (size_t li = 0; li < lights_.size() && li < 8; ++li) {
      if (lights_[li].type != Light::Type::kDirectional) continue;
      const Vec3f towards = flushDenormals(-glm::normalize(Vec3f(lights_[li].direction)));
      if (glm::dot(facing, towards) <= 0.0f) continue;
      // Start a hundredth of a tet off the surface, towards the light's side.
      const Vec3f start = p + (0.01f * meanEdge_) * facing;
      shadowed[li] = occluded(start, towards);
    }
  }

  bool occluded(const Vec3f& start, const Vec3f& dir) const {
    Setup s;
    for (int a = 0; a < 3; ++a) {
      s.rays.o[a] = F(start[a]);
      s.rays.d[a] = F(dir[a]);
      s.rays.inv[a] = F(1.0f) / s.rays.d[a];
      s.rays.dZero[a] = s.rays.d[a] == F(0.0f);
      s.rays.dPos[a] = s.rays.d[a] >= F(0.0f);
    }
    s.rays.setNorm(acc_->maxFaceNorm1());
    s.cut0 = F(0.0f);
    s.cut1 = F(kInfF);
    s.cutFace = I(-2);
    if (cutBox_)
      for (int a = 0; a < 3; ++a) {
        clipToPlane(s.rays, a, clipLo_[a], 1, s.cut0, s.cut1);
        clipToPlane(s.rays, a, clipHi_[a], 0, s.cut0, s.cut1);
      }
    s.cull0 = s.cut0;
    s.cull1 = s.cut1;
    setTieTolerance(s);
    for (int a = 0; a < 3; ++a) {
      clipToPlane(s.rays, a, meshLo_[a], 1, s.cull0, s.cull1);
      clipToPlane(s.rays, a, meshHi_[a], 0, s.cull0, s.cull1);
    }
    M lane0(false);
    lane0.set(0, true);
    s.active = lane0 & (s.cull0 <= s.cull1);
    if (simd::none(s.active)) return false;
    Hit h{F(kInfF), I(-1), I(kFaceCut)};
    firstHit(s, s.cut0, s.cut1, s.active, interest_, h, true);
    return h.t[0] < kInfF;
  }

  // --- volume, MIP, x-ray: incremental traversal tet to tet (thesis 4.5.4, 4.6.4.3) ---
  // The entry tets come from the packet traversal (SIMD over rays); the walk then goes
  // ray by ray, the four faces of a tet in one 4-wide operation (the record holds each
  // plane component of the four faces side by side: one aligned load each, 4.6.2).
  // Volume mode composites a round's segments together (tet_composite.h).
  struct Lane {
    float first = kInfF, best = -kInfF, bestT = kInfF, sum = 0.0f;  // x-ray: first, sum; MIP: best
    bool lost = false;
    uint64_t steps = 0;
  };

  void march(const RayGen& gen, Setup& s, TileFragments& out) const {
    (void)gen;
    const float lo = float(lo_), inv = float(1.0 / (hi_ - lo_));
    Lane lanes[W];
    TetComposite<W> comp;
    comp.clear();
    alignas(32) float dlen[W];
    const bool volume = desc_.mode == RenderMode::kVolume;
    for (int lane = 0; lane < W; ++lane)
      dlen[lane] = std::sqrt(s.rays.d[0][lane] * s.rays.d[0][lane] + s.rays.d[1][lane] * s.rays.d[1][lane] +
                             s.rays.d[2][lane] * s.rays.d[2][lane]);
    // Entry tets: the first hit (any tet of interest), later re-entries past an exit.
    F start = s.cut0;
    M pending = s.active;
    const float crack = 1e-4f * meanEdge_;  // a re-entry this close to the exit: a crack
    float exitT[W] = {};
    bool flatExit[W] = {};
    bool reentry = false;
    while (simd::any(pending)) {
      Hit h{F(kInfF), I(-1), I(kFaceCut)};
      firstHit(s, start, s.cut1, pending, Interest::kAll, h);
      M exited(false);
      // The rays walk side by side, one tet each in turn: independent dependency chains
      // (and cache misses) that the core overlaps.
      Walker walkers[W];
      int live[W], n = 0;
      for (int lane = 0; lane < W; ++lane) {
        if (!pending[lane] || !(h.t[lane] < kInfF)) continue;
        if (reentry && !flatExit[lane] && (h.t[lane] - exitT[lane]) * dlen[lane] < 2.0f * crack)
          lanes[lane].lost = true;
        flatExit[lane] = false;
        Walker& w = walkers[lane];
        w.st = &lanes[lane];
        w.lane = lane;
        for (int a = 0; a < 3; ++a) w.o[a] = simd::Float<4>(s.rays.o[a][lane]), w.d[a] = simd::Float<4>(s.rays.d[a][lane]);
        w.dlen = dlen[lane];
        w.dNorm1 = s.rays.dNorm1[lane];
        w.parMax = kParallel * acc_->maxFaceNorm1() * w.dNorm1;
        w.cut1 = s.cut1[lane];
        w.cur = h.tet[lane];
        w.entry = h.face[lane];
        w.t = h.t[lane];
        live[n++] = lane;
      }
      const WalkContext cx{acc_->records(), acc_->ids(), acc_ != shared_,
                           desc_.earlyTermination && desc_.mode == RenderMode::kVolume, lo, inv, crack};
      const auto finish = [&](int lane, int status) {
        if (status != kLeft) return;
        exited.set(lane, true);
        exitT[lane] = walkers[lane].exitT;
        flatExit[lane] = walkers[lane].flat;
      };
      while (n > 0) {
        if (!volume) {
          for (int k = 0; k < n;) {
            Walker& w = walkers[live[k]];
            const int status = step<false>(w, cx, nullptr);
            if (status == kWalking) {
              ++k;
              continue;
            }
            finish(live[k], status);
            live[k] = live[--n];
          }
          continue;
        }
        // Volume: a round of one step per ray, then its segments composited together;
        // early termination after the composite, as right after each segment before.
        TetSegments<W> seg{};
        int status[W];
        for (int k = 0; k < n; ++k) status[live[k]] = step<true>(walkers[live[k]], cx, &seg);
        compositeRound(table_, comp, seg, dlen, lo, inv);
        for (int k = 0; k < n;) {
          const int lane = live[k];
          int st = status[lane];
          if (st == kWalking && cx.stopEarly && comp.tr[lane] < 0.005f) st = kDone;
          if (st == kWalking) {
            ++k;
            continue;
          }
          finish(lane, st);
          live[k] = live[--n];
        }
      }
      // Re-entry pass for the rays that left through the boundary (non-convex meshes,
      // thesis 4.7.3) or stepped over a flat tet: look again beyond a hair past the exit.
      pending = exited;
      reentry = true;
      for (int lane = 0; lane < W; ++lane)
        if (pending[lane]) start.set(lane, exitT[lane] + crack / dlen[lane]);
    }
    for (int lane = 0; lane < W; ++lane) {
      if (!s.active[lane]) continue;
      const Lane& st = lanes[lane];
      out.lostRays += st.lost;
      const size_t px = s.pixel[lane];
      float rgba[4] = {0, 0, 0, 0}, depth = kInfF, value = std::numeric_limits<float>::quiet_NaN();
      if (volume) {
        rgba[0] = comp.r[lane];
        rgba[1] = comp.g[lane];
        rgba[2] = comp.b[lane];
        rgba[3] = 1.0f - comp.tr[lane];
        depth = comp.first[lane];
      } else if (desc_.mode == RenderMode::kMip) {
        const float g = std::clamp((st.best - lo) * inv, 0.0f, 1.0f);
        if (g > 0.0f) rgba[0] = rgba[1] = rgba[2] = rgba[3] = g, depth = st.bestT, value = st.best;
      } else {  // x-ray
        const float g = 1.0f - std::exp(-st.sum / float(unitDistance_));
        if (g > 0.0f) rgba[0] = rgba[1] = rgba[2] = rgba[3] = g, depth = st.first;
      }
      if (!(rgba[3] > 0.0f)) continue;
      out.depth[px] = depth;
      for (int c = 0; c < 4; ++c) out.rgba[px * 4 + size_t(c)] = rgba[c];
      out.value[px] = value;
    }
  }

  // One ray walking from tet cur (entered through face `entry`, or a cut) at t towards
  // cut1 or the boundary.
  struct Walker {
    Lane* st = nullptr;
    simd::Float<4> o[3], d[3];
    float dlen = 1.0f, cut1 = 0.0f, t = 0.0f, vin = 0.0f, exitT = 0.0f;
    float dNorm1 = 0.0f, parMax = 0.0f;  // |d|_1; kParallel |d|_1 times the mesh's largest |n|_1
    int32_t cur = 0;
    int entry = -1, lane = 0;
    bool haveVin = false, flat = false;
  };
  static constexpr int kWalking = 0, kDone = 1, kLeft = 2;

  // One tet of w's walk: kWalking (on to the next tet), kDone (cut1 reached, opaque, or
  // lost), kLeft (left the mesh at w.exitT; w.flat: stopped at a tet with no exit face, a
  // flat one, to be stepped over).
  // What every step reads, hoisted out of the walk.
  struct WalkContext {
    const TetRecord* recs;
    const uint32_t* ids;
    bool roi;        // some tets are off: they add nothing
    bool stopEarly;  // early ray termination (volume mode)
    float lo, inv, crack;
  };

  // kDefer (volume mode): the segment goes to seg for compositeRound, and early termination
  // is the caller's (after the composite). The cycle guard then counts a step that also
  // ends the ray by opacity: a ray of 4 M tets is lost either way.
  template <bool kDefer>
  RS_INLINE int step(Walker& w, const WalkContext& cx, TetSegments<W>* seg) const {
    using F4 = simd::Float<4>;
    using I4 = simd::Int<4>;
    alignas(16) static constexpr int32_t kIota[4] = {0, 1, 2, 3};
    const TetRecord& r = cx.recs[w.cur];
    const F4 nx = F4::load(r.nx), ny = F4::load(r.ny), nz = F4::load(r.nz);
    const F4 beta = nx * w.o[0] + ny * w.o[1] + nz * w.o[2] + F4::load(r.c);
    const F4 gamma = nx * w.d[0] + ny * w.d[1] + nz * w.d[2];
    const F4 ti = -beta / gamma;
    // Faces parallel to the ray (kParallel) are no exits: a ray in a shared face or along a
    // shared edge would otherwise step sideways between the tets around it. The exact test,
    // gamma < -kParallel |n|_1 |d|_1, only differs from the screen with the mesh's largest
    // |n|_1 (w.parMax) for rays (nearly) in a face: those faces alone pay for it (20 % of
    // the walk's time when every face did).
    const simd::Mask<4> other = I4::load(kIota) != I4(w.entry);
    simd::Mask<4> cand = (gamma < F4(-w.parMax)) & other;
    const simd::Mask<4> close = (gamma < F4(0.0f)) & !cand & other;
    if (simd::any(close)) {
      const F4 n1 = simd::abs(nx) + simd::abs(ny) + simd::abs(nz);
      cand |= close & (gamma < -(F4(kParallel * w.dNorm1) * n1));
    }
    const F4 tsel = simd::select(cand, ti, F4(kInfF));
    float tex = simd::reduceMin(tsel);
    if (!(tex < kInfF)) {
      w.exitT = w.t;
      w.flat = true;
      return kLeft;
    }
    const int exf = __builtin_ctz((cand & (tsel == F4(tex))).bits());
    tex = std::max(tex, w.t);
    const float end = std::min(tex, w.cut1);
    const F4 sv = F4::load(r.s);
    if (!w.haveVin) {
      const F4 bin = sv * (beta + gamma * F4(w.t));
      w.vin = (bin[0] + bin[1]) + (bin[2] + bin[3]);
      w.haveVin = true;
    }
    const F4 bout = sv * (beta + gamma * F4(end));
    const float vout = (bout[0] + bout[1]) + (bout[2] + bout[3]);
    Lane& st = *w.st;
    if (end > w.t && (!cx.roi || (cx.ids[w.cur] & skd::kIdImportant))) {
      if constexpr (kDefer) {
        seg->t0[w.lane] = w.t;
        seg->t1[w.lane] = end;
        seg->vin[w.lane] = w.vin;
        seg->vout[w.lane] = vout;
        seg->bits |= 1u << w.lane;
      } else {
        accumulate(st, w.t, end, w.vin, vout, w.dlen, cx.lo, cx.inv);
      }
    }
    w.vin = vout;
    if (end >= w.cut1) return kDone;  // (early termination: after compositeRound)
    if (++st.steps > kMaxSteps) {
      st.lost = true;
      return kDone;
    }
    int32_t nb = r.neighbor[exf];
    if (nb < 0) {
      // Leaving through the boundary: a face whose exit ties within rounding and that has
      // a neighbour keeps the ray inside (edges on the boundary).
      const float tol = 1e-6f * std::max(std::abs(tex), 1.0f) + 1e-5f * cx.crack / w.dlen;
      for (int i = 0; i < 4; ++i) {
        if (r.neighbor[i] < 0 || !cand[i]) continue;  // cand: not the entry, not parallel
        if (ti[i] <= tex + tol) {
          nb = r.neighbor[i];
          break;
        }
      }
      if (nb < 0) {
        w.exitT = end;
        w.flat = false;
        return kLeft;
      }
    }
    w.cur = nb & kNeighborIdMask;
    w.entry = nb >> kNeighborFaceShift;
    w.t = end;
    // The next record is read when this walker's turn comes again, after the other rays'
    // steps: ask for its two cache lines now.
    const char* next = reinterpret_cast<const char*>(cx.recs + w.cur);
    __builtin_prefetch(next);
    __builtin_prefetch(next + 64);
    return kWalking;
  }

  // MIP and x-ray: one segment [t0, t1] of a ray inside a tet, the field linear from vin to
  // vout (volume mode: compositeRound).
  void accumulate(Lane& st, float t0, float t1, float vin, float vout, float dlen, float lo, float inv) const {
    if (desc_.mode == RenderMode::kMip) {
      if (vin > st.best) st.best = vin, st.bestT = t0;
      if (vout > st.best) st.best = vout, st.bestT = t1;
      return;
    }
    const float xin = std::clamp((vin - lo) * inv, 0.0f, 1.0f), xout = std::clamp((vout - lo) * inv, 0.0f, 1.0f);
    const float add = 0.5f * (xin + xout) * (t1 - t0) * dlen;
    if (add > 0.0f && st.first == kInfF) st.first = t0;
    st.sum += add;
  }

  std::shared_ptr<const TetMesh> mesh_;
  ObjectDesc desc_;
  std::vector<Light> lights_;
  std::shared_ptr<const TetAccel> shared_, acc_;
  ColorMap colormap_;
  const MeshField* colorField_ = nullptr;
  double lo_ = 0.0, hi_ = 1.0;
  Box3d bounds_;
  Vec3d origin_;
  Vec3f meshLo_, meshHi_, clipLo_, clipHi_;
  bool cutBox_ = false, empty_ = false;
  float meanEdge_ = 1.0f;
  double unitDistance_ = 1.0;
  TransferTable table_;
  Interest interest_ = Interest::kAll;
};

}  // namespace

namespace {

// The factory of this ISA's compilation (kernel_isa.h); makeTetRenderer dispatches to it.
std::unique_ptr<ObjectRenderer> tetRenderer(std::shared_ptr<const TetMesh> mesh, const ObjectDesc& desc,
                                            const std::vector<Light>& lights, std::shared_ptr<const TetAccel> accel) {
  if (desc.mode == RenderMode::kAverage)
    throw Error("mode 'average' is for grids; tet meshes have xray (the integral) and volume");
  if (!desc.colorField.empty()) mesh->field(desc.colorField);  // names the fields if missing
  switch (desc.packet) {
    case 1: return std::make_unique<TetRenderer<1>>(mesh, desc, lights, std::move(accel));
    case 4: return std::make_unique<TetRenderer<4>>(mesh, desc, lights, std::move(accel));
    case 8: return std::make_unique<TetRenderer<8>>(mesh, desc, lights, std::move(accel));
  }
  throw errorf("packet ", desc.packet, " is not one of 1, 4 (2x2), 8 (4x2)");
}

}  // namespace

}  // namespace rs

extern "C" const rs::kernels::TetEntries RS_KERNEL_ENTRY(rs_tet_kernels_) = {&rs::tetRenderer};
