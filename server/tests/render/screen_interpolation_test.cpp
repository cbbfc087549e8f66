// Thresholded screen interpolation (thesis 5.7.4.2) in the frame renderer: off is the plain
// ray caster, smooth regions interpolate, edges (colour, hit/miss, depth jumps) are cast.
#include <gtest/gtest.h>

#include <cmath>

#include "render/frame_renderer.h"
#include "render/render_test_util.h"
#include "render/scene_json.h"
#include "test_util.h"
#include "util/error.h"

namespace rs {
namespace {

struct Scene {
  BuiltScene built;
  explicit Scene(const SceneDesc& desc) : built(loadScene(desc, cache())) { makeRenderers(built, test::accelCache()); }
  Frame render(const Camera& camera, int threshold, int tileSize = 32) const {
    RenderOptions options;
    options.tileSize = tileSize;
    options.screenInterpolation = threshold;
    return renderFrame(built.objects(), camera, options);
  }
  static DataCache& cache() {
    static DataCache c;
    return c;
  }
};

ObjectDesc iso(const std::string& data, double value) {
  ObjectDesc o;
  o.data = data;
  o.mode = RenderMode::kIso;
  o.iso.value = value;
  o.accel = AccelKind::kAuto;  // the tree kernels in 4x2 packets, as served
  return o;
}

SceneDesc sceneOf(std::vector<ObjectDesc> objects) {
  SceneDesc d;
  d.objects = std::move(objects);
  return d;
}

// A pixel's hit in a frame, as the merge and the metrics see it.
bool hit(const Frame& f, size_t i) { return f.hit(i) && f.rgba[i * 4 + 3] > 0; }

int maxColourDiff(const Frame& a, const Frame& b, size_t i) {
  int m = 0;
  for (size_t c = 0; c < 4; ++c) m = std::max(m, std::abs(int(a.rgba[i * 4 + c]) - int(b.rgba[i * 4 + c])));
  return m;
}

TEST(ScreenInterpolation, OffIsThePlainRayCaster) {
  // An iso sphere with a MIP volume beside it (opaque and semi-transparent passes), tiles
  // not a multiple of the block size.
  ObjectDesc mip;
  mip.data = "gen:marschner-lobb:25:origin=0.8";
  mip.mode = RenderMode::kMip;
  const Scene s(sceneOf({iso("gen:sphere:33", 0.6), mip}));
  const Camera cam = Camera::lookAt(Vec3d(4.0, 3.3, 4.6), Vec3d(0.4), Vec3d(0, 0, 1), 40, 0.5, 20, 90, 70);
  for (int tile : {16, 30}) {
    RenderOptions plain;
    plain.tileSize = tile;
    const Frame a = renderFrame(s.built.objects(), cam, plain), b = s.render(cam, 0, tile);
    EXPECT_EQ(a.rgba, b.rgba);
    EXPECT_EQ(a.depth, b.depth);
    for (size_t i = 0; i < a.pixelCount(); ++i)
      EXPECT_TRUE(a.value[i] == b.value[i] || (std::isnan(a.value[i]) && std::isnan(b.value[i]))) << i;
    EXPECT_EQ(a.stats.rays, b.stats.rays);
    EXPECT_EQ(b.stats.interpolatedPixels, 0u);
  }
  // One object: every pixel is the kernel's own ray, as one rect over the whole image.
  const Scene one(sceneOf({iso("gen:sphere:33", 0.6)}));
  const Frame f = one.render(cam, 0);
  const Frame direct = test::traceRaysFast(*one.built.renderers[0],
                                           RayGen::make(cam, one.built.renderers[0]->localOrigin()), 90, 70);
  EXPECT_EQ(f.rgba, direct.rgba);
  EXPECT_EQ(f.depth, direct.depth);
}

TEST(ScreenInterpolation, SmoothSurfaceAt255IsCloseToTheFullRender) {
  // The sphere fills the view: smooth Phong shading, no silhouette, no depth jump.
  const Scene s(sceneOf({iso("gen:sphere:65", 0.6)}));
  const Camera cam = Camera::lookAt(Vec3d(0.3, 0.2, 1.5), Vec3d(0.0), Vec3d(0, 1, 0), 40, 0.1, 10, 128, 128);
  const Frame full = s.render(cam, 0), fast = s.render(cam, 255);
  const FrameError e = compareFrames(fast, full, cam, 2.0 / 64.0);
  // Tolerance: bilinear over 3 pixels of a smoothly shaded sphere (measured: 58 dB, max 4;
  // depth p99 0.06 cell, the sphere's sagitta over a block where it curves away).
  EXPECT_EQ(e.hitMismatchFrac, 0.0) << e.toJson();
  EXPECT_GE(e.psnrDb, 50.0) << e.toJson();
  EXPECT_LE(e.maxAbs, 8.0) << e.toJson();
  EXPECT_LE(e.depthErrP99, 0.1) << e.toJson();  // cells
  // The saving: a quarter of the rays plus the blocks that failed the test.
  EXPECT_LE(fast.stats.rays, full.stats.rays * 4 / 10) << fast.stats.rays << " of " << full.stats.rays;
  EXPECT_GE(fast.stats.interpolatedPixels, full.pixelCount() / 2);
  EXPECT_GE(fast.stats.rays + fast.stats.interpolatedPixels, full.stats.rays);
}

TEST(ScreenInterpolation, LowThresholdCastsMoreRays) {
  const Scene s(sceneOf({iso("gen:sphere:65", 0.6)}));
  const Camera cam = Camera::lookAt(Vec3d(0.3, 0.2, 1.5), Vec3d(0.0), Vec3d(0, 1, 0), 40, 0.1, 10, 128, 128);
  const Frame full = s.render(cam, 0), t2 = s.render(cam, 2), t16 = s.render(cam, 16), t255 = s.render(cam, 255);
  EXPECT_GE(t2.stats.rays, t16.stats.rays);
  EXPECT_GE(t16.stats.rays, t255.stats.rays);
  const FrameError e2 = compareFrames(t2, full, cam, 1.0), e255 = compareFrames(t255, full, cam, 1.0);
  EXPECT_GE(e2.psnrDb, e255.psnrDb);
  EXPECT_LE(e2.maxAbs, 3.0) << e2.toJson();  // interpolated only where corners differ by < 2
}

TEST(ScreenInterpolation, SilhouetteStaysSharp) {
  // Hit or miss is an edge: blocks across the silhouette are cast, so the sphere's outline
  // (the pixels hit) is exactly the full render's; colour next to it may be interpolated
  // from grazing-angle corners (a few 8-bit levels).
  const Scene s(sceneOf({iso("gen:sphere:65", 0.6)}));
  const int n = 128;
  const Camera cam = Camera::lookAt(Vec3d(0.4, 0.3, 3.2), Vec3d(0.0), Vec3d(0, 1, 0), 35, 0.1, 10, n, n);
  const Frame full = s.render(cam, 0), fast = s.render(cam, 255);
  size_t silhouette = 0;
  for (int y = 1; y + 1 < n; ++y)
    for (int x = 1; x + 1 < n; ++x) {
      const size_t i = size_t(y) * size_t(n) + size_t(x);
      bool edge = false;  // a 3 x 3 neighbourhood with hits and misses in the full render
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) edge |= hit(full, i) != hit(full, size_t(y + dy) * size_t(n) + size_t(x + dx));
      if (!edge) continue;
      ++silhouette;
      EXPECT_EQ(hit(fast, i), hit(full, i)) << x << "," << y;
      EXPECT_LE(maxColourDiff(fast, full, i), 4) << x << "," << y;
    }
  EXPECT_GT(silhouette, 200u);
  EXPECT_EQ(compareFrames(fast, full, cam, 1.0).hitMismatchFrac, 0.0);
  EXPECT_LT(fast.stats.rays, full.stats.rays / 2);
}

TEST(ScreenInterpolation, DepthJumpIsAnEdgeEvenWhereColoursMatch) {
  // One object, flat colour (ambient only: the same colour everywhere): two touching balls,
  // the small one in front of the big one's limb. Only depth tells the occluding edge;
  // every block with a jump in it must be ray cast (then it equals the full render).
  ObjectDesc balls = iso("gen:mask:65", 0.5);
  balls.material.color = Vec3d(0.6, 0.6, 0.6);
  balls.material.ambient = 1.0;
  balls.material.diffuse = 0.0;
  balls.material.specular = 0.0;
  const Scene s(sceneOf({balls}));
  const int n = 128;
  const Camera cam = Camera::lookAt(Vec3d(2.6, 1.4, 0.9), Vec3d(0.15, 0.1, 0.0), Vec3d(0, 0, 1), 40, 0.1, 20, n, n);
  const Frame full = s.render(cam, 0), fast = s.render(cam, 255);
  EXPECT_GT(fast.stats.interpolatedPixels, full.pixelCount() / 4);  // flat colour: most blocks interpolate
  const auto at = [&](int x, int y) { return size_t(y) * size_t(n) + size_t(x); };
  size_t jumpBlocks = 0;
  for (int by = 0; by + 4 <= n; by += 4)
    for (int bx = 0; bx + 4 <= n; bx += 4) {
      // A jump: neighbouring pixels of the block, both hit, 0.3 apart in depth (a pixel is
      // 0.02 wide there: far steeper than any surface the test lets through).
      bool jump = false;
      for (int y = by; y < by + 4; ++y)
        for (int x = bx; x < bx + 4; ++x) {
          if (!hit(full, at(x, y))) continue;
          if (x + 1 < bx + 4 && hit(full, at(x + 1, y)))
            jump |= std::abs(full.depth[at(x + 1, y)] - full.depth[at(x, y)]) > 0.3f;
          if (y + 1 < by + 4 && hit(full, at(x, y + 1)))
            jump |= std::abs(full.depth[at(x, y + 1)] - full.depth[at(x, y)]) > 0.3f;
        }
      if (!jump) continue;
      ++jumpBlocks;
      for (int y = by; y < by + 4; ++y)
        for (int x = bx; x < bx + 4; ++x) EXPECT_EQ(fast.depth[at(x, y)], full.depth[at(x, y)]) << x << "," << y;
    }
  EXPECT_GT(jumpBlocks, 5u) << "the small ball must cover part of the big one";
  float worst = 0.0f;  // nowhere a depth between the two surfaces
  for (size_t i = 0; i < full.pixelCount(); ++i)
    if (hit(full, i) && hit(fast, i)) worst = std::max(worst, std::abs(fast.depth[i] - full.depth[i]));
  EXPECT_LT(worst, 0.1f);
}

TEST(ScreenInterpolation, SemiTransparentOverOpaqueAndTets) {
  // MIP composited over an iso sphere (rays bounded by the opaque depth), and a tet mesh.
  ObjectDesc mip;
  mip.data = "gen:marschner-lobb:33:origin=-2.5";
  mip.mode = RenderMode::kMip;
  const Scene grid(sceneOf({iso("gen:sphere:33:origin=-1", 0.9), mip}));
  const Camera cam = Camera::lookAt(Vec3d(3, 3, 3), Vec3d(-2.5), Vec3d(0, 0, 1), 45, 0.5, 30, 96, 96);
  const Frame full = grid.render(cam, 0), fast = grid.render(cam, 8);
  const FrameError e = compareFrames(fast, full, cam, 1.0);
  EXPECT_LE(e.hitMismatchFrac, 0.01) << e.toJson();
  EXPECT_GE(e.psnrDb, 30.0) << e.toJson();
  EXPECT_LT(fast.stats.rays, full.stats.rays);

  ObjectDesc tets;
  tets.data = "gen:tetcube:3";
  tets.mode = RenderMode::kOpaque;
  const Scene mesh(sceneOf({tets}));
  const Camera tcam = Camera::lookAt(Vec3d(2.2, 1.7, 2.5), Vec3d(0.5), Vec3d(0, 0, 1), 40, 0.1, 10, 96, 96);
  const Frame tfull = mesh.render(tcam, 0), tfast = mesh.render(tcam, 16);
  const FrameError te = compareFrames(tfast, tfull, tcam, 1.0);
  EXPECT_EQ(te.hitMismatchFrac, 0.0) << te.toJson();
  EXPECT_GE(te.psnrDb, 35.0) << te.toJson();
  EXPECT_LT(tfast.stats.rays, tfull.stats.rays);
}

TEST(ScreenInterpolation, TetEdgesAndIsoLinesKeepTheirWidth) {
  // Mesh edges and iso lines are sized by the pixel footprint: the corner rays, 4 pixels
  // apart, must still draw them a pixel wide (not 4), so the lines cover as many pixels as
  // in the full render and no interpolated block is darkened by a widened line.
  for (const bool edges : {true, false}) {
    ObjectDesc tets;
    tets.data = "gen:tetcube:2";
    tets.mode = RenderMode::kOpaque;
    tets.tet.meshEdges = edges;
    tets.tet.isoLines = edges ? 0 : 8;
    const Scene mesh(sceneOf({tets}));
    const Camera cam = Camera::lookAt(Vec3d(2.2, 1.7, 2.5), Vec3d(0.5), Vec3d(0, 0, 1), 40, 0.1, 10, 160, 160);
    const Frame full = mesh.render(cam, 0), fast = mesh.render(cam, 16);
    ASSERT_GT(fast.stats.interpolatedPixels, 0u);
    // Line pixels: much darker than the surface's colour map (lines blend 80 % towards black).
    auto lineCoverage = [](const Frame& f) {
      size_t dark = 0, hits = 0;
      for (size_t i = 0; i < f.pixelCount(); ++i) {
        if (!f.hit(i)) continue;
        ++hits;
        const int sum = int(f.rgba[i * 4]) + int(f.rgba[i * 4 + 1]) + int(f.rgba[i * 4 + 2]);
        dark += sum < 90;
      }
      return double(dark) / double(hits);
    };
    const double a = lineCoverage(full), b = lineCoverage(fast);
    EXPECT_GT(a, 0.02) << (edges ? "edges" : "iso lines");
    EXPECT_NEAR(b / a, 1.0, 0.25) << (edges ? "edges" : "iso lines") << ": line pixels " << b << " vs " << a;
    const FrameError e = compareFrames(fast, full, cam, 1.0);
    EXPECT_EQ(e.hitMismatchFrac, 0.0) << e.toJson();
    EXPECT_GE(e.psnrDb, 30.0) << (edges ? "edges " : "iso lines ") << e.toJson();
  }
}

TEST(ScreenInterpolation, ThresholdIsCheckedAndParsed) {
  const Scene s(sceneOf({iso("gen:sphere:17", 0.6)}));
  const Camera cam = Camera::lookAt(Vec3d(0, 0, 3), Vec3d(0.0), Vec3d(0, 1, 0), 40, 0.1, 10, 16, 16);
  EXPECT_NE(test::errorOf([&] { s.render(cam, 256); }).find("0..255"), std::string::npos);
  EXPECT_NE(test::errorOf([&] { s.render(cam, -1); }).find("0..255"), std::string::npos);

  const nlohmann::json on = nlohmann::json::parse(R"({"objects": [{"data": "gen:sphere:8"}], "screen_interpolation": 16})");
  EXPECT_EQ(parseScene(on, "").screenInterpolation, 16);
  const nlohmann::json off = nlohmann::json::parse(R"({"objects": [{"data": "gen:sphere:8"}]})");
  EXPECT_FALSE(parseScene(off, "").screenInterpolation.has_value());
  const nlohmann::json bad = nlohmann::json::parse(R"({"objects": [{"data": "gen:sphere:8"}], "screen_interpolation": 300})");
  EXPECT_NE(test::errorOf([&] { parseScene(bad, ""); }).find("screen_interpolation"), std::string::npos);
}

}  // namespace
}  // namespace rs
