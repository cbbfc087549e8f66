// The tile test vectors of proto/vectors/tiles decode to their stated pixels, and the
// encoder still writes exactly these files (the wire format is stable).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>

#include <nlohmann/json.hpp>

#include "encode/tile_codec.h"
#include "test_util.h"

namespace rs {
namespace {

std::filesystem::path vectorsDir() { return std::filesystem::path(RAYSTREAM_SOURCE_DIR) / "proto" / "vectors" / "tiles"; }

TEST(ProtoVectors, TilesDecodeToTheirPixels) {
  const auto index = nlohmann::json::parse(test::readFile((vectorsDir() / "index.json").string()));
  ASSERT_GE(index.size(), 5u);
  for (const auto& v : index) {
    SCOPED_TRACE(v["name"].get<std::string>());
    const std::string bin = test::readFile((vectorsDir() / v["file"].get<std::string>()).string());
    const DecodedTile t = decodeTile(reinterpret_cast<const uint8_t*>(bin.data()), bin.size());
    EXPECT_EQ(t.header.frameId, v["frame"].get<uint32_t>());
    EXPECT_EQ(t.header.cameraSeq, v["seq"].get<uint32_t>());
    EXPECT_EQ(t.header.width, v["width"].get<int>());
    EXPECT_EQ(t.header.height, v["height"].get<int>());
    EXPECT_EQ(bool(t.header.flags & TileHeader::kEmpty), v["empty"].get<bool>());
    EXPECT_STREQ(colorEncodingName(t.header.color), v["color"].get<std::string>().c_str());
    const std::string rgba = test::readFile((vectorsDir() / v["rgba"].get<std::string>()).string());
    const std::string depth = test::readFile((vectorsDir() / v["depth"].get<std::string>()).string());
    ASSERT_EQ(rgba.size(), t.rgba.size());
    ASSERT_EQ(depth.size(), t.depth.size() * 4);
    const int tol = v["rgba_tolerance"].get<int>();
    for (size_t i = 0; i < t.rgba.size(); ++i) ASSERT_LE(std::abs(int(uint8_t(rgba[i])) - int(t.rgba[i])), tol) << i;
    const double dtol = v["depth_tolerance"].get<double>();
    for (size_t i = 0; i < t.depth.size(); ++i) {
      float expect;
      std::memcpy(&expect, depth.data() + i * 4, 4);
      if (std::isinf(expect)) ASSERT_TRUE(std::isinf(t.depth[i])) << i;
      else ASSERT_NEAR(t.depth[i], expect, dtol * std::abs(expect)) << i;
    }
  }
}

TEST(ProtoVectors, TheEncoderWritesTheCommittedVectors) {
  test::TempDir dir;
  const std::string cmd = std::string(MAKE_PROTO_VECTORS) + " " + dir.file("tiles");
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  for (const auto& entry : std::filesystem::directory_iterator(vectorsDir())) {
    const std::string name = entry.path().filename().string();
    EXPECT_EQ(test::readFile(entry.path().string()), test::readFile(dir.file("tiles/" + name)))
        << name << " differs: the wire format or the encoder changed (regenerate with make_proto_vectors)";
  }
}

}  // namespace
}  // namespace rs
