// SIMD packet types templated on the width W (lanes): Float<W>, Int<W>, Mask<W>.
//
// Written once on GCC/Clang vector extensions, so the compiler maps them to the build's
// ISA (AVX2 at the x86-64-v3 baseline: W = 8 fills a register). W = 1 is the scalar
// oracle used in tests. Masks are all-ones / all-zeros lanes, as compare results are.
// Storage has at least 2 lanes (a 1-lane vector_size type degenerates to a scalar); the
// extra lane of W = 1 is carried along and never read.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>

#include <immintrin.h>

// Forces inlining of small functions on hot paths (traversal steps, packet ops).
#define RS_INLINE inline __attribute__((always_inline))
// Rare paths kept out of a hot loop (its registers and code size).
#define RS_NOINLINE __attribute__((noinline))

namespace rs::simd {

template <int W>
struct Mask;

template <int W>
inline constexpr int kStorageLanes = W < 2 ? 2 : W;

// GCC ignores a dependent vector_size inside a template, so the vector types come from
// explicit specializations per lane count.
template <typename T, int Lanes>
struct VectorOf;
#define RS_VECTOR_OF(T, N) \
  template <>              \
  struct VectorOf<T, N> {  \
    typedef T type __attribute__((vector_size(sizeof(T) * N))); \
  };
RS_VECTOR_OF(float, 2)
RS_VECTOR_OF(float, 4)
RS_VECTOR_OF(float, 8)
RS_VECTOR_OF(float, 16)
RS_VECTOR_OF(int32_t, 2)
RS_VECTOR_OF(int32_t, 4)
RS_VECTOR_OF(int32_t, 8)
RS_VECTOR_OF(int32_t, 16)
#undef RS_VECTOR_OF

template <int W>
struct Float {
  using V = typename VectorOf<float, kStorageLanes<W>>::type;
  V v;

  Float() = default;
  Float(float s) : v(V{} + s) {}  // broadcast
  explicit Float(V x) : v(x) {}
  static Float load(const float* p) {
    Float r;
    r.v = V{};
    std::memcpy(&r.v, p, 4 * W);
    return r;
  }
  void store(float* p) const { std::memcpy(p, &v, 4 * W); }
  float operator[](int i) const { return v[i]; }
  void set(int i, float s) { v[i] = s; }
  static Float iota() {  // 0, 1, 2, ...
    Float r;
    for (int i = 0; i < W; ++i) r.v[i] = float(i);
    return r;
  }

  friend Float operator+(Float a, Float b) { return Float(a.v + b.v); }
  friend Float operator-(Float a, Float b) { return Float(a.v - b.v); }
  friend Float operator*(Float a, Float b) { return Float(a.v * b.v); }
  friend Float operator/(Float a, Float b) { return Float(a.v / b.v); }
  friend Float operator-(Float a) { return Float(-a.v); }
  Float& operator+=(Float b) { v += b.v; return *this; }
  Float& operator-=(Float b) { v -= b.v; return *this; }
  Float& operator*=(Float b) { v *= b.v; return *this; }

  friend Mask<W> operator<(Float a, Float b) { return Mask<W>(a.v < b.v); }
  friend Mask<W> operator<=(Float a, Float b) { return Mask<W>(a.v <= b.v); }
  friend Mask<W> operator>(Float a, Float b) { return Mask<W>(a.v > b.v); }
  friend Mask<W> operator>=(Float a, Float b) { return Mask<W>(a.v >= b.v); }
  friend Mask<W> operator==(Float a, Float b) { return Mask<W>(a.v == b.v); }
  friend Mask<W> operator!=(Float a, Float b) { return Mask<W>(a.v != b.v); }
};

template <int W>
struct Int {
  using V = typename VectorOf<int32_t, kStorageLanes<W>>::type;
  V v;

  Int() = default;
  Int(int32_t s) : v(V{} + s) {}
  explicit Int(V x) : v(x) {}
  static Int load(const int32_t* p) {
    Int r;
    r.v = V{};
    std::memcpy(&r.v, p, 4 * W);
    return r;
  }
  void store(int32_t* p) const { std::memcpy(p, &v, 4 * W); }
  int32_t operator[](int i) const { return v[i]; }
  void set(int i, int32_t s) { v[i] = s; }

