// Eight samples of one ray at once for grid volume rendering on uniform grids (AVX2, the
// build's baseline): sample positions, cells and cell-local coordinates, the eight corner
// gathers, trilinear values, the transfer table and the slab opacity are computed for
// eight consecutive samples together; compositing stays front to back, lane by lane, so
// early termination stops at the same sample as the scalar loop; x-ray and average sum
// eight lanes at a time. Same formulas as the scalar path (RaySampler, GridView::corners,
// trilinear, TransferTable::at, slabOpacity); results differ from it by float rounding only.
#pragma once

#include <immintrin.h>

#include <cstdint>
#include <limits>
#include <type_traits>

#include "render/shading/transfer_function.h"

namespace rs::volume_simd {

// Values at element indices i and i + 1 (both inside the field) as floats, from one gather
// for the narrow types: the 32-bit word that ends at element i + 1 (or starts at element 0)
// holds both, and no read leaves the field's storage. Float fields take two gathers.
template <typename T>
inline void gatherPair(const T* data, __m256i i, __m256& at, __m256& next) {
  if constexpr (std::is_same_v<T, float>) {
    at = _mm256_i32gather_ps(data, i, 4);
    next = _mm256_i32gather_ps(data, _mm256_add_epi32(i, _mm256_set1_epi32(1)), 4);
  } else {
    constexpr int kPer = 4 / int(sizeof(T));
    constexpr int kBits = 8 * int(sizeof(T));
    const __m256i start =
        _mm256_max_epi32(_mm256_sub_epi32(i, _mm256_set1_epi32(kPer - 2)), _mm256_setzero_si256());
    const __m256i word = _mm256_i32gather_epi32(reinterpret_cast<const int*>(data), start, int(sizeof(T)));
    const __m256i shift = _mm256_slli_epi32(_mm256_sub_epi32(i, start), sizeof(T) == 1 ? 3 : 4);
    __m256i a = _mm256_srlv_epi32(word, shift);
    __m256i b = _mm256_srlv_epi32(word, _mm256_add_epi32(shift, _mm256_set1_epi32(kBits)));
    if constexpr (std::is_same_v<T, uint8_t>) {
      a = _mm256_and_si256(a, _mm256_set1_epi32(0xff));
      b = _mm256_and_si256(b, _mm256_set1_epi32(0xff));
    } else if constexpr (std::is_same_v<T, uint16_t>) {
      a = _mm256_and_si256(a, _mm256_set1_epi32(0xffff));
      b = _mm256_and_si256(b, _mm256_set1_epi32(0xffff));
    } else {
      static_assert(std::is_same_v<T, int16_t>);
      a = _mm256_srai_epi32(_mm256_slli_epi32(a, 16), 16);
      b = _mm256_srai_epi32(_mm256_slli_epi32(b, 16), 16);
    }
    at = _mm256_cvtepi32_ps(a);
    next = _mm256_cvtepi32_ps(b);
  }
}

// fastExp (math/fast_exp.h) for eight lanes, x <= 0 (extinction times step, negated).
inline __m256 expNonPositive(__m256 x) {
  x = _mm256_max_ps(x, _mm256_set1_ps(-87.0f));
  const __m256 n = _mm256_round_ps(_mm256_mul_ps(x, _mm256_set1_ps(1.44269504088896341f)),
                                   _MM_FROUND_TO_NEAREST_INT | _MM_FROUND_NO_EXC);
  const __m256 r = _mm256_sub_ps(_mm256_sub_ps(x, _mm256_mul_ps(n, _mm256_set1_ps(0.693145751953125f))),
                                 _mm256_mul_ps(n, _mm256_set1_ps(1.428606765330187e-6f)));
  __m256 p = _mm256_set1_ps(1.0f / 5040.0f);
  for (const float c : {1.0f / 720.0f, 1.0f / 120.0f, 1.0f / 24.0f, 1.0f / 6.0f, 0.5f, 1.0f, 1.0f})
    p = _mm256_fmadd_ps(p, r, _mm256_set1_ps(c));
  const __m256i bits = _mm256_slli_epi32(_mm256_add_epi32(_mm256_cvtps_epi32(n), _mm256_set1_epi32(127)), 23);
  return _mm256_mul_ps(p, _mm256_castsi256_ps(bits));
}

// slabOpacity for eight lanes (x >= 0).
inline __m256 slabOpacity8(__m256 x) {
  const __m256 one = _mm256_set1_ps(1.0f);
  __m256 s = _mm256_set1_ps(1.0f / 120.0f);
  s = _mm256_sub_ps(_mm256_set1_ps(1.0f / 24.0f), _mm256_mul_ps(x, s));
  s = _mm256_sub_ps(_mm256_set1_ps(1.0f / 6.0f), _mm256_mul_ps(x, s));
  s = _mm256_sub_ps(_mm256_set1_ps(0.5f), _mm256_mul_ps(x, s));
  s = _mm256_mul_ps(x, _mm256_sub_ps(one, _mm256_mul_ps(x, s)));
  const __m256 e = _mm256_sub_ps(one, expNonPositive(_mm256_sub_ps(_mm256_setzero_ps(), x)));
  return _mm256_blendv_ps(e, s, _mm256_cmp_ps(x, _mm256_set1_ps(0.125f), _CMP_LT_OQ));
}

// TransferTable::at for eight lanes: x clamped to [0, 1] (NaN to 0: max returns its second
// operand), linear between entries. An entry and the next are 8 consecutive floats (r, g,
// b, sigma twice): one load per lane, the lerp per lane, then a transpose to r, g, b, sigma
// of the eight lanes (cheaper than eight gathers; the same formula, so the same values).
struct TfEntries8 {
  __m256 r, g, b, sigma;
};
inline TfEntries8 transferEntries8(const float* table, __m256 x) {
  const __m256 tu = _mm256_mul_ps(_mm256_min_ps(_mm256_max_ps(x, _mm256_setzero_ps()), _mm256_set1_ps(1.0f)),
                                  _mm256_set1_ps(float(TransferTable::kSize - 1)));
  const __m256i ti = _mm256_min_epi32(_mm256_cvttps_epi32(tu), _mm256_set1_epi32(TransferTable::kSize - 2));
  const __m256 tf = _mm256_sub_ps(tu, _mm256_cvtepi32_ps(ti));
  alignas(32) int32_t tis[8];
  alignas(32) float tfs[8];
  _mm256_store_si256(reinterpret_cast<__m256i*>(tis), ti);
  _mm256_store_ps(tfs, tf);
  __m128 e[8];
  for (int k = 0; k < 8; ++k) {
    const __m256 pair = _mm256_loadu_ps(table + 4 * tis[k]);
    const __m128 a = _mm256_castps256_ps128(pair), b = _mm256_extractf128_ps(pair, 1);
    e[k] = _mm_fmadd_ps(_mm_sub_ps(b, a), _mm_set1_ps(tfs[k]), a);
  }
  _MM_TRANSPOSE4_PS(e[0], e[1], e[2], e[3]);
  _MM_TRANSPOSE4_PS(e[4], e[5], e[6], e[7]);
  return {_mm256_set_m128(e[4], e[0]), _mm256_set_m128(e[5], e[1]), _mm256_set_m128(e[6], e[2]),
          _mm256_set_m128(e[7], e[3])};
}

// What one ray has gathered so far.
struct RayColor {
  float tr = 1.0f, r = 0.0f, g = 0.0f, b = 0.0f, first = std::numeric_limits<float>::infinity();
  float sum = 0.0f;  // x-ray and average: the sum of windowed values times the step
  // Pre-integration: the last sample's windowed value and position.
  float prevX = 0.0f, prevT = -std::numeric_limits<float>::infinity();
};

// The fixed part of a ray's sampling on a uniform grid.
template <typename T>
struct UniformVolumeSampler {
  const T* data;
  int32_t nx, nxy;           // points per row, per slice
  float pl0[3], inv[3];      // first plane and 1 / spacing per axis (local frame)
  const float* table;        // TransferTable entries: r, g, b, sigma per entry
  const float* pre = nullptr;  // PreintegratedTable entries (r, g, b, a), or null: sampled
  float lo, invSpan, step;   // window and world step
  bool stopEarly;

