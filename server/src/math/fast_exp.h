// exp(x) for the compositing loops: e^x = 2^n e^r, the power of two from the exponent bits
// and e^r by a polynomial. Relative error below 3e-7 over the float range (math test
// against double exp); cheaper than libm's expf, which took 16 % of a volume-rendered tet
// frame, and inlined. 0 below -87.3 (where floats turn subnormal), +inf above 88.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>

namespace rs {

inline float fastExp(float x) {
  if (!(x > -87.3f)) return x != x ? x : 0.0f;  // NaN stays NaN
  if (x > 88.0f) return INFINITY;
  // x = n ln 2 + r, |r| <= ln 2 / 2, with ln 2 in two parts (Cody and Waite) so that r
  // keeps full precision for large |x|.
  const float n = std::nearbyint(x * 1.44269504088896341f);
  const float r = (x - n * 0.693145751953125f) - n * 1.428606765330187e-6f;
  // e^r by its Taylor polynomial to r^7 (Horner): truncation below 1.5e-8 on |r| <= 0.35.
  float p = 1.0f / 5040.0f;
  p = p * r + 1.0f / 720.0f;
  p = p * r + 1.0f / 120.0f;
  p = p * r + 1.0f / 24.0f;
  p = p * r + 1.0f / 6.0f;
  p = p * r + 0.5f;
  p = p * r + 1.0f;
  p = p * r + 1.0f;
  const int32_t bits = (int32_t(n) + 127) << 23;
  float scale;
  std::memcpy(&scale, &bits, sizeof scale);
  return p * scale;
}

}  // namespace rs
