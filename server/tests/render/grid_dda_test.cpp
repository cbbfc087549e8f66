// The DDA visits exactly the cells a ray passes, in order, with contiguous spans.
#include "render/kernels/grid/grid_dda.h"

#include <gtest/gtest.h>

#include <random>
#include <vector>

namespace rs {
namespace {

struct Grid {
  std::vector<float> p[3];
  const float* planes[3];
  int64_t n[3];
  explicit Grid(std::vector<float> x, std::vector<float> y, std::vector<float> z) {
    p[0] = std::move(x);
    p[1] = std::move(y);
    p[2] = std::move(z);
    for (int a = 0; a < 3; ++a) {
      planes[a] = p[a].data();
      n[a] = int64_t(p[a].size());
    }
  }
  Box3d box() const {
    return {{p[0].front(), p[1].front(), p[2].front()}, {p[0].back(), p[1].back(), p[2].back()}};
  }
};

std::vector<float> uniform(int n, float lo, float hi) {
  std::vector<float> v(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) v[size_t(i)] = lo + (hi - lo) * float(i) / float(n - 1);
  return v;
}

void checkRay(const Grid& g, const Vec3f& o, const Vec3f& d) {
  double t0 = 0.0, t1 = 1e9;
  if (!clipRayToBox(Vec3d(o), Vec3d(d), g.box(), t0, t1)) return;
  GridDda dda(g.planes, g.n, o, d, float(t0), float(t1));
  CellSpan s;
  float last = float(t0);
  int count = 0;
  while (dda.next(s)) {
    EXPECT_FLOAT_EQ(s.tEnter, last);
    EXPECT_GE(s.tExit, s.tEnter);
    last = s.tExit;
    if (s.tExit - s.tEnter > 1e-4f) {
      // The span's midpoint lies in the cell (up to float rounding at the faces).
      const Vec3f m = o + 0.5f * (s.tEnter + s.tExit) * d;
      const int64_t idx[3] = {s.i, s.j, s.k};
      for (int a = 0; a < 3; ++a) {
        EXPECT_GE(m[a], g.p[a][size_t(idx[a])] - 1e-4f);
        EXPECT_LE(m[a], g.p[a][size_t(idx[a] + 1)] + 1e-4f);
      }
    }
    ASSERT_LT(++count, 10000);
  }
  EXPECT_NEAR(last, float(t1), 1e-4f * std::max(1.0f, float(t1)));
}

TEST(GridDda, RandomRaysUniformAndNonUniform) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  const Grid uni(uniform(9, 0, 4), uniform(5, 0, 2), uniform(13, -1, 1));
  const Grid non({0, 0.1f, 0.15f, 1, 3}, {0, 2, 2.01f, 2.5f}, {-3, -1, 0, 0.5f, 0.6f, 4});
  for (const Grid* g : {&uni, &non})
    for (int i = 0; i < 500; ++i) {
      const Vec3f o(u(rng) * 8, u(rng) * 8, u(rng) * 8);
      const Vec3f target(float(g->box().center().x) + u(rng), float(g->box().center().y) + u(rng),
                         float(g->box().center().z) + u(rng));
      checkRay(*g, o, target - o);
    }
}

TEST(GridDda, AxisParallelZeroAndNegativeZeroComponents) {
  const Grid g(uniform(5, 0, 4), uniform(5, 0, 4), uniform(5, 0, 4));
  checkRay(g, Vec3f(1.5f, 2.5f, -3.0f), Vec3f(0.0f, 0.0f, 1.0f));
  checkRay(g, Vec3f(1.5f, 2.5f, 9.0f), Vec3f(-0.0f, 0.0f, -1.0f));
  checkRay(g, Vec3f(-2.0f, 2.0f, 2.0f), Vec3f(1.0f, -0.0f, 0.0f));  // along grid planes
  checkRay(g, Vec3f(-1.0f, -1.0f, -1.0f), Vec3f(1.0f, 1.0f, 1.0f));  // through vertices
  checkRay(g, Vec3f(-1.0f, 1.0f, -1.0f), Vec3f(1.0f, 0.0f, 1.0f));   // through edges
  checkRay(g, Vec3f(0.5f, 0.5f, 0.5f), Vec3f(1e-30f, 1e-30f, 1.0f));  // tiny components
}

TEST(GridDda, ThroughVerticesStepsAllAxesAtOnce) {
  const Grid g(uniform(5, 0, 4), uniform(5, 0, 4), uniform(5, 0, 4));
  GridDda dda(g.planes, g.n, Vec3f(0.0f), Vec3f(1.0f), 0.0f, 4.0f);
  CellSpan s;
  int64_t expect = 0;
  while (dda.next(s)) {
    if (s.tExit == s.tEnter) continue;
    EXPECT_EQ(s.i, expect);
    EXPECT_EQ(s.j, expect);
    EXPECT_EQ(s.k, expect);
    ++expect;
  }
  EXPECT_EQ(expect, 4);
}

}  // namespace
}  // namespace rs
