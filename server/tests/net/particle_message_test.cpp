// The binary particles message (proto/protocol.md, "Particles"): decoded here as the page
// decodes it, the positions and values within the error the encoder reports, which is at
// most half a quantization step.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>

#include "data/point_set.h"
#include "encode/particle_message.h"

namespace rs {
namespace {

PointSet randomSet(uint32_t n, int steps) {
  std::vector<PointStep> st(static_cast<size_t>(steps));
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(-3.0f, 7.0f);
  for (int s = 0; s < steps; ++s) {
    st[size_t(s)].time = s;
    st[size_t(s)].attributes.push_back({"speed", 1, {}});
    for (uint32_t i = 0; i < n; ++i) {
      for (int c = 0; c < 3; ++c) st[size_t(s)].xyz.push_back(u(rng) * float(c + 1));
      st[size_t(s)].attributes[0].values.push_back(u(rng));
    }
  }
  st[1].xyz[0] = std::numeric_limits<float>::quiet_NaN();  // particle 0 absent in step 1
  return assemblePointSet("random", std::move(st), {});
}

template <typename T>
T at(const std::vector<uint8_t>& m, size_t off) {
  T v;
  std::memcpy(&v, m.data() + off, sizeof(T));
  return v;
}

TEST(ParticleMessage, Uint16WithinTheStatedError) {
  const PointSet p = randomSet(5000, 2);
  const std::vector<float> values = p.channel("speed", 1);
  ParticleEncoding e;
  e.valueLo = p.attributes[0].lo;
  e.valueHi = p.attributes[0].hi;
  ParticleMessageInfo info;
  const std::vector<uint8_t> m = encodeParticles(p, 3, 1, values, e, 16, info);
  ASSERT_EQ(m.size(), 16 + info.bytes);
  const std::vector<uint8_t> b(m.begin() + 16, m.end());
  EXPECT_EQ(at<uint32_t>(b, 0), kParticlesMagic);
  EXPECT_EQ(at<uint16_t>(b, 4), 1);
  EXPECT_EQ(at<uint16_t>(b, 6), 64);
  EXPECT_EQ(at<uint32_t>(b, 8), 3u);
  EXPECT_EQ(at<uint32_t>(b, 12), 1u);
  EXPECT_EQ(at<uint32_t>(b, 16), 5000u);
  EXPECT_EQ(at<uint32_t>(b, 24), 7u);
  const Box3d box = p.bounds();
  for (int a = 0; a < 3; ++a) {
    const float scale = at<float>(b, 44 + 4 * size_t(a));
    EXPECT_LE(info.maxError[a], 0.5 * scale * 1.0001 + 1e-6 * box.size()[a]);
    EXPECT_GT(info.maxError[a], 0.0);
  }
  const size_t valuesAt = 64 + (5000 * 6 + 3) / 4 * 4;
  int absent = 0;
  double worst[3] = {0, 0, 0}, worstValue = 0;
  for (uint32_t i = 0; i < 5000; ++i) {
    const float* q = p.stepPositions(1) + 3 * i;
    const uint16_t cx = at<uint16_t>(b, 64 + 6 * i);
    if (!std::isfinite(q[0])) {
      EXPECT_EQ(cx, kParticleAbsent);
      ++absent;
      continue;
    }
    for (int a = 0; a < 3; ++a) {
      const double decoded = double(at<float>(b, 32 + 4 * size_t(a))) + at<uint16_t>(b, 64 + 6 * i + 2 * size_t(a)) * double(at<float>(b, 44 + 4 * size_t(a)));
      worst[a] = std::max(worst[a], std::abs(decoded - q[a]));
    }
    const double v = double(at<float>(b, 56)) + at<uint16_t>(b, valuesAt + 2 * i) * double(at<float>(b, 60));
    worstValue = std::max(worstValue, std::abs(v - values[i]));
  }
  EXPECT_EQ(absent, 1);
  for (int a = 0; a < 3; ++a) EXPECT_LE(worst[a], info.maxError[a] * 1.0001 + 1e-7);
  EXPECT_LE(worstValue, info.valueMaxError * 1.0001 + 1e-7);
  EXPECT_LE(info.valueMaxError, 0.5 * (e.valueHi - e.valueLo) / 65534 * 1.001);
}

TEST(ParticleMessage, Float32IsExactAndMaxCountCuts) {
  const PointSet p = randomSet(1000, 2);
  ParticleEncoding e;
  e.float32 = true;
  e.count = 10;
  ParticleMessageInfo info;
  const std::vector<uint8_t> b = encodeParticles(p, 0, 0, {}, e, 0, info);
  EXPECT_EQ(b.size(), 64u + 10 * 12);
  EXPECT_EQ(at<uint32_t>(b, 16), 10u);
  EXPECT_EQ(at<uint32_t>(b, 20), 1000u);
  EXPECT_EQ(at<uint32_t>(b, 24), 0u);  // float32 positions, no values
  EXPECT_EQ(std::memcmp(b.data() + 64, p.stepPositions(0), 120), 0);
  EXPECT_EQ(info.maxError, Vec3d(0.0));
}

}  // namespace
}  // namespace rs
