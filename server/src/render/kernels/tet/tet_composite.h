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
inline void compositeRound(const TransferTable& table, TetComposite<W>& c, const TetSegments<W>& seg,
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
    const __m256 oneStep = _mm256_cmp_ps(adx, _mm256_set1_ps(1.0f / 64.0f), _CMP_LE_OQ);
    const int single = _mm256_movemask_ps(_mm256_and_ps(oneStep, _mm256_cmp_ps(tr, zero, _CMP_GT_OQ)));
    const uint32_t vec = seg.bits & uint32_t(single);
    scalar &= ~uint32_t(single);
    if (vec != 0) {
      const __m256 x = _mm256_fmadd_ps(dx, half, xin);
      const volume_simd::TfEntries8 e = volume_simd::transferEntries8(table.data(), x);
      const __m256 len = _mm256_mul_ps(_mm256_sub_ps(t1, t0), _mm256_load_ps(dlen));
      const __m256 alpha = volume_simd::slabOpacity8(_mm256_mul_ps(e.sigma, len));
      const __m256 on = _mm256_and_ps(_mm256_castsi256_ps(laneMask8(vec)), _mm256_cmp_ps(alpha, zero, _CMP_GT_OQ));
      if (_mm256_movemask_ps(on) != 0) {
        const __m256 first = _mm256_load_ps(c.first);
        const __m256 unset = _mm256_and_ps(on, _mm256_cmp_ps(first, _mm256_set1_ps(kInfF), _CMP_EQ_OQ));
        _mm256_store_ps(c.first, _mm256_blendv_ps(first, t0, unset));
        const __m256 w = _mm256_and_ps(_mm256_mul_ps(tr, alpha), on);
        _mm256_store_ps(c.r, _mm256_fmadd_ps(w, e.r, _mm256_load_ps(c.r)));
        _mm256_store_ps(c.g, _mm256_fmadd_ps(w, e.g, _mm256_load_ps(c.g)));
        _mm256_store_ps(c.b, _mm256_fmadd_ps(w, e.b, _mm256_load_ps(c.b)));
        tr = _mm256_blendv_ps(tr, _mm256_mul_ps(tr, _mm256_sub_ps(one, alpha)), on);
        _mm256_store_ps(c.tr, tr);
      }
    }
  }
  for (; scalar != 0; scalar &= scalar - 1) {
    const int lane = __builtin_ctz(scalar);
    compositeLane(table, c, lane, seg.t0[lane], seg.t1[lane], seg.vin[lane], seg.vout[lane], dlen[lane], lo, inv);
  }
}

}  // namespace rs
