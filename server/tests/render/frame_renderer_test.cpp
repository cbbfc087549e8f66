// Tiles, bounding viewports and the per-pixel depth merge of several objects.
#include "render/frame_renderer.h"

#include <gtest/gtest.h>

#include <set>

#include "render/render_test_util.h"
#include "util/error.h"

namespace rs {
namespace {

using test::object;

Camera sideCamera(int size = 96) {
  // Looks along the line between the two objects' centres, so they overlap on screen.
  return Camera::lookAt(Vec3d(4.0, 3.3, 4.6), Vec3d(0.4, 0.4, 0.4), Vec3d(0, 0, 1), 40, 0.5, 20, size, size);
}

TEST(FrameRenderer, TwoVolumesMergeByDepth) {
  SceneDesc desc;
  desc.objects = {object("gen:sphere:25", RenderMode::kIso, 0.6),
                  object("gen:sphere:25:origin=0.8", RenderMode::kIso, 0.7)};
  const Camera cam = sideCamera();
  const auto both = test::renderBoth(desc, cam);
  EXPECT_LE(both.error.hitMismatchFrac, 0.002) << both.error.toJson();
  EXPECT_LE(both.error.depthErrP999, 1e-3) << both.error.toJson();
  EXPECT_GE(both.error.psnrDb, 40.0) << both.error.toJson();

  // Merged depth is the nearer of the two objects' own depths, pixel by pixel.
  SceneDesc a = desc, b = desc;
  a.objects = {desc.objects[0]};
  b.objects = {desc.objects[1]};
  const auto ra = test::renderBoth(a, cam), rb = test::renderBoth(b, cam);
  size_t overlap = 0;
  for (size_t i = 0; i < both.fast.pixelCount(); ++i) {
    EXPECT_EQ(both.fast.depth[i], std::min(ra.fast.depth[i], rb.fast.depth[i])) << i;
    overlap += ra.fast.hit(i) && rb.fast.hit(i);
  }
  EXPECT_GT(overlap, 100u) << "the objects must overlap on screen for this test";
}

TEST(FrameRenderer, MipOverIsoComposites) {
  SceneDesc desc;
  desc.objects = {object("gen:sphere:25", RenderMode::kIso, 0.5),
                  object("gen:marschner-lobb:25:origin=0.8", RenderMode::kMip)};
  const auto r = test::renderBoth(desc, sideCamera());
  EXPECT_LE(r.error.hitMismatchFrac, 0.002) << r.error.toJson();
  EXPECT_GE(r.error.psnrDb, 35.0) << r.error.toJson();
}

TEST(FrameRenderer, SemiTransparentRaysStopAtTheNearestOpaqueDepth) {
  // A MIP volume behind an opaque sphere on the line of sight: where the sphere covers a
  // pixel the MIP rays end at the sphere, so the pixel is the sphere's alone.
  SceneDesc desc;
  desc.objects = {object("gen:sphere:25:origin=-1", RenderMode::kIso, 0.9),
                  object("gen:marschner-lobb:25:origin=-2.5", RenderMode::kMip)};
  const Camera cam = Camera::lookAt(Vec3d(3, 3, 3), Vec3d(-2.5), Vec3d(0, 0, 1), 45, 0.5, 30, 64, 64);
  const auto both = test::renderBoth(desc, cam);
  SceneDesc sphereOnly = desc, mipOnly = desc;
  sphereOnly.objects = {desc.objects[0]};
  mipOnly.objects = {desc.objects[1]};
  const auto rs = test::renderBoth(sphereOnly, cam), rm = test::renderBoth(mipOnly, cam);
  size_t covered = 0, mipBehind = 0;
  for (size_t i = 0; i < both.fast.pixelCount(); ++i) {
    if (!rs.fast.hit(i)) continue;
    ++covered;
    mipBehind += rm.fast.hit(i);
    for (int c = 0; c < 4; ++c) EXPECT_EQ(both.fast.rgba[i * 4 + size_t(c)], rs.fast.rgba[i * 4 + size_t(c)]);
    for (int c = 0; c < 4; ++c) EXPECT_EQ(both.reference.rgba[i * 4 + size_t(c)], rs.reference.rgba[i * 4 + size_t(c)]);
  }
  EXPECT_GT(covered, 200u);
  EXPECT_GT(mipBehind, 100u) << "the MIP volume must be behind the sphere on screen";
  EXPECT_GE(both.error.psnrDb, 40.0) << both.error.toJson();
}

TEST(FrameRenderer, ClientFarBoundCutsEveryObject) {
  // The implicit merge across the network: a client's local geometry (here a slanted
  // plane of linear depth across the image, with a hole of no bound) bounds all rays.
  SceneDesc desc;
  desc.objects = {object("gen:sphere:25:origin=-1", RenderMode::kIso, 0.9),
                  object("gen:marschner-lobb:25:origin=-2.5", RenderMode::kMip)};
  const Camera cam = Camera::lookAt(Vec3d(3, 3, 3), Vec3d(-2.5), Vec3d(0, 0, 1), 45, 0.5, 30, 64, 64);
  const auto open = test::renderBoth(desc, cam);
  float tMin = kInfF, tMax = 0;
  for (float t : open.fast.depth)
    if (t < kInfF) tMin = std::min(tMin, t), tMax = std::max(tMax, t);
  std::vector<float> bound(size_t(64 * 64));
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 64; ++x)
      bound[size_t(y * 64 + x)] = (x > 24 && x < 36) ? kInfF : tMin + 0.6f * (tMax - tMin) * float(x + y) / 126.0f;
  const auto cut = test::renderBoth(desc, cam, 16, bound.data());
  EXPECT_LE(cut.error.hitMismatchFrac, 0.003) << cut.error.toJson();
  EXPECT_GE(cut.error.psnrDb, 38.0) << cut.error.toJson();
  size_t changed = 0, kept = 0;
  for (size_t i = 0; i < cut.fast.pixelCount(); ++i) {
    if (cut.fast.hit(i)) {
      EXPECT_LE(cut.fast.depth[i], bound[i]) << i;
    }
    if (bound[i] == kInfF) {  // no bound: as without one
      for (int c = 0; c < 4; ++c) EXPECT_EQ(cut.fast.rgba[i * 4 + size_t(c)], open.fast.rgba[i * 4 + size_t(c)]);
      ++kept;
    } else {
      changed += cut.fast.rgba[i * 4 + 3] != open.fast.rgba[i * 4 + 3] || cut.fast.depth[i] != open.fast.depth[i];
    }
  }
  EXPECT_GT(kept, 500u);
  EXPECT_GT(changed, 60u) << "the bound must cut part of the image";
}

TEST(FrameRenderer, ImageDoesNotDependOnTileSize) {
  DataCache cache;
  SceneDesc desc;
  desc.objects = {object("gen:marschner-lobb:25", RenderMode::kIso, 0.5)};
  BuiltScene scene = loadScene(desc, cache);
  makeRenderers(scene, test::accelCache());
  const Camera cam = Camera::lookAt(Vec3d(3, 1, 2), Vec3d(0), Vec3d(0, 0, 1), 45, 0.5, 10, 101, 67);
  RenderOptions o;
  o.tileSize = 16;
  const Frame ref = renderFrame(scene.objects(), cam, o);
  for (int ts : {4, 7, 33, 128}) {
    o.tileSize = ts;
    const Frame f = renderFrame(scene.objects(), cam, o);
    EXPECT_EQ(f.rgba, ref.rgba) << ts;
    EXPECT_EQ(f.depth, ref.depth) << ts;
    EXPECT_EQ(f.stats.rays, ref.stats.rays) << ts;
  }
}

TEST(FrameRenderer, TilesOutsideTheBoundingViewportAreSkipped) {
  DataCache cache;
  SceneDesc desc;
  desc.objects = {object("gen:sphere:17", RenderMode::kIso, 0.9)};
  BuiltScene scene = loadScene(desc, cache);
  makeRenderers(scene, test::accelCache());
  // The unit-ish volume seen small, off-centre.
  const Camera cam = Camera::lookAt(Vec3d(14, 5, 0), Vec3d(0, 0, 0), Vec3d(0, 0, 1), 40, 1, 30, 128, 128);
  RenderOptions o;
  o.tileSize = 16;
  const Frame f = renderFrame(scene.objects(), cam, o);
  EXPECT_LT(f.stats.tilesRendered, f.stats.tilesTotal / 4);
  EXPECT_FALSE(f.stats.boundingViewport.empty());
  // Fewer rays than pixels: only the bounding viewport was traced.
  EXPECT_LT(f.stats.rays, f.pixelCount() / 4);
  const auto r = test::renderBoth(desc, cam);
  EXPECT_EQ(r.error.hitMismatchFrac, 0.0);
}

TEST(FrameRenderer, NothingInViewGivesAnEmptyFrame) {
  DataCache cache;
  SceneDesc desc;
  desc.objects = {object("gen:sphere:9", RenderMode::kIso, 0.5)};
  BuiltScene scene = loadScene(desc, cache);
  makeRenderers(scene, test::accelCache());
  const Camera away = Camera::lookAt(Vec3d(5, 0, 0), Vec3d(10, 0, 0), Vec3d(0, 0, 1), 40, 0.1, 30, 32, 32);
  const Frame f = renderFrame(scene.objects(), away);
  EXPECT_EQ(f.stats.tilesRendered, 0);
  for (size_t i = 0; i < f.pixelCount(); ++i) EXPECT_FALSE(f.hit(i));
}

TEST(FrameRenderer, CentreOutOrderIsAPermutationStartingInTheMiddle) {
  const std::vector<int> order = centreOutTileOrder(7, 5);
  EXPECT_EQ(order.size(), 35u);
  EXPECT_EQ(std::set<int>(order.begin(), order.end()).size(), 35u);
  EXPECT_EQ(order.front(), 2 * 7 + 3);
  const std::vector<int> one = centreOutTileOrder(1, 1);
  EXPECT_EQ(one, std::vector<int>{0});
}

TEST(FrameRenderer, RejectsBadOptions) {
  const Camera cam = Camera::lookAt(Vec3d(5, 0, 0), Vec3d(0), Vec3d(0, 0, 1), 40, 0.1, 30, 8, 8);
  RenderOptions o;
  o.tileSize = 2;
  EXPECT_THROW(renderFrame({}, cam, o), Error);
}

}  // namespace
}  // namespace rs