  friend Int operator+(Int a, Int b) { return Int(a.v + b.v); }
  friend Int operator-(Int a, Int b) { return Int(a.v - b.v); }
  friend Int operator*(Int a, Int b) { return Int(a.v * b.v); }
  friend Int operator&(Int a, Int b) { return Int(a.v & b.v); }
  friend Int operator|(Int a, Int b) { return Int(a.v | b.v); }
  friend Mask<W> operator<(Int a, Int b) { return Mask<W>(a.v < b.v); }
  friend Mask<W> operator>(Int a, Int b) { return Mask<W>(a.v > b.v); }
  friend Mask<W> operator==(Int a, Int b) { return Mask<W>(a.v == b.v); }
  friend Mask<W> operator!=(Int a, Int b) { return Mask<W>(a.v != b.v); }
};

template <int W>
struct Mask {
  using V = typename VectorOf<int32_t, kStorageLanes<W>>::type;
  V v;  // each lane 0 or -1

  Mask() = default;
  Mask(bool b) : v(V{} + (b ? -1 : 0)) {}
  explicit Mask(V x) : v(x) {}
  bool operator[](int i) const { return v[i] != 0; }
  void set(int i, bool b) { v[i] = b ? -1 : 0; }

  friend Mask operator&(Mask a, Mask b) { return Mask(a.v & b.v); }
  friend Mask operator|(Mask a, Mask b) { return Mask(a.v | b.v); }
  friend Mask operator^(Mask a, Mask b) { return Mask(a.v ^ b.v); }
  friend Mask operator!(Mask a) { return Mask(~a.v); }
  Mask& operator&=(Mask b) { v &= b.v; return *this; }
  Mask& operator|=(Mask b) { v |= b.v; return *this; }
  // Lanes set, as bits (lane i -> bit i): one movemask where the ISA has it.
  RS_INLINE uint32_t bits() const {
#if defined(__AVX__)
    if constexpr (W == 8) return uint32_t(_mm256_movemask_ps((__m256)v));
#endif
#if defined(__SSE__)
    if constexpr (W == 4) return uint32_t(_mm_movemask_ps((__m128)v));
#endif
    uint32_t r = 0;
    for (int i = 0; i < W; ++i) r |= uint32_t(v[i] != 0) << i;
    return r;
  }
};

template <int W>
inline bool any(Mask<W> m) { return m.bits() != 0; }
template <int W>
inline bool all(Mask<W> m) { return m.bits() == (W == 32 ? ~0u : (1u << W) - 1u); }
template <int W>
inline bool none(Mask<W> m) { return m.bits() == 0; }

// m ? a : b, lane by lane (bitwise, so it needs no vector ternary support).
template <int W>
inline Float<W> select(Mask<W> m, Float<W> a, Float<W> b) {
  using IV = typename Mask<W>::V;
  using FV = typename Float<W>::V;
  // Casts between vector types of one size reinterpret the bits (GCC/Clang semantics).
  return Float<W>((FV)(((IV)a.v & m.v) | ((IV)b.v & ~m.v)));
}
template <int W>
inline Int<W> select(Mask<W> m, Int<W> a, Int<W> b) {
  return Int<W>((a.v & m.v) | (b.v & ~m.v));
}

template <int W>
inline Float<W> min(Float<W> a, Float<W> b) { return select(a < b, a, b); }
template <int W>
inline Float<W> max(Float<W> a, Float<W> b) { return select(a > b, a, b); }
template <int W>
inline Float<W> abs(Float<W> a) { return select(a < Float<W>(0.0f), -a, a); }
template <int W>
inline Float<W> sqrt(Float<W> a) {
  Float<W> r;
  for (int i = 0; i < W; ++i) r.v[i] = std::sqrt(a.v[i]);
  return r;
}
template <int W>
inline Float<W> fmadd(Float<W> a, Float<W> b, Float<W> c) { return a * b + c; }

template <int W>
inline float reduceMin(Float<W> a) {
  float r = a.v[0];
  for (int i = 1; i < W; ++i) r = a.v[i] < r ? a.v[i] : r;
  return r;
}
template <int W>
inline float reduceMax(Float<W> a) {
  float r = a.v[0];
  for (int i = 1; i < W; ++i) r = a.v[i] > r ? a.v[i] : r;
  return r;
}

template <int W>
inline Float<W> toFloat(Int<W> a) {
  return Float<W>(__builtin_convertvector(a.v, typename Float<W>::V));
}
// Truncates toward zero, as a C cast does.
template <int W>
inline Int<W> toInt(Float<W> a) {
  return Int<W>(__builtin_convertvector(a.v, typename Int<W>::V));
}

}  // namespace rs::simd
