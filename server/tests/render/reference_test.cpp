// The reference renderer against analytic truth: it is the oracle, so it is checked
// against exact answers where they exist.
#include "render/reference/reference_renderer.h"

#include <gtest/gtest.h>

#include "data/source.h"
#include "render/render_test_util.h"

namespace rs {
namespace {

TEST(Reference, RampIsoIsAnExactPlane) {
  // ramp along x on [-1, 1]: value (x + 1) / 2, so iso 0.3 is the plane x = -0.4, and
  // trilinear interpolation reproduces it exactly, on a non-uniform grid too.
  for (const char* spec : {"gen:ramp:9x7x5", "gen:ramp:9x7x5:grid=nonuniform"}) {
    const DataSet d = openData(spec);
    ObjectDesc o = test::object(spec, RenderMode::kIso, 0.3);
    const auto obj = makeReferenceObject(d, o, {Light{}});
    const Camera cam = Camera::lookAt(Vec3d(-3, 1.2, 0.7), Vec3d(0), Vec3d(0, 0, 1), 50, 0.1, 10, 48, 48);
    const Frame f = renderReference({obj.get()}, cam);
    size_t hits = 0;
    for (int y = 0; y < 48; ++y)
      for (int x = 0; x < 48; ++x) {
        const Ray3d r = cam.ray(x, y);
        const double t = (-0.4 - r.origin.x) / r.dir.x;
        const Vec3d p = r.origin + t * r.dir;
        const bool inside = std::abs(p.y) <= 1 && std::abs(p.z) <= 1;
        const size_t i = size_t(y * 48 + x);
        if (std::abs(std::abs(p.y) - 1) < 1e-6 || std::abs(std::abs(p.z) - 1) < 1e-6) continue;  // edge
        EXPECT_EQ(f.hit(i), inside) << spec << " " << x << "," << y;
        if (inside && f.hit(i)) {
          EXPECT_NEAR(f.depth[i], t, 1e-6 * t) << spec;
          ++hits;
        }
      }
    EXPECT_GT(hits, 500u);
  }
}

TEST(Reference, MipOfARampIsTheLargestXOnTheRay) {
  const DataSet d = openData("gen:ramp:9");
  const auto obj = makeReferenceObject(d, test::object("gen:ramp:9", RenderMode::kMip), {Light{}});
  const Camera cam = Camera::lookAt(Vec3d(0.5, -3, 0.8), Vec3d(0), Vec3d(0, 0, 1), 40, 0.1, 10, 32, 32);
  const Frame f = renderReference({obj.get()}, cam);
  for (int y = 0; y < 32; ++y)
    for (int x = 0; x < 32; ++x) {
      const Ray3d r = cam.ray(x, y);
      double t0 = cam.zNear(), t1 = cam.zFar();
      const size_t i = size_t(y * 32 + x);
      if (!clipRayToBox(r.origin, r.dir, Box3d{Vec3d(-1), Vec3d(1)}, t0, t1)) {
        EXPECT_TRUE(std::isnan(f.value[i]));
        continue;
      }
      const double xmax = std::max(r.origin.x + t0 * r.dir.x, r.origin.x + t1 * r.dir.x);
      EXPECT_NEAR(f.value[i], (xmax + 1) / 2, 1e-6);
    }
}

TEST(Reference, TetCubeOpaqueDepthIsTheBoxEntry) {
  const DataSet d = openData("gen:tetcube:2");
  const auto obj = makeReferenceObject(d, test::object("gen:tetcube:2", RenderMode::kOpaque), {Light{}});
  const Camera cam = Camera::lookAt(Vec3d(2.5, -1.5, 2.0), Vec3d(0.5), Vec3d(0, 0, 1), 40, 0.1, 10, 40, 40);
  const Frame f = renderReference({obj.get()}, cam);
  size_t hits = 0;
  for (int y = 0; y < 40; ++y)
    for (int x = 0; x < 40; ++x) {
      const Ray3d r = cam.ray(x, y);
      double t0 = cam.zNear(), t1 = cam.zFar();
      const bool in = clipRayToBox(r.origin, r.dir, Box3d{Vec3d(0), Vec3d(1)}, t0, t1) && t1 - t0 > 1e-9;
      const size_t i = size_t(y * 40 + x);
      EXPECT_EQ(f.hit(i), in) << x << "," << y;
      if (in && f.hit(i)) {
        EXPECT_NEAR(f.depth[i], t0, 1e-6 * t0);
        ++hits;
      }
    }
  EXPECT_GT(hits, 300u);
}

TEST(Reference, TetIsoOfALinearFieldIsAnExactPlane) {
  // Replace the tetcube's field with x + 2y: linear, so every tet reproduces it exactly.
  DataSet d = openData("gen:tetcube:2");
  auto mesh = std::make_shared<TetMesh>(*d.mesh);
  for (size_t p = 0; p < mesh->points.size(); ++p)
    mesh->fields[0].values[p] = float(mesh->points[p].x + 2.0 * mesh->points[p].y);
  d.mesh = mesh;
  const auto obj = makeReferenceObject(d, test::object("mesh", RenderMode::kIso, 1.25), {Light{}});
  // Oblique to the plane x + 2y = 1.25 (rays along it would never cross it).
  const Camera cam = Camera::lookAt(Vec3d(2.5, 2.2, 2.5), Vec3d(0.5, 0.4, 0.5), Vec3d(0, 0, 1), 30, 0.1, 10, 32, 32);
  const Frame f = renderReference({obj.get()}, cam);
  size_t hits = 0;
  for (int y = 0; y < 32; ++y)
    for (int x = 0; x < 32; ++x) {
      const Ray3d r = cam.ray(x, y);
      // Solve (o + t d) . (1, 2, 0) = 1.25.
      const double t = (1.25 - r.origin.x - 2 * r.origin.y) / (r.dir.x + 2 * r.dir.y);
      const Vec3d p = r.origin + t * r.dir;
      const bool in = p.x > 1e-6 && p.x < 1 - 1e-6 && p.y > 1e-6 && p.y < 1 - 1e-6 && p.z > 1e-6 && p.z < 1 - 1e-6;
      const size_t i = size_t(y * 32 + x);
      if (!in) continue;
      ASSERT_TRUE(f.hit(i)) << x << "," << y;
      EXPECT_NEAR(f.depth[i], t, 1e-5 * t);
      ++hits;
    }
  EXPECT_GT(hits, 100u);
}

}  // namespace
}  // namespace rs
