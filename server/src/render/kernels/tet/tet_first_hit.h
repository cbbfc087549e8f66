// TetRenderer (tet_renderer.h): ray setup, the packet traversal of the skd-tree to the first
// tets of interest (thesis 4.5.1-4.5.3), the barycentric ray-tet test (Alg. 12 / 13), shadow rays.
#pragma once

#include "render/kernels/tet/tet_renderer.h"

namespace rs::tet {

template <int W>
inline void TetRenderer<W>::setTieTolerance(Setup& s) const {
  const F len = simd::sqrt(s.rays.d[0] * s.rays.d[0] + s.rays.d[1] * s.rays.d[1] + s.rays.d[2] * s.rays.d[2]);
  s.tieTol = F(kFaceTie * meanEdge_) / simd::max(len, F(1e-30f));
}

template <int W>
inline void TetRenderer<W>::cullToMesh(Setup& s) const {
  s.cull0 = s.cut0;
  s.cull1 = s.cut1;
  setTieTolerance(s);
  for (int a = 0; a < 3; ++a) {
    clipToPlane(s.rays, a, meshLo_[a], 1, s.cull0, s.cull1);
    clipToPlane(s.rays, a, meshHi_[a], 0, s.cull0, s.cull1);
  }
}

template <int W>
inline bool TetRenderer<W>::setup(const RayGen& gen, const RayPacket<W>& p, TileFragments& out, Setup& s) const {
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
  s.gen = &gen;
  for (int lane = 0; lane < W; ++lane) {
    s.px[lane] = p.px[lane];
    s.py[lane] = p.py[lane];
  }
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
  cullToMesh(s);
  s.active = p.active & (s.cull0 <= s.cull1);
  uint32_t n = 0;
  for (int lane = 0; lane < W; ++lane) n += p.active[lane];
  out.rays += n;
  return simd::any(s.active);
}

template <int W>
RS_INLINE void TetRenderer<W>::planes(const TetRecord& r, const Rays<W>& ray, Planes& pl) const {
  for (int i = 0; i < 4; ++i) {
    const F nx(r.nx[i]), ny(r.ny[i]), nz(r.nz[i]);
    pl.beta[i] = nx * ray.o[0] + ny * ray.o[1] + nz * ray.o[2] + F(r.c[i]);
    pl.gamma[i] = nx * ray.d[0] + ny * ray.d[1] + nz * ray.d[2];
  }
}

template <int W>
RS_INLINE auto TetRenderer<W>::enterExit(const Planes& pl, const TetRecord& r, const Rays<W>& ray, F t0, F t1,
    F& nearT, F& farT, I& face) const -> M {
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

template <int W>
inline void TetRenderer<W>::firstHit(const Setup& s, const F& cut0, const F& cut1, M active, Interest interest,
    Hit& h, bool anyHit) const {
  const TetAccel& acc = *acc_;
  const SkdNode* nodes = acc.nodeData();
  const TetRecord* recs = acc.records();
  const uint32_t* ids = acc.ids();
  const float iso = float(desc_.iso.value);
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

template <int W>
RS_INLINE void TetRenderer<W>::testTet(const TetRecord& r, int32_t id, const Setup& s, const F& cut0, const F& cut1,
    M lanes, Interest interest, float iso, Hit& h) const {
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
  if (desc_.tet.meshClip) hit &= !((face == I(kFaceCut)) & (s.cutFace == I(-2)));  // straddles the near plane
  F t = nearT;
  I tets(id);  // the hit's tet: this one, or the neighbour the exact crossing is in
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
    const F margin = err * F(kVerifyMargin);
    const M close = hit & ((simd::abs(dIn) <= margin) | (simd::abs(dOut) <= margin));
    if (s.gen && simd::any(close)) [[unlikely]]
      verifyClose(id, s, close, interest, iso, hit, t, face, tets);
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
  h.tet = simd::select(better, tets, h.tet);
  h.face = simd::select(better, face, h.face);
  h.crease = crease;
}

template <int W>
RS_NOINLINE void TetRenderer<W>::verifyClose(int32_t id, const Setup& s, M close, Interest interest, float iso, M& hit,
                                             F& t, I& face, I& tets) const {
  for (int lane = 0; lane < W; ++lane) {
    if (!close[lane]) continue;
    float tl = t[lane];
    bool atEntry = false;
    int32_t rec = id;
    if (!exactCrossing(rec, s, lane, interest, iso, tl, atEntry)) {
      hit.set(lane, false);
    } else if (!atEntry) {
      t.set(lane, tl);
      face.set(lane, kFaceIso);
      tets.set(lane, rec);
    }
  }
}

template <int W>
typename TetRenderer<W>::ExactSpan TetRenderer<W>::exactSpan(size_t tet, const Vec3d& o, const Vec3d& d) const {
  ExactSpan e;
  const auto& v = mesh_->tets[tet];
  Vec3d p[4];
  double val[4];
  for (int i = 0; i < 4; ++i) {
    p[i] = mesh_->points[size_t(v[size_t(i)])] - origin_;
    val[i] = double(isoField_->values[size_t(v[size_t(i)])]);
  }
  const glm::dmat3 m(p[1] - p[0], p[2] - p[0], p[3] - p[0]);
  const double det = glm::determinant(m);
  if (!(std::abs(det) > 0.0) || !std::isfinite(det)) return e;
  const glm::dmat3 inv = glm::inverse(m);
  // Barycentric coordinates along the ray: l_i(t) = base_i + t rate_i (l_0 = 1 - the rest).
  const Vec3d lo = inv * (o - p[0]), ld = inv * d;
  const double base[4] = {1.0 - lo.x - lo.y - lo.z, lo.x, lo.y, lo.z};
  const double rate[4] = {-(ld.x + ld.y + ld.z), ld.x, ld.y, ld.z};
  e.valid = true;
  e.t0 = -std::numeric_limits<double>::infinity();
  e.t1 = std::numeric_limits<double>::infinity();
  for (int i = 0; i < 4; ++i) {
    if (rate[i] == 0.0) {
      if (base[i] < 0.0) e.t0 = std::numeric_limits<double>::infinity();  // parallel, outside
      continue;
    }
    const double ti = -base[i] / rate[i];
    if (rate[i] > 0.0 && ti > e.t0) {
      e.t0 = ti;
      e.entryFace = i;
    } else if (rate[i] < 0.0 && ti < e.t1) {
      e.t1 = ti;
      e.exitFace = i;
    }
  }
  if (!(e.t0 <= e.t1) || !std::isfinite(e.t0) || !std::isfinite(e.t1)) {
    e.t0 = std::numeric_limits<double>::infinity();  // the exact ray misses the tet
    return e;
  }
  for (int i = 0; i < 4; ++i) {
    e.v0 += val[i] * (base[i] + e.t0 * rate[i]);
    e.v1 += val[i] * (base[i] + e.t1 * rate[i]);
  }
  return e;
}

template <int W>
RS_NOINLINE bool TetRenderer<W>::exactCrossing(int32_t& record, const Setup& s, int lane, Interest interest, float iso, float& t,
                                   bool& atEntry) const {
  if (mesh_->neighbors.size() != mesh_->tets.size()) return true;
  const size_t tet = acc_->ids()[size_t(record)] & ~skd::kIdImportant;
  Vec3d o, d;
  s.gen->rayExact(s.px[lane], s.py[lane], o, d);
  const ExactSpan a = exactSpan(tet, o, d);
  if (!a.valid || !(a.t0 <= a.t1)) return true;  // degenerate, or the exact ray passes by: keep
  double scale = std::abs(double(iso));
  for (int32_t v : mesh_->tets[tet]) scale = std::max(scale, std::abs(double(isoField_->values[size_t(v)])));
  const double tol = 1e-12 * scale, fiso = double(iso);
  // Whether the field meets the surface on the span; tc: where, entry: already at its start.
  const auto crosses = [&](const ExactSpan& e, double& tc, bool& entry) {
    if (!e.valid || !(e.t0 <= e.t1)) return false;
    const double in = e.v0 - fiso, out = e.v1 - fiso;
    entry = interest == Interest::kAbove ? in >= -tol : interest == Interest::kBelow ? in <= tol : std::abs(in) <= tol;
    if (entry) {
      tc = e.t0;
      return true;
    }
    const bool reaches = interest == Interest::kAbove   ? out >= -tol
                         : interest == Interest::kBelow ? out <= tol
                                                        : (std::abs(out) <= tol || (in < 0.0) != (out < 0.0));
    if (!reaches) return false;
    tc = in == out ? e.t0 : e.t0 + (e.t1 - e.t0) * std::clamp(in / (in - out), 0.0, 1.0);
    return true;
  };
  double tc = 0.0;
  bool entry = false;
  if (crosses(a, tc, entry)) {
    atEntry = entry;
    if (!entry) t = float(tc);
    return true;
  }
  // Not in this tet for the exact ray: in the neighbour across the face the float crossing
  // was nearer to (the float ray saw a crossing that lies just across a shared face).
  const bool nearExit = std::abs(double(t) - a.t1) < std::abs(double(t) - a.t0);
  const int face = nearExit ? a.exitFace : a.entryFace;
  if (face < 0) return false;
  const int32_t next = mesh_->neighbors[tet][size_t(face)];
  if (next < 0) return false;  // the mesh's boundary
  if (!crosses(exactSpan(size_t(next), o, d), tc, entry)) return false;
  // The neighbour's record: the one of the record's neighbours that is that tet.
  const TetRecord& r = acc_->records()[size_t(record)];
  int32_t found = -1;
  for (int i = 0; i < 4; ++i) {
    if (r.neighbor[i] < 0) continue;
    const int32_t k = r.neighbor[i] & kNeighborIdMask;
    if ((acc_->ids()[size_t(k)] & ~skd::kIdImportant) == uint32_t(next)) found = k;
  }
  if (found < 0) return true;  // no record of it (cannot happen for a matched face): keep
  record = found;
  t = float(tc);
  return true;
}

template <int W>
bool TetRenderer<W>::exitsAtBoundary(int32_t record, const Setup& s, int lane) const {
  if (!s.gen || mesh_->neighbors.size() != mesh_->tets.size()) return false;
  const size_t tet = acc_->ids()[size_t(record)] & ~skd::kIdImportant;
  Vec3d o, d;
  s.gen->rayExact(s.px[lane], s.py[lane], o, d);
  const ExactSpan e = exactSpan(tet, o, d);
  if (!e.valid || !(e.t0 <= e.t1) || e.exitFace < 0) return false;
  return mesh_->neighbors[tet][size_t(e.exitFace)] < 0;
}

template <int W>
inline bool TetRenderer<W>::occluded(const Vec3f& start, const Vec3f& dir) const {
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
  cullToMesh(s);
  M lane0(false);
  lane0.set(0, true);
  s.active = lane0 & (s.cull0 <= s.cull1);
  if (simd::none(s.active)) return false;
  Hit h{F(kInfF), I(-1), I(kFaceCut)};
  firstHit(s, s.cut0, s.cut1, s.active, interest_, h, true);
  return h.t[0] < kInfF;
}

}  // namespace rs::tet