  // Eight consecutive samples t0 + (m + 1/2 + k) h, k = 0..7, of the cells of box
  // (inclusive cell range lo..hi per axis): t, the windowed values x, and the lanes that
  // are before f and in a cell with finite corners (valid); activeBits: lanes before f.
  struct Samples {
    __m256 t, x, valid;
    int activeBits;
  };
  inline __attribute__((always_inline)) Samples samples(const int32_t boxLo[3], const int32_t boxHi[3], const float o[3], const float d[3],
                                                         float t0, float h, float f, float m) const {
    const __m256 iota = _mm256_setr_ps(0.5f, 1.5f, 2.5f, 3.5f, 4.5f, 5.5f, 6.5f, 7.5f);
    const __m256 zero = _mm256_setzero_ps(), one = _mm256_set1_ps(1.0f);
    Samples out;
    const __m256 t = _mm256_fmadd_ps(_mm256_add_ps(_mm256_set1_ps(m), iota), _mm256_set1_ps(h), _mm256_set1_ps(t0));
    const __m256 active = _mm256_cmp_ps(t, _mm256_set1_ps(f), _CMP_LT_OQ);
    out.t = t;
    out.activeBits = _mm256_movemask_ps(active);
    if (out.activeBits == 0) return out;
    __m256 u[3];
    __m256i idx[3];
    for (int a = 0; a < 3; ++a) {
      const __m256 p = _mm256_fmadd_ps(t, _mm256_set1_ps(d[a]), _mm256_set1_ps(o[a]));
      const __m256 g = _mm256_mul_ps(_mm256_sub_ps(p, _mm256_set1_ps(pl0[a])), _mm256_set1_ps(inv[a]));
      __m256i i = _mm256_cvttps_epi32(g);
      i = _mm256_min_epi32(_mm256_max_epi32(i, _mm256_set1_epi32(boxLo[a])), _mm256_set1_epi32(boxHi[a]));
      idx[a] = i;
      u[a] = _mm256_min_ps(_mm256_max_ps(_mm256_sub_ps(g, _mm256_cvtepi32_ps(i)), zero), one);
    }
    const __m256i base = _mm256_add_epi32(
        _mm256_add_epi32(_mm256_mullo_epi32(idx[2], _mm256_set1_epi32(nxy)), _mm256_mullo_epi32(idx[1], _mm256_set1_epi32(nx))),
        idx[0]);
    const __m256i sy = _mm256_set1_epi32(nx), sz = _mm256_set1_epi32(nxy);
    const __m256i b1 = _mm256_add_epi32(base, sy), b2 = _mm256_add_epi32(base, sz), b3 = _mm256_add_epi32(b2, sy);
    __m256 c0, c1, c2, c3, c4, c5, c6, c7;
    gatherPair(data, base, c0, c1);
    gatherPair(data, b1, c2, c3);
    gatherPair(data, b2, c4, c5);
    gatherPair(data, b3, c6, c7);
    __m256 valid = active;
    if constexpr (std::is_same_v<T, float>) {  // a non-finite corner: the cell is empty
      const __m256 inf = _mm256_set1_ps(std::numeric_limits<float>::infinity());
      for (const __m256 cv : {c0, c1, c2, c3, c4, c5, c6, c7})
        valid = _mm256_and_ps(valid, _mm256_cmp_ps(_mm256_andnot_ps(_mm256_set1_ps(-0.0f), cv), inf, _CMP_LT_OQ));
    }
    const auto lerp = [](__m256 a, __m256 b, __m256 w) { return _mm256_fmadd_ps(_mm256_sub_ps(b, a), w, a); };
    const __m256 x00 = lerp(c0, c1, u[0]), x10 = lerp(c2, c3, u[0]);
    const __m256 x01 = lerp(c4, c5, u[0]), x11 = lerp(c6, c7, u[0]);
    const __m256 v = lerp(lerp(x00, x10, u[1]), lerp(x01, x11, u[1]), u[2]);
    out.x = _mm256_mul_ps(_mm256_sub_ps(v, _mm256_set1_ps(lo)), _mm256_set1_ps(invSpan));
    out.valid = valid;
    return out;
  }

