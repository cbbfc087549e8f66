#include "render/metrics.h"
#include "util/error.h"

#include <gtest/gtest.h>

namespace rs {
namespace {

TEST(Metrics, IdenticalFramesHaveNoError) {
  Frame a;
  a.resize(4, 3);
  a.depth[5] = 2.0f;
  a.rgba[5 * 4] = 200;
  a.value[5] = 0.5f;
  const Camera cam = Camera::lookAt(Vec3d(0, 0, 5), Vec3d(0), Vec3d(0, 1, 0), 40, 0.1, 10, 4, 3);
  const FrameError e = compareFrames(a, a, cam, 0.5);
  EXPECT_EQ(e.hitMismatchFrac, 0.0);
  EXPECT_EQ(e.depthErrMax, 0.0);
  EXPECT_EQ(e.rmse, 0.0);
  EXPECT_EQ(e.psnrDb, 99.0);
}

TEST(Metrics, CountsMismatchDepthInCellsAndColour) {
  const Camera cam = Camera::lookAtParallel(Vec3d(0, 0, 5), Vec3d(0), Vec3d(0, 1, 0), 1, 0.1, 10, 10, 10);
  Frame a, b;
  a.resize(10, 10);
  b.resize(10, 10);
  for (size_t i = 0; i < 100; ++i) a.depth[i] = b.depth[i] = 3.0f;
  a.depth[7] = std::numeric_limits<float>::infinity();  // 1 mismatch
  b.depth[8] = 3.25f;                                   // 0.25 / 0.5 = 0.5 cell (unit rays)
  a.rgba[0] = 10;                                       // one channel off by 10
  a.value[1] = 1.0f;
  b.value[1] = 0.8f;
  const FrameError e = compareFrames(a, b, cam, 0.5, 2.0);
  EXPECT_DOUBLE_EQ(e.hitMismatchFrac, 0.01);
  EXPECT_NEAR(e.depthErrMax, 0.5, 1e-6);
  EXPECT_EQ(e.depthErrP50, 0.0);
  EXPECT_NEAR(e.rmse, std::sqrt(100.0 / 300.0), 1e-12);
  EXPECT_EQ(e.maxAbs, 10.0);
  EXPECT_NEAR(e.valueMaxAbs, 0.1, 1e-6);
  EXPECT_THROW(compareFrames(a, Frame{}, cam, 1.0), Error);
}

// Depth errors by where the pixel lies in the reference: next to a miss (silhouette), on a
// surface seen at a grazing angle (depth slope > kGrazingSlope per pixel footprint), or
// elsewhere (interior).
TEST(Metrics, DepthErrorsBySilhouetteGrazingInterior) {
  const Camera cam = Camera::lookAtParallel(Vec3d(0, 0, 5), Vec3d(0), Vec3d(0, 1, 0), 1, 0.1, 100, 12, 12);
  // Footprint 2/12 world per pixel; columns 0..5 a ramp of 1 per pixel (slope 6), 6..11 flat.
  Frame ref;
  ref.resize(12, 12);
  for (int y = 0; y < 12; ++y)
    for (int x = 0; x < 12; ++x) ref.depth[size_t(y * 12 + x)] = x < 6 ? 10.0f + float(x) : 3.0f;
  ref.depth[9 * 12 + 9] = std::numeric_limits<float>::infinity();  // a miss: its 8 neighbours are silhouette
  Frame test = ref;
  test.depth[5 * 12 + 3] += 0.3f;  // grazing
  test.depth[8 * 12 + 9] += 0.2f;  // silhouette
  test.depth[3 * 12 + 8] += 0.1f;  // interior
  const FrameError e = compareFrames(test, ref, cam, 1.0);
  EXPECT_EQ(e.silhouette.pixels, 8);
  EXPECT_NEAR(e.silhouette.max, 0.2, 1e-6);
  EXPECT_NEAR(e.grazing.max, 0.3, 1e-6);
  EXPECT_NEAR(e.interior.max, 0.1, 1e-6);
  EXPECT_EQ(e.silhouette.pixels + e.grazing.pixels + e.interior.pixels, 143);
  EXPECT_GE(e.grazing.pixels, 4 * 12);  // columns 1..4 at least (column 0 has no central difference)
  EXPECT_NE(e.toJson().find("\"depth_err_by_class\": {\"silhouette\": {\"pixels\": 8"), std::string::npos) << e.toJson();
}

}  // namespace
}  // namespace rs
