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

}  // namespace
}  // namespace rs
