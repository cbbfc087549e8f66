#include "render/kernels/grid/iso_cubic.h"

#include <gtest/gtest.h>

#include <random>

#include "render/kernels/grid/grid_view.h"

namespace rs {
namespace {

TEST(IsoCubic, CubicEqualsTrilinearAlongTheRay) {
  std::mt19937 rng(42);
  std::uniform_real_distribution<float> u(0.0f, 1.0f), d(-1.5f, 1.5f);
  for (int trial = 0; trial < 200; ++trial) {
    float c[8];
    for (float& x : c) x = u(rng) * 10.0f;
    const Vec3f u0(u(rng), u(rng), u(rng)), du(d(rng), d(rng), d(rng));
    const float iso = 3.0f;
    const Cubic f = cellCubic(c, u0, du, iso);
    for (float s = 0.0f; s <= 0.5f; s += 0.05f) {
      const Vec3f p = u0 + s * du;
      EXPECT_NEAR(f.eval(s), trilinear(c, p.x, p.y, p.z) - iso, 2e-5f);
    }
  }
}

Cubic fromRoots(float r0, float r1, float r2, float scale = 1.0f) {
  // scale (s - r0)(s - r1)(s - r2)
  Cubic f;
  f.a = scale;
  f.b = -scale * (r0 + r1 + r2);
  f.c = scale * (r0 * r1 + r0 * r2 + r1 * r2);
  f.d = -scale * r0 * r1 * r2;
  return f;
}

TEST(IsoCubic, FirstRootOfThree) {
  float root = -1.0f;
  ASSERT_TRUE(firstRoot(fromRoots(0.2f, 0.5f, 0.8f), 1.0f, root));
  EXPECT_NEAR(root, 0.2f, 1e-5f);
  // Only the later roots inside the segment.
  ASSERT_TRUE(firstRoot(fromRoots(-0.3f, 0.45f, 0.9f), 1.0f, root));
  EXPECT_NEAR(root, 0.45f, 1e-5f);
  // Two roots close together between extrema.
  ASSERT_TRUE(firstRoot(fromRoots(0.30f, 0.31f, 2.0f, -4.0f), 1.0f, root));
  EXPECT_NEAR(root, 0.30f, 1e-5f);
}

TEST(IsoCubic, NoRootAndEndpointRoots) {
  float root = -1.0f;
  EXPECT_FALSE(firstRoot(fromRoots(1.5f, 2.0f, 3.0f), 1.0f, root));
  Cubic constant;
  constant.d = 0.25f;
  EXPECT_FALSE(firstRoot(constant, 1.0f, root));
  ASSERT_TRUE(firstRoot(fromRoots(0.0f, 2.0f, 3.0f), 1.0f, root));
  EXPECT_EQ(root, 0.0f);
  ASSERT_TRUE(firstRoot(fromRoots(1.0f, 2.0f, 3.0f), 1.0f, root));
  EXPECT_NEAR(root, 1.0f, 1e-6f);
  // A plateau at the iso value: identically zero, hit at the entry.
  ASSERT_TRUE(firstRoot(Cubic{}, 0.7f, root));
  EXPECT_EQ(root, 0.0f);
  // Zero-length segment.
  EXPECT_FALSE(firstRoot(fromRoots(0.5f, 2.0f, 3.0f), 0.0f, root));
}

TEST(IsoCubic, LinearAndQuadraticDegenerations) {
  float root = -1.0f;
  Cubic lin;
  lin.c = 2.0f;
  lin.d = -0.6f;  // 2 s - 0.6
  ASSERT_TRUE(firstRoot(lin, 1.0f, root));
  EXPECT_NEAR(root, 0.3f, 1e-6f);
  Cubic quad;
  quad.b = 1.0f;
  quad.c = -1.0f;
  quad.d = 0.21f;  // (s - 0.3)(s - 0.7)
  ASSERT_TRUE(firstRoot(quad, 1.0f, root));
  EXPECT_NEAR(root, 0.3f, 1e-5f);
}

}  // namespace
}  // namespace rs