  // Samples t0 + (m + 1/2) h in [n, f) of the cells of box (inclusive cell range
  // lo..hi per axis), composited front to back; returns true when the ray is opaque
  // enough to stop.
  bool span(const int32_t boxLo[3], const int32_t boxHi[3], const float o[3], const float d[3], float t0, float h,
            float n, float f, RayColor& c) const {
    const __m256 zero = _mm256_setzero_ps(), one = _mm256_set1_ps(1.0f);
    for (float m = std::ceil((n - t0) / h - 0.5f);; m += 8.0f) {
      const Samples smp = samples(boxLo, boxHi, o, d, t0, h, f, m);
      const int activeBits = smp.activeBits;
      if (activeBits == 0) return false;
      const __m256 t = smp.t, x = smp.x, valid = smp.valid;
      __m256 alpha, rr, gg, bb;
      if (pre) {
        // Segments between consecutive samples: lane k pairs with lane k - 1, lane 0 with the
        // ray's previous sample when it was the one just before (else a constant segment).
        const int lastLane = 31 - __builtin_clz(unsigned(activeBits));
        alignas(32) float xs[8], ts[8];
        _mm256_store_ps(xs, x);
        _mm256_store_ps(ts, t);
        const float first0 = ts[0] - c.prevT < 1.5f * h ? c.prevX : xs[0];
        c.prevX = xs[lastLane];
        c.prevT = ts[lastLane];
        const __m256 prev = _mm256_blend_ps(_mm256_permutevar8x32_ps(x, _mm256_setr_epi32(0, 0, 1, 2, 3, 4, 5, 6)),
                                            _mm256_set1_ps(first0), 1);
        const __m256 n1 = _mm256_set1_ps(float(PreintegratedTable::kN - 1));
        const auto entry = [&](__m256 v) {  // PreintegratedTable::index
          return _mm256_cvttps_epi32(_mm256_add_ps(_mm256_mul_ps(_mm256_min_ps(_mm256_max_ps(v, zero), one), n1),
                                                   _mm256_set1_ps(0.5f)));
        };
        const __m256i e = _mm256_slli_epi32(
            _mm256_add_epi32(_mm256_mullo_epi32(entry(prev), _mm256_set1_epi32(PreintegratedTable::kN)), entry(x)), 2);
        alpha = _mm256_i32gather_ps(pre, _mm256_add_epi32(e, _mm256_set1_epi32(3)), 4);
        alpha = _mm256_and_ps(alpha, _mm256_and_ps(valid, _mm256_cmp_ps(alpha, zero, _CMP_GT_OQ)));
        if (_mm256_movemask_ps(_mm256_cmp_ps(alpha, zero, _CMP_GT_OQ)) == 0) continue;
        rr = _mm256_i32gather_ps(pre, e, 4);
        gg = _mm256_i32gather_ps(pre, _mm256_add_epi32(e, _mm256_set1_epi32(1)), 4);
        bb = _mm256_i32gather_ps(pre, _mm256_add_epi32(e, _mm256_set1_epi32(2)), 4);
      } else {
        const TfEntries8 e = transferEntries8(table, x);
        alpha = slabOpacity8(_mm256_mul_ps(e.sigma, _mm256_set1_ps(step)));
        alpha = _mm256_and_ps(alpha, _mm256_and_ps(valid, _mm256_cmp_ps(alpha, zero, _CMP_GT_OQ)));
        if (_mm256_movemask_ps(_mm256_cmp_ps(alpha, zero, _CMP_GT_OQ)) == 0) continue;
        rr = e.r;
        gg = e.g;
        bb = e.b;
      }
      int lanes = _mm256_movemask_ps(_mm256_cmp_ps(alpha, zero, _CMP_GT_OQ));
      alignas(32) float al[8], ra[8], ga[8], ba[8], ta[8];
      _mm256_store_ps(al, alpha);
      _mm256_store_ps(ra, rr);
      _mm256_store_ps(ga, gg);
      _mm256_store_ps(ba, bb);
      _mm256_store_ps(ta, t);
      while (lanes) {
        const int k = __builtin_ctz(unsigned(lanes));
        lanes &= lanes - 1;
        if (c.first == std::numeric_limits<float>::infinity()) c.first = ta[k];
        const float w = pre ? c.tr : c.tr * al[k];  // pre-integrated colours are premultiplied
        c.r += w * ra[k];
        c.g += w * ga[k];
        c.b += w * ba[k];
        c.tr *= 1.0f - al[k];
        if (stopEarly && c.tr < 0.005f) return true;
      }
    }
  }

