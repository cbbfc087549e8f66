// Volume rendering of tet meshes, the compositing half of the walk (tet_kernels.cpp,
// march): the rays of a packet walk side by side, one tet each per round; each round's
// segments (one per ray: [t0, t1], the field linear from vin to vout) are composited front to
// back together, eight rays in one AVX2 vector. Interleaved with the walk one ray at a time,
// each ray's chain of table lookup, slab opacity and transmittance was on the critical path
// of every step (volume took 2.2x MIP's time on the same walk; tests/bench/RESULTS.md).
#pragma once

#include <immintrin.h>

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "math/types.h"
#include "render/kernels/grid/grid_volume_simd.h"
#include "render/shading/transfer_function.h"

namespace rs {

// Per lane of a packet: transmittance, premultiplied colour, depth of the first contribution.
template <int W>
struct TetComposite {
  alignas(32) float tr[W], r[W], g[W], b[W], first[W];
  void clear() {
    for (int lane = 0; lane < W; ++lane) {
      tr[lane] = 1.0f;
      r[lane] = g[lane] = b[lane] = 0.0f;
      first[lane] = kInfF;
    }
  }
};

// Each lane's segment of the round; bits: the lanes that have one.
template <int W>
struct TetSegments {
  alignas(32) float t0[W], t1[W], vin[W], vout[W];
  uint32_t bits = 0;
};

// All ones in the lanes of bits.
inline __m256i laneMask8(uint32_t bits) {
  const __m256i b = _mm256_set1_epi32(int(bits));
  const __m256i m = _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128);
  return _mm256_cmpeq_epi32(_mm256_and_si256(b, m), m);
}

// Volume, emission-absorption: lane's segment [t0, t1] composited front to back, in
// sub-steps where the windowed value changes by more than 1/64 (most tets: one).
template <int W>
inline void compositeLane(const TransferTable& table, TetComposite<W>& c, int lane, float t0, float t1, float vin,
                          float vout, float dlen, float lo, float inv) {
  if (!(c.tr[lane] > 0.0f)) return;
  const float xin = (vin - lo) * inv, xout = (vout - lo) * inv;
  const float dx = std::abs(xout - xin);
  const int n = dx <= 1.0f / 64.0f ? 1 : std::clamp(int(std::ceil(dx * 64.0f)), 1, 16);
  const float rn = n == 1 ? 1.0f : 1.0f / float(n);
  const float len = (t1 - t0) * dlen * rn, dt = (t1 - t0) * rn;
  for (int k = 0; k < n && c.tr[lane] > 0.0f; ++k) {
    const float x = xin + (xout - xin) * ((float(k) + 0.5f) * rn);
    const TransferTable::Entry e = table.at(x);
    const float alpha = slabOpacity(e.sigma * len);
    if (alpha <= 0.0f) continue;
    if (c.first[lane] == kInfF) c.first[lane] = t0 + dt * float(k);
    const float w = c.tr[lane] * alpha;
    c.r[lane] += w * e.r;
    c.g[lane] += w * e.g;
    c.b[lane] += w * e.b;
    c.tr[lane] *= 1.0f - alpha;
  }
}

