// Tile messages: every encoding round-trips within its stated error; unchanged tiles are
// not sent; corrupt messages are rejected with errors, never crashes.
#include "encode/tile_codec.h"

#include <gtest/gtest.h>

#include <random>

#include "render/render_test_util.h"
#include "test_util.h"

namespace rs {
namespace {

Frame renderedFrame(int w = 150, int h = 100) {
  SceneDesc s;
  s.objects = {test::object("gen:marschner-lobb:33", RenderMode::kIso, 0.5)};
  const Camera cam = Camera::lookAt(Vec3d(2.5, 1.2, 1.5), Vec3d(0), Vec3d(0, 0, 1), 45, 0.3, 10, w, h);
  return test::renderBoth(s, cam).fast;
}

Frame roundTrip(const Frame& f, const StreamSettings& s, EncodedFrame* encoded = nullptr) {
  const EncodedFrame e = encodeFrame(f, s, 7, 3, 1, nullptr);
  Frame out;
  out.resize(f.width, f.height);
  for (const auto& m : e.tiles) {
    const DecodedTile t = decodeTile(m.data(), m.size());
    EXPECT_EQ(t.header.frameId, 7u);
    EXPECT_EQ(t.header.cameraSeq, 3u);
    applyTile(t, out);
  }
  if (encoded) *encoded = e;
  return out;
}

TEST(TileCodec, EveryEncodingRoundTrips) {
  const Frame f = renderedFrame();
  float lo = 1e30f, hi = -1e30f;
  for (float d : f.depth)
    if (std::isfinite(d)) lo = std::min(lo, d), hi = std::max(hi, d);
  for (ColorEncoding c : {ColorEncoding::kRaw, ColorEncoding::kPng, ColorEncoding::kJpeg})
    for (DepthEncoding d : {DepthEncoding::kFloat32, DepthEncoding::kUint16, DepthEncoding::kUint24})
      for (Compression z : {Compression::kNone, Compression::kDeflate, Compression::kZstd}) {
        StreamSettings s;
        s.tileSize = 32;
        s.color = c;
        s.depth = d;
        s.depthCompression = z;
        const std::string what = std::string(colorEncodingName(c)) + "/" + depthEncodingName(d) + "/" + compressionName(z);
        const Frame out = roundTrip(f, s);
        // Colour: raw and PNG exact; JPEG within PSNR 35 dB. Hits identical in every case.
        double sq = 0.0;
        for (size_t i = 0; i < f.pixelCount(); ++i) {
          ASSERT_EQ(std::isfinite(out.depth[i]), std::isfinite(f.depth[i])) << what << " pixel " << i;
          for (int ch = 0; ch < 4; ++ch) {
            const double e = double(out.rgba[i * 4 + size_t(ch)]) - f.rgba[i * 4 + size_t(ch)];
            if (c != ColorEncoding::kJpeg) ASSERT_EQ(e, 0.0) << what;
            sq += e * e;
          }
          if (!std::isfinite(f.depth[i])) continue;
          // Depth: f32 exact; uint16/24 within half a quantization step of the tile range
          // (which is inside the frame's range).
          const double step = (hi - lo) / (d == DepthEncoding::kUint16 ? 65534.0 : 16777214.0);
          const double tol = d == DepthEncoding::kFloat32 ? 0.0 : 0.5 * step + 1e-6 * hi;
          ASSERT_NEAR(out.depth[i], f.depth[i], tol) << what;
        }
        const double psnr = 10 * std::log10(255.0 * 255.0 / std::max(1e-12, sq / double(f.pixelCount() * 4)));
        EXPECT_GE(psnr, 35.0) << what;
      }
}

TEST(TileCodec, EmptyTilesCarryNoPayloadAndUnchangedTilesAreSkipped) {
  const Frame f = renderedFrame();
  StreamSettings s;
  s.tileSize = 16;
  TileHistory history;
  const EncodedFrame first = encodeFrame(f, s, 1, 1, 1, &history);
  // The history starts "all empty": empty tiles are not sent at all.
  size_t emptyTiles = 0;
  for (int t = 0; t < first.tilesTotal; ++t) {
    const int x0 = (t % 10) * 16, y0 = (t / 10) * 16;
    bool empty = true;
    for (int y = y0; y < std::min(y0 + 16, 100); ++y)
      for (int x = x0; x < std::min(x0 + 16, 150); ++x) empty &= !std::isfinite(f.depth[size_t(y * 150 + x)]);
    emptyTiles += empty;
  }
  EXPECT_EQ(first.tilesChanged, first.tilesTotal - int(emptyTiles));
  EXPECT_GT(emptyTiles, 0u);
  // The same frame again: nothing changed.
  const EncodedFrame again = encodeFrame(f, s, 2, 2, 1, &history);
  EXPECT_EQ(again.tilesChanged, 0);
  EXPECT_TRUE(again.tiles.empty());
  // A cleared frame: the formerly covered tiles are sent as "empty" (no payload).
  Frame blank;
  blank.resize(f.width, f.height);
  const EncodedFrame cleared = encodeFrame(blank, s, 3, 3, 1, &history);
  EXPECT_EQ(cleared.tilesChanged, first.tilesChanged);
  for (const auto& m : cleared.tiles) {
    EXPECT_EQ(m.size(), kTileHeaderBytes);
    EXPECT_TRUE(decodeTile(m.data(), m.size()).header.flags & TileHeader::kEmpty);
  }
  // A new frame size resets the history (everything visible is sent again).
  const Frame small = renderedFrame(64, 48);
  EXPECT_GT(encodeFrame(small, s, 4, 4, 1, &history).tilesChanged, 0);
}

TEST(TileCodec, CorruptMessagesAreRejected) {
  const Frame f = renderedFrame(64, 64);
  StreamSettings s;
  s.tileSize = 64;
  const EncodedFrame e = encodeFrame(f, s, 1, 1, 1, nullptr);
  ASSERT_EQ(e.tiles.size(), 1u);
  const std::vector<uint8_t>& good = e.tiles[0];
  EXPECT_NO_THROW(decodeTile(good.data(), good.size()));
  const auto expectError = [](std::vector<uint8_t> m, const char* what) {
    EXPECT_NE(test::errorOf([&] { decodeTile(m.data(), m.size()); }), "") << what;
  };
  expectError(std::vector<uint8_t>(good.begin(), good.begin() + 20), "short header");
  expectError(std::vector<uint8_t>(good.begin(), good.end() - 10), "truncated payload");
  std::vector<uint8_t> m = good;
  m[0] ^= 0xff;
  expectError(m, "magic");
  m = good;
  m[24] = 9;
  expectError(m, "colour code");
  m = good;
  for (size_t i = kTileHeaderBytes; i < m.size(); ++i) m[i] = uint8_t(i * 31);
  expectError(m, "garbage payloads");
  m = good;
  m[20] = 0;
  m[21] = 0;
  expectError(m, "zero width");
  std::mt19937 rng(5);
  for (int trial = 0; trial < 300; ++trial) {  // random corruption: errors or success, no crash
    m = good;
    for (int k = 0; k < 4; ++k) m[rng() % m.size()] = uint8_t(rng());
    try {
      decodeTile(m.data(), m.size());
    } catch (const Error&) {
    }
  }
}

TEST(TileCodec, NamesParse) {
  ColorEncoding c;
  DepthEncoding d;
  Compression z;
  EXPECT_TRUE(parseColorEncoding("jpeg", c) && c == ColorEncoding::kJpeg);
  EXPECT_TRUE(parseDepthEncoding("u24", d) && d == DepthEncoding::kUint24);
  EXPECT_TRUE(parseCompression("zstd", z) && z == Compression::kZstd);
  EXPECT_FALSE(parseColorEncoding("gif", c));
}

}  // namespace
}  // namespace rs
