// The tile test vectors of proto/vectors/tiles decode to their stated pixels, and the
// encoder still writes exactly these files (the wire format is stable).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>

#include <nlohmann/json.hpp>

#include "encode/depth_bound.h"
#include "encode/tile_codec.h"
#include "math/camera.h"
#include "test_util.h"

namespace rs {
namespace {

std::filesystem::path vectorsRoot() { return std::filesystem::path(RAYSTREAM_SOURCE_DIR) / "proto" / "vectors"; }
std::filesystem::path vectorsDir() { return vectorsRoot() / "tiles"; }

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

TEST(ProtoVectors, DepthBoundsDecodeToTheirDepth) {
  const auto dir = vectorsRoot() / "depth_bound";
  const auto index = nlohmann::json::parse(test::readFile((dir / "index.json").string()));
  ASSERT_GE(index.size(), 4u);
  for (const auto& v : index) {
    SCOPED_TRACE(v["name"].get<std::string>());
    const std::string bin = test::readFile((dir / v["file"].get<std::string>()).string());
    DepthBound b;
    DepthBoundError err;
    ASSERT_TRUE(decodeDepthBound(reinterpret_cast<const uint8_t*>(bin.data()), bin.size(), 1 << 24, b, err))
        << err.message;
    EXPECT_EQ(b.seq, v["seq"].get<uint32_t>());
    EXPECT_EQ(b.width, v["width"].get<int>());
    const std::string depth = test::readFile((dir / v["depth"].get<std::string>()).string());
    ASSERT_EQ(depth.size(), b.depth.size() * 4);
    if (!depth.empty()) EXPECT_EQ(std::memcmp(depth.data(), b.depth.data(), depth.size()), 0);
  }
}

TEST(ProtoVectors, CamerasGiveTheirRaysAndDepths) {
  const auto cams = nlohmann::json::parse(test::readFile((vectorsRoot() / "camera" / "cameras.json").string()));
  ASSERT_EQ(cams.size(), 3u);
  auto mat = [](const nlohmann::json& a) {
    Mat4d m;
    for (int i = 0; i < 16; ++i) m[i / 4][i % 4] = a[size_t(i)].get<double>();
    return m;
  };
  for (const auto& c : cams) {
    SCOPED_TRACE(c["name"].get<std::string>());
    const Camera cam = Camera::fromMatrices(mat(c["modelview"]), mat(c["projection"]), c["viewport"][0].get<int>(),
                                            c["viewport"][1].get<int>());
    for (const auto& r : c["rays"]) {
      const Ray3d ray = cam.ray(r["pixel"][0].get<double>(), r["pixel"][1].get<double>());
      const Vec3d w = ray.origin + r["depth"].get<double>() * ray.dir;
      for (int a = 0; a < 3; ++a) EXPECT_NEAR(w[a], r["world"][size_t(a)].get<double>(), 1e-9);
      EXPECT_NEAR(cam.linearDepth(w), r["depth"].get<double>(), 1e-9);
    }
    for (const auto& d : c["depths"]) {
      EXPECT_NEAR(cam.windowDepthFromLinear(d["linear"].get<double>()), d["window"].get<double>(), 1e-12);
      EXPECT_NEAR(cam.linearFromWindowDepth(d["window"].get<double>()), d["linear"].get<double>(),
                  1e-9 * d["linear"].get<double>());
    }
  }
}

// JSON vectors (cameras) hold doubles computed by the build: equal up to a relative 1e-12
// (another optimization level or a sanitizer build may round the last bit differently).
bool sameJson(const nlohmann::json& a, const nlohmann::json& b) {
  if (a.is_number() && b.is_number()) {
    const double x = a.get<double>(), y = b.get<double>();
    return std::abs(x - y) <= 1e-12 * std::max({1.0, std::abs(x), std::abs(y)});
  }
  if (a.type() != b.type() || a.size() != b.size()) return false;
  if (a.is_array()) {
    for (size_t i = 0; i < a.size(); ++i)
      if (!sameJson(a[i], b[i])) return false;
    return true;
  }
  if (a.is_object()) {
    for (auto it = a.begin(); it != a.end(); ++it)
      if (!b.contains(it.key()) || !sameJson(it.value(), b[it.key()])) return false;
    return true;
  }
  return a == b;
}

TEST(ProtoVectors, TheEncoderWritesTheCommittedVectors) {
  test::TempDir dir;
  const std::string cmd = std::string(MAKE_PROTO_VECTORS) + " " + dir.file("vectors");
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  for (const char* sub : {"tiles", "depth_bound", "camera", "particles", "slices"})
    for (const auto& entry : std::filesystem::directory_iterator(vectorsRoot() / sub)) {
      const std::string name = std::string(sub) + "/" + entry.path().filename().string();
      const std::string committed = test::readFile(entry.path().string());
      const std::string written = test::readFile(dir.file("vectors/" + name));
      if (entry.path().extension() == ".json")
        EXPECT_TRUE(sameJson(nlohmann::json::parse(committed), nlohmann::json::parse(written)))
            << name << " differs: the camera math changed (regenerate with make_proto_vectors)";
      else
        EXPECT_EQ(committed, written)
            << name << " differs: the wire format or the encoder changed (regenerate with make_proto_vectors)";
    }
}

}  // namespace
}  // namespace rs
