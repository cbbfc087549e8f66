#include "encode/image_io.h"

#include <gtest/gtest.h>

#include "test_util.h"

namespace rs {
namespace {

TEST(ImageIo, PngRoundTripCompositesOverTheBackground) {
  test::TempDir dir;
  Frame f;
  f.resize(3, 2);
  // Pixel 0: opaque red; pixel 1: half-covered white (premultiplied 128); rest: empty.
  f.rgba[0] = 255;
  f.rgba[3] = 255;
  for (int c = 0; c < 4; ++c) f.rgba[4 + size_t(c)] = 128;
  writeColorImage(dir.file("a.png"), f, Vec3d(0, 0, 1));
  const Image8 img = readImage8(dir.file("a.png"));
  ASSERT_EQ(img.width, 3);
  ASSERT_EQ(img.height, 2);
  ASSERT_EQ(img.channels, 3);
  EXPECT_EQ(img.pixels[0], 255);
  EXPECT_EQ(img.pixels[2], 0);
  EXPECT_EQ(img.pixels[3], 128);
  EXPECT_EQ(img.pixels[5], 128 + 127);  // 128 + (1 - 128/255) * 255
  EXPECT_EQ(img.pixels[8], 255);        // empty: background blue

  writeColorImage(dir.file("b.png"), f, Vec3d(0), false);
  const Image8 rgba = readImage8(dir.file("b.png"));
  ASSERT_EQ(rgba.channels, 4);
  EXPECT_EQ(rgba.pixels[4], 255);  // straight alpha: white
  EXPECT_EQ(rgba.pixels[7], 128);
}

TEST(ImageIo, DepthExrKeepsFloats) {
  test::TempDir dir;
  Frame f;
  f.resize(2, 2);
  f.depth[1] = 1.25f;
  writeDepthImage(dir.file("d.exr"), f);
  const std::vector<float> d = readFloatImage(dir.file("d.exr"));
  ASSERT_EQ(d.size(), 4u);
  EXPECT_EQ(d[1], 1.25f);
  EXPECT_TRUE(std::isinf(d[0]));
}

TEST(ImageIo, ErrorsNameTheFile) {
  test::TempDir dir;
  Frame f;
  f.resize(2, 2);
  EXPECT_NE(test::errorOf([&] { writeColorImage(dir.file("x.unknownext"), f, Vec3d(0)); }).find("x.unknownext"),
            std::string::npos);
  EXPECT_NE(test::errorOf([&] { readImage8(dir.file("missing.png")); }).find("missing.png"), std::string::npos);
}

}  // namespace
}  // namespace rs
