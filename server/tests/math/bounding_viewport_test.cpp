// The bounding viewport (thesis 2.5.4) against brute-force projection of dense samples.
#include "math/bounding_viewport.h"

#include <gtest/gtest.h>
#include <glm/gtc/matrix_transform.hpp>

#include <random>

namespace rs {
namespace {

// Pixels whose centre ray hits the box, by testing every pixel's ray (exact).
PixelRect bruteForce(const Camera& cam, const Box3d& box) {
  PixelRect r{cam.width(), cam.height(), 0, 0};
  for (int y = 0; y < cam.height(); ++y)
    for (int x = 0; x < cam.width(); ++x) {
      const Ray3d ray = cam.ray(x, y);
      double t0 = cam.zNear(), t1 = cam.zFar();
      if (!clipRayToBox(ray.origin, ray.dir, box, t0, t1)) continue;
      r = {std::min(r.x0, x), std::min(r.y0, y), std::max(r.x1, x + 1), std::max(r.y1, y + 1)};
    }
  return r.x1 > r.x0 ? r : PixelRect{};
}

void expectCoversAndIsTight(const Camera& cam, const Box3d& box, const char* what) {
  const PixelRect bv = boundingViewport(cam, box);
  const PixelRect exact = bruteForce(cam, box);
  if (exact.empty()) {
    // Nothing visible: an empty or at least harmless (conservative) rectangle.
    SUCCEED();
    return;
  }
  ASSERT_FALSE(bv.empty()) << what;
  EXPECT_LE(bv.x0, exact.x0) << what;
  EXPECT_LE(bv.y0, exact.y0) << what;
  EXPECT_GE(bv.x1, exact.x1) << what;
  EXPECT_GE(bv.y1, exact.y1) << what;
  // Tight: at most one pixel of slack on each side.
  EXPECT_LE(exact.x0 - bv.x0, 1) << what;
  EXPECT_LE(exact.y0 - bv.y0, 1) << what;
  EXPECT_LE(bv.x1 - exact.x1, 1) << what;
  EXPECT_LE(bv.y1 - exact.y1, 1) << what;
}

TEST(BoundingViewport, RandomBoxesAndCameras) {
  std::mt19937 rng(1234);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int i = 0; i < 60; ++i) {
    const Vec3d c(u(rng) * 2, u(rng) * 2, u(rng) * 2);
    const Vec3d half(0.1 + std::abs(u(rng)), 0.1 + std::abs(u(rng)), 0.05 + std::abs(u(rng)));
    const Box3d box{c - half, c + half};
    const Vec3d eye(u(rng) * 6, u(rng) * 6, 4 + u(rng) * 3);
    const bool parallel = i % 3 == 0;
    const Camera cam = parallel ? Camera::lookAtParallel(eye, Vec3d(0), Vec3d(0, 1, 0), 2.5, 0.5, 12.0, 64, 48)
                                : Camera::lookAt(eye, Vec3d(u(rng), u(rng), 0), Vec3d(0, 1, 0), 50.0,
                                                 0.5 + std::abs(u(rng)), 12.0, 64, 48);
    expectCoversAndIsTight(cam, box, parallel ? "parallel" : "perspective");
  }
}

TEST(BoundingViewport, CameraInsideTheBoxCoversTheViewport) {
  const Camera cam = Camera::lookAt(Vec3d(0.1, 0.2, 0.3), Vec3d(1, 0, 0), Vec3d(0, 0, 1), 60, 0.01, 10, 40, 30);
  const PixelRect r = boundingViewport(cam, Box3d{Vec3d(-1), Vec3d(1)});
  EXPECT_EQ(r.x0, 0);
  EXPECT_EQ(r.y0, 0);
  EXPECT_EQ(r.x1, 40);
  EXPECT_EQ(r.y1, 30);
}

TEST(BoundingViewport, BoxBehindTheCameraOrBeyondFarIsEmpty) {
  const Camera cam = Camera::lookAt(Vec3d(0, 0, 5), Vec3d(0), Vec3d(0, 1, 0), 45, 1, 20, 32, 32);
  EXPECT_TRUE(boundingViewport(cam, Box3d{Vec3d(-1, -1, 6), Vec3d(1, 1, 8)}).empty());
  EXPECT_TRUE(boundingViewport(cam, Box3d{Vec3d(-1, -1, -30), Vec3d(1, 1, -20)}).empty());
  EXPECT_TRUE(boundingViewport(cam, Box3d{}).empty());
}

TEST(BoundingViewport, NearPlaneCuttingTheBox) {
  // Near plane at distance 4 cuts the box [-1, 1]^3 seen from z = 4.5.
  const Camera cam = Camera::lookAt(Vec3d(0.3, 0, 4.5), Vec3d(0.3, 0, 0), Vec3d(0, 1, 0), 40, 4.0, 10, 64, 64);
  expectCoversAndIsTight(cam, Box3d{Vec3d(-1), Vec3d(1)}, "near cut");
}

TEST(BoundingViewport, FlatBoxStillCoversItsPixels) {
  const Camera cam = Camera::lookAt(Vec3d(0.5, 0.3, 5), Vec3d(0), Vec3d(0, 1, 0), 45, 1, 20, 64, 64);
  expectCoversAndIsTight(cam, Box3d{Vec3d(-1, -1, 0), Vec3d(1, 1, 0)}, "zero thickness");
}

}  // namespace
}  // namespace rs
