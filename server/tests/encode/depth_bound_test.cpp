// The client's depth bound message (encode/depth_bound.h): round trips and every error.
#include "encode/depth_bound.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

namespace rs {
namespace {

constexpr float kInfF = std::numeric_limits<float>::infinity();

DepthBound slope(int w, int h) {
  DepthBound b;
  b.seq = 42;
  b.width = w;
  b.height = h;
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) b.depth.push_back((x + y) % 7 == 0 ? kInfF : 2.0f + 0.01f * float(x) + 0.3f * float(y));
  return b;
}

TEST(DepthBound, RoundTrips) {
  const DepthBound b = slope(37, 21);
  for (auto enc : {BoundEncoding::kFloat32, BoundEncoding::kUint16})
    for (auto comp : {BoundCompression::kNone, BoundCompression::kDeflate}) {
      const auto bytes = encodeDepthBound(b, enc, comp);
      DepthBound d;
      DepthBoundError err;
      ASSERT_TRUE(decodeDepthBound(bytes.data(), bytes.size(), 1 << 20, d, err)) << err.message;
      EXPECT_EQ(d.seq, 42u);
      EXPECT_EQ(d.width, 37);
      EXPECT_EQ(d.height, 21);
      const float span = 0.01f * 36 + 0.3f * 20;
      for (size_t i = 0; i < b.depth.size(); ++i) {
        if (b.depth[i] == kInfF) {
          EXPECT_EQ(d.depth[i], kInfF);
        } else if (enc == BoundEncoding::kFloat32) {
          EXPECT_EQ(d.depth[i], b.depth[i]);
        } else {  // quantized down: never behind the client's geometry, within one step
          EXPECT_LE(d.depth[i], b.depth[i] + 1e-6f);
          EXPECT_GE(d.depth[i], b.depth[i] - span / 65534.0f * 1.01f);
        }
      }
    }
}

TEST(DepthBound, EmptyClears) {
  DepthBound b;
  b.seq = 3;
  const auto bytes = encodeDepthBound(b, BoundEncoding::kUint16, BoundCompression::kNone);
  DepthBound d = slope(2, 2);
  DepthBoundError err;
  ASSERT_TRUE(decodeDepthBound(bytes.data(), bytes.size(), 100, d, err)) << err.message;
  EXPECT_EQ(d.width, 0);
  EXPECT_TRUE(d.depth.empty());
}

TEST(DepthBound, BadMessagesNameTheField) {
  const auto good = encodeDepthBound(slope(8, 8), BoundEncoding::kUint16, BoundCompression::kDeflate);
  auto expectError = [](std::vector<uint8_t> m, const std::string& field, size_t maxPixels = 1 << 20) {
    DepthBound d;
    DepthBoundError err;
    EXPECT_FALSE(decodeDepthBound(m.data(), m.size(), maxPixels, d, err)) << field;
    EXPECT_EQ(err.field, field) << err.message;
    EXPECT_FALSE(err.message.empty());
  };
  expectError(std::vector<uint8_t>(good.begin(), good.begin() + 10), "magic");
  auto m = good;
  m[0] = 'X';
  expectError(m, "magic");
  m = good;
  m[4] = 2;
  expectError(m, "version");
  m = good;
  m[16] = 7;
  expectError(m, "encoding");
  m = good;
  m[17] = 9;
  expectError(m, "compression");
  m = good;
  m[14] = 0;  // height 0, width 8
  expectError(m, "width");
  expectError(good, "width", 63);  // 64 pixels over the limit
  m = good;
  m.push_back(0);  // payload length disagrees
  expectError(m, "payload_bytes");
  m = good;
  const uint32_t n = uint32_t(m.size() - 32 - 4);
  m.resize(m.size() - 4);
  std::memcpy(m.data() + 28, &n, 4);
  expectError(m, "compression");  // truncated zlib stream
  m = good;
  const float nan = std::nanf("");
  std::memcpy(m.data() + 20, &nan, 4);
  expectError(m, "lo");
  DepthBound neg = slope(2, 1);
  neg.depth[0] = -1;
  expectError(encodeDepthBound(neg, BoundEncoding::kFloat32, BoundCompression::kNone), "payload");
}

}  // namespace
}  // namespace rs