  // X-ray and average: the windowed values clamped to [0, 1] times the step, summed over
  // the samples in [n, f) (eight at a time: another summation order than the scalar loop's,
  // float rounding apart); first: the first sample with a positive value.
  void spanSum(const int32_t boxLo[3], const int32_t boxHi[3], const float o[3], const float d[3], float t0,
               float h, float n, float f, RayColor& c) const {
    const __m256 zero = _mm256_setzero_ps(), one = _mm256_set1_ps(1.0f);
    __m256 acc = zero;
    for (float m = std::ceil((n - t0) / h - 0.5f);; m += 8.0f) {
      const Samples smp = samples(boxLo, boxHi, o, d, t0, h, f, m);
      if (smp.activeBits == 0) break;
      const __m256 w = _mm256_and_ps(_mm256_min_ps(_mm256_max_ps(smp.x, zero), one), smp.valid);
      acc = _mm256_add_ps(acc, w);
      if (c.first == std::numeric_limits<float>::infinity()) {
        const int positive = _mm256_movemask_ps(_mm256_cmp_ps(w, zero, _CMP_GT_OQ));
        if (positive) {
          alignas(32) float ts[8];
          _mm256_store_ps(ts, smp.t);
          c.first = ts[__builtin_ctz(unsigned(positive))];
        }
      }
    }
    alignas(32) float lanes[8];
    _mm256_store_ps(lanes, acc);
    float total = 0.0f;
    for (float v : lanes) total += v;
    c.sum += total * step;
  }
};

}  // namespace rs::volume_simd