// The round's segments composited: eight lanes in AVX2 vectors (the segments of one sub-
// step, the same formulas as compositeLane: TransferTable::at, slabOpacity), the rest
// (segments of several sub-steps, packets of 1 or 4 rays) lane by lane.
template <int W>
inline void compositeRound(const TransferTable& table_, TetComposite<W>& c, const TetSegments<W>& seg,
                           const float* dlen, float lo, float inv) {
  uint32_t scalar = seg.bits;
  if constexpr (W == 8) {
    const __m256 zero = _mm256_setzero_ps(), one = _mm256_set1_ps(1.0f), half = _mm256_set1_ps(0.5f);
    const __m256 t0 = _mm256_load_ps(seg.t0), t1 = _mm256_load_ps(seg.t1);
    const __m256 xin = _mm256_mul_ps(_mm256_sub_ps(_mm256_load_ps(seg.vin), _mm256_set1_ps(lo)), _mm256_set1_ps(inv));
    const __m256 xout = _mm256_mul_ps(_mm256_sub_ps(_mm256_load_ps(seg.vout), _mm256_set1_ps(lo)), _mm256_set1_ps(inv));
    const __m256 dx = _mm256_sub_ps(xout, xin);
    const __m256 adx = _mm256_andnot_ps(_mm256_set1_ps(-0.0f), dx);
    __m256 tr = _mm256_load_ps(c.tr);
    const int single = _mm256_movemask_ps(
        _mm256_and_ps(_mm256_cmp_ps(adx, _mm256_set1_ps(1.0f / 64.0f), _CMP_LE_OQ), _mm256_cmp_ps(tr, zero, _CMP_GT_OQ)));
    const uint32_t vec = seg.bits & uint32_t(single);
    scalar &= ~uint32_t(single);
    if (vec != 0) {
      const __m256 x = _mm256_fmadd_ps(dx, half, xin);
      // TransferTable::at: clamp (NaN to 0: max returns its second operand), an entry and
      // the next as one 32-byte load per lane, the lerp, then a transpose.
      const __m256 tu = _mm256_mul_ps(_mm256_min_ps(_mm256_max_ps(x, zero), one), _mm256_set1_ps(float(TransferTable::kSize - 1)));
      const __m256i ti = _mm256_min_epi32(_mm256_cvttps_epi32(tu), _mm256_set1_epi32(TransferTable::kSize - 2));
      const __m256 tf = _mm256_sub_ps(tu, _mm256_cvtepi32_ps(ti));
      alignas(32) int32_t tis[8];
      alignas(32) float tfs[8];
      _mm256_store_si256(reinterpret_cast<__m256i*>(tis), ti);
      _mm256_store_ps(tfs, tf);
      const float* entries = table_.data();
      __m128 e[8];
      for (int k = 0; k < 8; ++k) {
        const __m256 pair = _mm256_loadu_ps(entries + 4 * tis[k]);
        const __m128 a = _mm256_castps256_ps128(pair), b = _mm256_extractf128_ps(pair, 1);
        e[k] = _mm_fmadd_ps(_mm_sub_ps(b, a), _mm_set1_ps(tfs[k]), a);
      }
      _MM_TRANSPOSE4_PS(e[0], e[1], e[2], e[3]);
      _MM_TRANSPOSE4_PS(e[4], e[5], e[6], e[7]);
      const __m256 sigma = _mm256_set_m128(e[7], e[3]);
      const __m256 len = _mm256_mul_ps(_mm256_sub_ps(t1, t0), _mm256_load_ps(dlen));
      const __m256 alpha = volume_simd::slabOpacity8(_mm256_mul_ps(sigma, len));
      const __m256 on = _mm256_and_ps(_mm256_castsi256_ps(laneMask8(vec)), _mm256_cmp_ps(alpha, zero, _CMP_GT_OQ));
      if (_mm256_movemask_ps(on) != 0) {
        const __m256 first = _mm256_load_ps(c.first);
        const __m256 unset = _mm256_and_ps(on, _mm256_cmp_ps(first, _mm256_set1_ps(kInfF), _CMP_EQ_OQ));
        _mm256_store_ps(c.first, _mm256_blendv_ps(first, t0, unset));
        const __m256 w = _mm256_and_ps(_mm256_mul_ps(tr, alpha), on);
        _mm256_store_ps(c.r, _mm256_fmadd_ps(w, _mm256_set_m128(e[4], e[0]), _mm256_load_ps(c.r)));
        _mm256_store_ps(c.g, _mm256_fmadd_ps(w, _mm256_set_m128(e[5], e[1]), _mm256_load_ps(c.g)));
        _mm256_store_ps(c.b, _mm256_fmadd_ps(w, _mm256_set_m128(e[6], e[2]), _mm256_load_ps(c.b)));
        tr = _mm256_blendv_ps(tr, _mm256_mul_ps(tr, _mm256_sub_ps(one, alpha)), on);
        _mm256_store_ps(c.tr, tr);
      }
    }
  }
  for (; scalar != 0; scalar &= scalar - 1) {
    const int lane = __builtin_ctz(scalar);
    compositeLane(table_, c, lane, seg.t0[lane], seg.t1[lane], seg.vin[lane], seg.vout[lane], dlen[lane], lo, inv);
  }
}

}  // namespace rs
