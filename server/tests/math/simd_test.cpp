// Packet types of every width against scalar arithmetic (width 1 is the oracle).
#include "math/simd/packet.h"

#include <gtest/gtest.h>

#include <random>

namespace rs::simd {
namespace {

template <int W>
void checkWidth() {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-10.0f, 10.0f);
  float a[W], b[W];
  for (int i = 0; i < W; ++i) {
    a[i] = u(rng);
    b[i] = u(rng);
  }
  b[0] = a[0];  // an equal lane
  const Float<W> fa = Float<W>::load(a), fb = Float<W>::load(b);
  float out[W];
  (fa * fb + fa).store(out);
  for (int i = 0; i < W; ++i) EXPECT_FLOAT_EQ(out[i], a[i] * b[i] + a[i]);
  min(fa, fb).store(out);
  for (int i = 0; i < W; ++i) EXPECT_EQ(out[i], std::min(a[i], b[i]));
  max(fa, fb).store(out);
  for (int i = 0; i < W; ++i) EXPECT_EQ(out[i], std::max(a[i], b[i]));
  abs(fa - fb).store(out);
  for (int i = 0; i < W; ++i) EXPECT_EQ(out[i], std::abs(a[i] - b[i]));
  const Mask<W> lt = fa < fb, le = fa <= fb;
  for (int i = 0; i < W; ++i) {
    EXPECT_EQ(lt[i], a[i] < b[i]);
    EXPECT_EQ(le[i], a[i] <= b[i]);
  }
  select(lt, fa, fb).store(out);
  for (int i = 0; i < W; ++i) EXPECT_EQ(out[i], a[i] < b[i] ? a[i] : b[i]);
  EXPECT_TRUE(any(le));  // lane 0 is equal
  EXPECT_TRUE(all(Mask<W>(true)));
  EXPECT_TRUE(none(Mask<W>(false)));
  EXPECT_EQ(Mask<W>(true).bits(), W == 32 ? ~0u : (1u << W) - 1u);
  EXPECT_EQ(reduceMin(fa), *std::min_element(a, a + W));
  EXPECT_EQ(reduceMax(fa), *std::max_element(a, a + W));
  const Int<W> ia = toInt(fa);
  for (int i = 0; i < W; ++i) EXPECT_EQ(ia[i], int32_t(a[i]));
  const Float<W> back = toFloat(ia);
  for (int i = 0; i < W; ++i) EXPECT_EQ(back[i], float(int32_t(a[i])));
  const Float<W> io = Float<W>::iota();
  for (int i = 0; i < W; ++i) EXPECT_EQ(io[i], float(i));
}

TEST(Simd, Width1) { checkWidth<1>(); }
TEST(Simd, Width4) { checkWidth<4>(); }
TEST(Simd, Width8) { checkWidth<8>(); }
TEST(Simd, Width16) { checkWidth<16>(); }

TEST(Simd, NanLanesCompareFalse) {
  Float<8> a(1.0f);
  a.set(3, std::nanf(""));
  const Mask<8> m = a < Float<8>(2.0f);
  EXPECT_FALSE(m[3]);
  EXPECT_TRUE(m[2]);
}

}  // namespace
}  // namespace rs::simd

#include "math/fast_exp.h"

namespace rs {
namespace {

TEST(FastExp, RelativeErrorOverTheFloatRange) {
  double worst = 0.0;
  for (float x = -87.0f; x < 88.0f; x += 0.00037f) {
    const double r = std::exp(double(x));
    worst = std::max(worst, std::abs(double(fastExp(x)) - r) / r);
  }
  EXPECT_LT(worst, 3e-7);
  EXPECT_EQ(fastExp(0.0f), 1.0f);
  EXPECT_EQ(fastExp(-1000.0f), 0.0f);
  EXPECT_EQ(fastExp(-std::numeric_limits<float>::infinity()), 0.0f);
  EXPECT_TRUE(std::isinf(fastExp(100.0f)));
  EXPECT_TRUE(std::isnan(fastExp(std::numeric_limits<float>::quiet_NaN())));
}

}  // namespace
}  // namespace rs
