// Scalar values as unsigned keys whose integer order is the values' order.
//
// The optimized trees (thesis 3.12, 3.13) keep a flag in the lowest bit of a stored value,
// which needs integer arithmetic: uint8/uint16 are their own keys, int16 is offset by
// 2^15, float32 maps its bit pattern to an order-preserving uint32 (negative floats
// reversed). Keys have the field's size, so trees cost what the thesis says.
#pragma once

#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>

namespace rs {

template <typename T>
struct KeyTraits;

template <>
struct KeyTraits<uint8_t> {
  using Key = uint8_t;
  static Key key(uint8_t v) { return v; }
  static double value(Key k) { return double(k); }
};
template <>
struct KeyTraits<uint16_t> {
  using Key = uint16_t;
  static Key key(uint16_t v) { return v; }
  static double value(Key k) { return double(k); }
};
template <>
struct KeyTraits<int16_t> {
  using Key = uint16_t;
  static Key key(int16_t v) { return Key(uint16_t(v) ^ 0x8000u); }
  static double value(Key k) { return double(int16_t(uint16_t(k ^ 0x8000u))); }
};
template <>
struct KeyTraits<float> {
  using Key = uint32_t;
  static Key key(float v) {
    const uint32_t b = std::bit_cast<uint32_t>(v);
    return (b & 0x80000000u) ? ~b : (b | 0x80000000u);
  }
  static double value(Key k) {
    const uint32_t b = (k & 0x80000000u) ? (k & 0x7fffffffu) : ~k;
    return double(std::bit_cast<float>(b));
  }
};

// Key intervals of a query, in 64 bits so that "nothing" and "everything" fit beside
// every key. A node (or cell) with key range [lo, hi] matters iff lo <= qHi && hi >= qLo.
struct KeyQuery {
  uint64_t qLo = 0, qHi = 0;
  bool matches(uint64_t lo, uint64_t hi) const { return lo <= qHi && hi >= qLo; }
};

// Smallest key >= v and largest key <= v (v in data units; rounding for integer types).
template <typename T>
uint64_t keyCeil(double v) {
  using K = KeyTraits<T>;
  if constexpr (std::is_floating_point_v<T>) {
    const float f = float(v);  // kernels compare in float: the same rounding
    return K::key(f);
  } else {
    const double c = std::ceil(v);
    if (c <= double(std::numeric_limits<T>::lowest())) return K::key(std::numeric_limits<T>::lowest());
    if (c > double(std::numeric_limits<T>::max())) return uint64_t(K::key(std::numeric_limits<T>::max())) + 1;
    return K::key(T(c));
  }
}
template <typename T>
int64_t keyFloor(double v) {  // may be -1: below every key
  using K = KeyTraits<T>;
  if constexpr (std::is_floating_point_v<T>) {
    return int64_t(K::key(float(v)));
  } else {
    const double f = std::floor(v);
    if (f < double(std::numeric_limits<T>::lowest())) return -1;
    if (f >= double(std::numeric_limits<T>::max())) return K::key(std::numeric_limits<T>::max());
    return K::key(T(f));
  }
}

// Round down to even / the flagged odd value above (thesis 3.12: "floor_2").
template <typename K>
inline K floorEven(K k) { return K(k & ~K(1)); }

}  // namespace rs
