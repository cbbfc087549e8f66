// TetRenderer (tet_renderer.h): volume, MIP and x-ray, the incremental traversal from tet to tet
// (thesis 4.5.4, 4.6.4.3), with re-entry passes for non-convex meshes (4.7.3).
#pragma once

#include "render/kernels/tet/tet_renderer.h"

namespace rs::tet {

template <int W>
inline void TetRenderer<W>::march(const RayGen& gen, Setup& s, TileFragments& out) const {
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
  int32_t exitTet[W] = {};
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
      if (reentry && !flatExit[lane] && (h.t[lane] - exitT[lane]) * dlen[lane] < 2.0f * crack) {
        if (exitsAtBoundary(exitTet[lane], s, lane))
          ++lanes[lane].concaveExits;
        else
          lanes[lane].lost = true;
      }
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
                         desc_.volume.earlyTermination && desc_.mode == RenderMode::kVolume, lo, inv, crack};
    const auto finish = [&](int lane, int status) {
      if (status != kLeft) return;
      exited.set(lane, true);
      exitT[lane] = walkers[lane].exitT;
      exitTet[lane] = walkers[lane].cur;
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
    out.concaveExits += st.concaveExits;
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

template <int W>
template <bool kDefer>
RS_INLINE int TetRenderer<W>::step(Walker& w, const WalkContext& cx, TetSegments<W>* seg) const {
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

template <int W>
inline void TetRenderer<W>::accumulate(Lane& st, float t0, float t1, float vin, float vout, float dlen, float lo,
    float inv) const {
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

}  // namespace rs::tet
