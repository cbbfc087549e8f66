// The SIMD tet ray tracer's renderer (tet_kernels.h says what it draws and how it treats
// degenerate input): one class per packet width W, its parts defined by concern in
//   tet_rays.h       rays, the plane cut, what each mode looks for, the tolerances;
//   tet_first_hit.h  ray setup, the skd-tree traversal of a packet to its first tets, the
//                    barycentric ray-tet test, shadow rays;
//   tet_shading.h    the hit's normal, refinement and shading, iso lines and mesh edges;
//   tet_march.h      volume, MIP and x-ray: the walk from tet to tet;
//   tet_composite.h  volume rendering's compositing of a round of the walk.
// Only tet_kernels.cpp (compiled once per ISA, render/kernels/kernel_isa.h) includes these.
#pragma once

#include <algorithm>
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include "accel/tet/tet_accel.h"
#include "math/simd/packet.h"
#include "render/kernels/grid/grid_kernel_base.h"
#include "render/kernels/tet/tet_composite.h"
#include "render/kernels/tet/tet_rays.h"
#include "render/object_renderer.h"
#include "render/ray_packet.h"
#include "render/shading/colormap.h"
#include "render/shading/phong.h"
#include "render/shading/transfer_function.h"
#include "util/error.h"

namespace rs::tet {

template <int W>
class TetRenderer final : public ObjectRenderer {
  using F = simd::Float<W>;
  using I = simd::Int<W>;
  using M = simd::Mask<W>;

 public:
  TetRenderer(std::shared_ptr<const TetMesh> mesh, const ObjectDesc& desc, const std::vector<Light>& lights,
              std::shared_ptr<const TetAccel> shared)
      : mesh_(std::move(mesh)), desc_(desc), lights_(lights), shared_(std::move(shared)),
        colormap_(objectColorMap(desc)) {
    const MeshField& field = mesh_->field(desc_.field);
    isoField_ = &field;
    const ValueRange r = field.range();
    colorField_ = desc_.tet.colorField.empty() ? &field : &mesh_->field(desc_.tet.colorField);
    const ValueRange cr = colorField_->range();
    const bool ownWindow = desc_.tet.colorField.empty() || isVolumetric();
    const ValueRange& wr = ownWindow ? r : cr;
    lo_ = desc_.windowLo.value_or(wr.valid() ? wr.min : 0.0);
    hi_ = desc_.windowHi.value_or(wr.valid() ? wr.max : 1.0);
    if (!(hi_ > lo_)) hi_ = lo_ + 1.0;
    bounds_ = tetObjectBounds(*mesh_, desc_);
    origin_ = shared_->origin();
    const Box3d meshBox = mesh_->bounds();
    meshLo_ = Vec3f(meshBox.lo - origin_);
    meshHi_ = Vec3f(meshBox.hi - origin_);
    cutBox_ = desc_.clipBox.has_value() && !desc_.tet.meshClip;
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
    unitDistance_ = tfUnitDistance(desc_.volume.transferFunction, meshBox);
    table_ = TransferTable(desc_.volume.transferFunction, colormap_, unitDistance_);
    interest_ = desc_.mode == RenderMode::kIso            ? Interest::kIso
                : desc_.mode == RenderMode::kSemiIsoAbove ? Interest::kAbove
                : desc_.mode == RenderMode::kSemiIsoBelow ? Interest::kBelow
                                                          : Interest::kAll;
    // Regions of interest and mesh clipping are importance bits of this renderer's copy
    // of the tree (the records stay shared).
    const bool regions = !desc_.labels.empty();
    if (regions || (desc_.tet.meshClip && desc_.clipBox)) {
      if (regions && mesh_->regions.empty())
        throw Error("labels: this mesh has no per-tet 'region' cell field to select regions from");
      auto own = std::make_shared<TetAccel>(*shared_);
      own->setImportance([&](uint32_t t) {
        if (regions && std::find(desc_.labels.begin(), desc_.labels.end(), int64_t(mesh_->regions[t])) ==
                           desc_.labels.end())
          return false;
        if (desc_.tet.meshClip && desc_.clipBox) {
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
    // The pixels' rays in double (exactCrossing); null for rays of no pixel (shadow rays).
    const RayGen* gen = nullptr;
    int px[W], py[W];
  };
  void setTieTolerance(Setup& s) const;
  // The culling interval: the cut interval [cut0, cut1] inside the mesh box; and tieTol.
  void cullToMesh(Setup& s) const;

  bool setup(const RayGen& gen, const RayPacket<W>& p, TileFragments& out, Setup& s) const;

  // --- the barycentric ray-tet test (thesis Alg. 12 / 13) for W rays against one tet ---
  struct Planes {
    F beta[4], gamma[4];  // b_i(t) = beta_i + t gamma_i
  };
  RS_INLINE void planes(const TetRecord& r, const Rays<W>& ray, Planes& pl) const;
  // [near, far] of the rays inside the tet, starting from [t0, t1]; face: the face that
  // gave near (kFaceCut: near stayed t0). Returns the lanes with near < far.
  RS_INLINE M enterExit(const Planes& pl, const TetRecord& r, const Rays<W>& ray, F t0, F t1, F& nearT, F& farT,
                        I& face) const;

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
                bool anyHit = false) const;

  // Iso and semi-iso hits decided within kVerifyMargin float roundings of the iso value at
  // the tet's entry or exit are decided again in double with the pixel's exact ray: where a
  // ray grazes the surface, the float ray and the slack that closes pinholes on shared faces
  // (kIsoSlack) made rays that only come near the surface hit it, a layer or a tet mesh
  // away from the true hit (issue 23). The exact ray's span in the tet (the mesh's double
  // points) and, when it does not cross there, in the neighbour across the face the
  // crossing was near. false: no crossing (drop the hit); true: t is the crossing, or is
  // kept when the exact ray is inside already at the entry or the exact test cannot decide.
  // 4 roundings (err is one rounding of the sum of four terms; the float ray's own rounding
  // is of the same order): on the 1.88 M tet aneurysm 4 and 8 remove every far hit, 2 leaves
  // one (5e-2 mean edges). Each doubling verifies twice the hits: 64 verified 10-40 % of the
  // hits on gen:tetcube:6 and cost 17 % of its iso frame time, 4 about 1 % (RESULTS.md).
  static constexpr float kVerifyMargin = 4.0f;
  // The lanes of `close` of tet `id`'s test decided again (out of the test's hot loop).
  void verifyClose(int32_t id, const Setup& s, M close, Interest interest, float iso, M& hit, F& t, I& face,
                   I& tets) const;
  // record: in, the tet's record; out, the record of the tet the crossing is in.
  bool exactCrossing(int32_t& record, const Setup& s, int lane, Interest interest, float iso, float& t,
                     bool& atEntry) const;
  struct ExactSpan {
    bool valid = false;  // false: a degenerate tet (no test)
    double t0 = 0.0, t1 = 0.0, v0 = 0.0, v1 = 0.0;
    int entryFace = -1, exitFace = -1;
  };
  ExactSpan exactSpan(size_t tet, const Vec3d& o, const Vec3d& d) const;

  RS_INLINE void testTet(const TetRecord& r, int32_t id, const Setup& s, const F& cut0, const F& cut1, M lanes,
                         Interest interest, float iso, Hit& h) const;

  // Whether face f of a tet has a neighbour that is drawn too (of interest, not empty).
  bool innerFace(const TetRecord& r, int f) const;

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
                      bool unit = true) const;
  // Unit normals (either orientation) of two surfaces that meet at an angle.
  static bool creased(const Vec3f& a, const Vec3f& b);

  // --- the packet: surfaces shaded, volume modes marched ---
  void tracePacket(const RayGen& gen, const RayPacket<W>& p, TileFragments& out) const;

  // Barycentrics of lane's ray in tet at t.
  void barycentric(const TetRecord& r, const Vec3f& o, const Vec3f& d, float t, float b[4]) const;
  float fieldAt(const MeshField& f, int32_t tet, const float b[4]) const;
  // sum s_i n_i, as sum (s_i - s_0) n_i (the n_i sum to 0): exactly 0 for a constant field,
  // where the plain sum left rounding noise that shaded plateaus in random directions (hard
  // case: a plateau at the iso value; the reference's gradient is exactly 0 there).
  Vec3f gradientOf(const TetRecord& r, const float s[4]) const;

  // One Newton step on the hit, relative to a vertex of the tet. The traversal's t comes
  // from b_i = n_i . o + c_i with the camera far away: |n_i| ~ 1 / tet size makes that
  // cancel, leaving errors of ~1e-2 tet sizes at 1 M tets. Evaluated at the hit relative
  // to a vertex on the surface, the residual is exact to float rounding of a tet-sized
  // difference: depth errors drop below 1e-4 tet sizes (tests, bench errors).
  // g: the tet's field gradient (iso hits).
  float refineHit(const TetRecord& r, int32_t tet, int face, const Vec3f& o, const Vec3f& d, float t,
                  const Vec3f& g) const;
  // Iso hits that lie outside their tet after refineHit (by more than kPolishOutside in
  // barycentric coordinates b) or where the ray meets the iso plane at less than kPolishCos:
  // shade finds the crossing again in double with the pixel's exact ray, in the tet or across
  // the face it is near (exactCrossing), as the grid kernels' polishedDepth. refineHit's float
  // Newton step extrapolates the tet's plane: where the ray grazes the surface it went past
  // the tet's exit face to 3e-2 mean edges off on the aneurysm (issue 23).
  static constexpr float kPolishCos = 0.05f;
  static constexpr float kPolishOutside = 1e-5f;
  bool needsPolish(const Vec3f& g, const float b[4], const Vec3f& d) const;

  // Where the ray enters through an edge or a vertex, several faces tie; float rounding
  // picked one of them, often an inner face whose normal means nothing for the surface (hard
  // case: lattice rays entering the mesh through its faces' edges and vertices). Of the faces
  // (and, in testTet, the tets' hits) that tie within kFaceTie tet sizes, the one met most
  // head-on gives the hit; where their normals differ the hit is on a crease (an edge of the
  // surface, or of the iso surface across a shared face), which has no normal: it faces the
  // viewer, as a hit entering through an inner face does. The reference decides alike.
  // polished: t is already the exact crossing (exactCrossing moved the hit to this tet).
  void shade(const RayGen& gen, const Setup& s, int lane, float t, int32_t tet, int face, bool crease,
             TileFragments& out, bool polished = false) const;

  // A line of the given world distance from the point covers the pixel by this much: 1
  // within half a footprint, fading to 0 at one and a half.
  static float coverage(float dist, float footprint);

  void shadowRays(const Vec3f& p, const Vec3f& n, const Vec3f& toEye, uint8_t shadowed[8]) const;

  bool occluded(const Vec3f& start, const Vec3f& dir) const;

  // --- volume, MIP, x-ray: incremental traversal tet to tet (thesis 4.5.4, 4.6.4.3) ---
  // The entry tets come from the packet traversal (SIMD over rays); the walk then goes
  // ray by ray, the four faces of a tet in one 4-wide operation (the record holds each
  // plane component of the four faces side by side: one aligned load each, 4.6.2).
  // Volume mode composites a round's segments together (tet_composite.h).
  struct Lane {
    float first = kInfF, best = -kInfF, bestT = kInfF, sum = 0.0f;  // x-ray: first, sum; MIP: best
    bool lost = false;
    uint32_t concaveExits = 0;
    uint64_t steps = 0;
  };

  void march(const RayGen& gen, Setup& s, TileFragments& out) const;
  // A ray that left through the boundary of tet `record` and came back within the crack
  // distance: whether the pixel's exact ray really leaves through a boundary face of it (a
  // concave edge of the boundary) rather than through a face it shares (a crack: float
  // rounding picked the wrong exit face). False where it cannot tell (no exact ray).
  bool exitsAtBoundary(int32_t record, const Setup& s, int lane) const;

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
  RS_INLINE int step(Walker& w, const WalkContext& cx, TetSegments<W>* seg) const;

  // MIP and x-ray: one segment [t0, t1] of a ray inside a tet, the field linear from vin to
  // vout (volume mode: compositeRound).
  void accumulate(Lane& st, float t0, float t1, float vin, float vout, float dlen, float lo, float inv) const;

  std::shared_ptr<const TetMesh> mesh_;
  ObjectDesc desc_;
  std::vector<Light> lights_;
  std::shared_ptr<const TetAccel> shared_, acc_;
  ColorMap colormap_;
  const MeshField* colorField_ = nullptr;
  const MeshField* isoField_ = nullptr;  // the field the tree and records are of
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

}  // namespace rs::tet
