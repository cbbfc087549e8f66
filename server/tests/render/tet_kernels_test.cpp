// The SIMD tet ray tracer (skd-tree, barycentric test, neighbour walk) against the
// double-precision reference (render/reference/reference_tets.cpp), every mode and feature,
// and the hard cases of a tet mesh: rays through shared vertices and edges and along faces,
// the camera inside the mesh, slivers, inverted tets, non-convex meshes, deformation.
//
// Stated tolerances (fast float path vs reference; depth in mean-edge units):
//   surfaces (opaque, iso, semi iso): hit mismatch <= 0.3 % of pixels, depth p99.9 <= 1e-4,
//     colour PSNR >= 40 dB (features with one-pixel lines: >= 30 dB, lines end a pixel
//     apart where float and double footprints differ);
//   volume: colour PSNR >= 40 dB (midpoint sub-steps and the 1024-entry table vs the exact
//     transfer function at 1/256 steps), hit mismatch <= 0.3 %;
//   MIP, x-ray: no hit mismatch beyond 0.3 %, value / colour PSNR >= 45 dB;
//   lost rays (cracks) in volume modes on convex meshes: exactly 0.
#include <gtest/gtest.h>

#include <map>
#include <random>

#include "accel/tet/tet_accel.h"
#include "data/source.h"
#include "render/kernels/tet/tet_kernels.h"
#include "render/reference/reference_tets.h"
#include "render/render_test_util.h"
#include "test_util.h"

namespace rs {
namespace {

std::shared_ptr<const TetMesh> tetcube(int q) {
  static std::map<int, std::shared_ptr<const TetMesh>> cache;
  auto& m = cache[q];
  if (!m) m = openData("gen:tetcube:" + std::to_string(q)).mesh;
  return m;
}

// The tetcube with a second field "wave" and two regions (x < 0.5: 0, else 1).
std::shared_ptr<const TetMesh> featureMesh() {
  static std::shared_ptr<const TetMesh> mesh = [] {
    auto m = std::make_shared<TetMesh>(*tetcube(3));
    MeshField wave{"wave", std::vector<float>(m->points.size())};
    for (size_t p = 0; p < m->points.size(); ++p) {
      const Vec3d& v = m->points[p];
      wave.values[p] = float(std::sin(4.0 * v.x) * std::cos(3.0 * v.y) + v.z);
    }
    m->fields.push_back(std::move(wave));
    m->regions.resize(m->tets.size());
    for (size_t t = 0; t < m->tets.size(); ++t) {
      Vec3d c(0.0);
      for (int32_t v : m->tets[t]) c += m->points[size_t(v)] / 4.0;
      m->regions[t] = c.x < 0.5 ? 0 : 1;
    }
    return std::shared_ptr<const TetMesh>(std::move(m));
  }();
  return mesh;
}

ObjectDesc tetObject(RenderMode mode, double iso = 0.9) {
  ObjectDesc o;
  o.data = "mesh";
  o.mode = mode;
  o.iso.value = iso;
  return o;
}

Camera orbit(double azimuth, double elevation, double distance = 2.6, int size = 96, bool parallel = false) {
  const Vec3d target(0.5);
  const Vec3d eye = target + distance * Vec3d(std::cos(elevation) * std::cos(azimuth),
                                              std::cos(elevation) * std::sin(azimuth), std::sin(elevation));
  if (parallel) return Camera::lookAtParallel(eye, target, Vec3d(0, 0, 1), 1.9, 0.05, 3.0 * distance, size, size);
  return Camera::lookAt(eye, target, Vec3d(0, 0, 1), 40.0, 0.05, 3.0 * distance, size, size);
}

struct Result {
  Frame fast, reference;
  FrameError error;
};

std::vector<Light> lights() {
  Light head;
  Light sun;
  sun.type = Light::Type::kDirectional;
  sun.direction = Vec3d(-1.0, -0.3, -0.35);
  sun.intensity = 0.6;
  return {head, sun};
}

Result renderTets(std::shared_ptr<const TetMesh> mesh, const ObjectDesc& desc, const Camera& cam,
                  std::shared_ptr<const TetAccel> accel = nullptr, const float* farBound = nullptr) {
  const std::vector<Light> ls = lights();
  std::unique_ptr<ObjectRenderer> fast = accel ? makeTetRenderer(mesh, desc, ls, accel)
                                               : makeTetRenderer(mesh, desc, ls, test::accelCache());
  const auto ref = makeReferenceTets(mesh, desc, ls);
  RenderOptions options;
  options.tileSize = 16;
  options.farBound = farBound;
  Result r{renderFrame({fast.get()}, cam, options), renderReference({ref.get()}, cam, farBound), {}};
  const ValueRange range = mesh->field(desc.field).range();
  const double edge = std::cbrt(mesh->bounds().size().x * mesh->bounds().size().y * mesh->bounds().size().z / double(mesh->tets.size())) * 1.5;
  r.error = compareFrames(r.fast, r.reference, cam, edge, std::max(1e-30, double(range.max - range.min)));
  return r;
}

size_t hits(const Frame& f) {
  size_t n = 0;
  for (size_t i = 0; i < f.pixelCount(); ++i) n += f.hit(i);
  return n;
}

void expectSurface(const Result& r, const std::string& what, double psnr = 40.0) {
  const FrameError& e = r.error;
  EXPECT_LE(e.hitMismatchFrac, 0.003) << what << " " << e.toJson();
  EXPECT_LE(e.depthErrP999, 1e-4) << what << " " << e.toJson();
  EXPECT_GE(e.psnrDb, psnr) << what << " " << e.toJson();
  EXPECT_GT(hits(r.reference), r.reference.pixelCount() / 50) << what << ": nothing in view";
}

void expectVolumetric(const Result& r, const std::string& what, double psnr) {
  const FrameError& e = r.error;
  EXPECT_LE(e.hitMismatchFrac, 0.003) << what << " " << e.toJson();
  EXPECT_GE(e.psnrDb, psnr) << what << " " << e.toJson();
  EXPECT_EQ(r.fast.stats.lostRays, 0u) << what;
  EXPECT_GT(hits(r.reference), r.reference.pixelCount() / 50) << what << ": nothing in view";
}

struct ModeCase {
  RenderMode mode;
  double iso;
};

TEST(TetKernels, EveryModeMatchesTheReference) {
  const ModeCase cases[] = {{RenderMode::kOpaque, 0.0},       {RenderMode::kIso, 0.9},
                            {RenderMode::kSemiIsoAbove, 1.2}, {RenderMode::kSemiIsoBelow, 0.8},
                            {RenderMode::kVolume, 0.0},       {RenderMode::kMip, 0.0},
                            {RenderMode::kXray, 0.0}};
  const Camera cams[] = {orbit(0.4, 0.5), orbit(2.3, -0.6, 2.2), orbit(4.0, 0.2, 3.0, 80, true)};
  for (const ModeCase& c : cases)
    for (size_t k = 0; k < std::size(cams); ++k) {
      const std::string what = std::string(renderModeName(c.mode)) + " camera " + std::to_string(k);
      const Result r = renderTets(tetcube(3), tetObject(c.mode, c.iso), cams[k]);
      if (isSemiTransparent(c.mode)) expectVolumetric(r, what, c.mode == RenderMode::kVolume ? 40.0 : 45.0);
      else expectSurface(r, what);
    }
}

// A crossing on a face shared by two tets must be found in one of them although each
// rounds its own barycentrics: no pinholes in the iso surface of a fine mesh.
TEST(TetKernels, IsoSurfaceHasNoPinholes) {
  const Camera cam = Camera::lookAt(Vec3d(0.5, 0.5, 2.23), Vec3d(0.5), Vec3d(0, 1, 0), 45.0, 0.05, 6.0, 256, 256);
  const Result r = renderTets(tetcube(6), tetObject(RenderMode::kIso, 0.9), cam);
  // The slack that closes the pinholes lets a few grazing rays touch the surface (a
  // depth error of up to a third of a tet at ~0.05 % of the pixels): p99.9 below 1e-3.
  EXPECT_LE(r.error.hitMismatchFrac, 0.003) << r.error.toJson();
  EXPECT_LE(r.error.depthErrP99, 1e-4) << r.error.toJson();
  EXPECT_LE(r.error.depthErrP999, 1e-3) << r.error.toJson();
  size_t pinholes = 0;
  const int w = cam.width();
  for (int y = 1; y + 1 < cam.height(); ++y)
    for (int x = 1; x + 1 < w; ++x) {
      if (r.fast.hit(size_t(y * w + x))) continue;
      bool around = true;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx)
          if (dx || dy) around = around && r.fast.hit(size_t((y + dy) * w + x + dx));
      pinholes += around && r.reference.hit(size_t(y * w + x));
    }
  EXPECT_EQ(pinholes, 0u);
}

TEST(TetKernels, PacketWidthsAgree) {
  for (RenderMode mode : {RenderMode::kIso, RenderMode::kVolume}) {
    Frame frames[3];
    int k = 0;
    for (int w : {1, 4, 8}) {
      ObjectDesc d = tetObject(mode);
      d.packet = w;
      frames[k++] = renderTets(tetcube(3), d, orbit(1.0, 0.3)).fast;
    }
    for (int i = 1; i < 3; ++i) {
      const FrameError e = compareFrames(frames[i], frames[0], orbit(1.0, 0.3), 0.1);
      EXPECT_EQ(e.hitMismatchFrac, 0.0) << renderModeName(mode) << " " << e.toJson();
      EXPECT_GE(e.psnrDb, 60.0) << renderModeName(mode) << " " << e.toJson();
    }
  }
}

// Rays exactly through the shared vertices and edges of the tetcube (parallel rays on the
// vertex lattice, along the main diagonal and along face planes): no ray is lost between
// tets, and the x-ray of the constant field 1 is exactly the chord through the cube.
TEST(TetKernels, WatertightThroughVerticesEdgesAndFaces) {
  auto mesh = std::make_shared<TetMesh>(*tetcube(3));
  for (float& v : mesh->fields[0].values) v = 1.0f;
  ObjectDesc d = tetObject(RenderMode::kXray);
  d.windowLo = 0.0;
  d.windowHi = 1.0;
  d.volume.transferFunction.unitDistance = 1.0;
  // 8 sub-cubes per axis. Parallel views whose pixel centres lie on the vertex lattice
  // (rays along shared edges the whole way), halfway between (through face diagonals), on
  // quarters; along the main diagonal through shared vertices; from inside along an edge.
  const Camera cams[] = {
      Camera::lookAtParallel(Vec3d(0.5, 0.5, 3.0), Vec3d(0.5), Vec3d(0, 1, 0), 15.0 / 16.0, 0.1, 6.0, 15, 15),
      Camera::lookAtParallel(Vec3d(0.5, 0.5, 3.0), Vec3d(0.5), Vec3d(0, 1, 0), 1.0, 0.1, 6.0, 16, 16),
      Camera::lookAtParallel(Vec3d(0.5, 3.0, 0.5), Vec3d(0.5), Vec3d(0, 0, 1), 63.0 / 64.0, 0.1, 6.0, 63, 63),
      Camera::lookAtParallel(Vec3d(2.5), Vec3d(0.5), Vec3d(0, 0, 1), 1.0, 0.1, 8.0, 61, 61),
      Camera::lookAt(Vec3d(-1.0, 0.5, 0.5), Vec3d(0.5), Vec3d(0, 0, 1), 50.0, 0.1, 6.0, 63, 63),
      Camera::lookAt(Vec3d(0.5, 0.25, 0.375), Vec3d(1.0, 0.25, 0.375), Vec3d(0, 0, 1), 60.0, 0.01, 6.0, 49, 49),
  };
  for (size_t k = 0; k < std::size(cams); ++k) {
    const Camera& cam = cams[k];
    for (int w : {1, 8}) {
      d.packet = w;
      const Result r = renderTets(mesh, d, cam);
      EXPECT_EQ(r.fast.stats.lostRays, 0u) << "camera " << k << " packet " << w;
      size_t checked = 0;
      for (int y = 0; y < cam.height(); ++y)
        for (int x = 0; x < cam.width(); ++x) {
          const Ray3d ray = cam.ray(x, y);
          double t0 = cam.zNear(), t1 = cam.zFar();
          const size_t i = size_t(y) * size_t(cam.width()) + size_t(x);
          if (!clipRayToBox(ray.origin, ray.dir, Box3d{Vec3d(0), Vec3d(1)}, t0, t1)) continue;
          const double chord = (t1 - t0) * glm::length(ray.dir);
          if (chord < 1e-3) continue;  // grazing the box: either side of a face
          const double expect = 1.0 - std::exp(-chord);
          ASSERT_NEAR(r.fast.rgba[i * 4 + 3] / 255.0, expect, 1.5 / 255.0)
              << "camera " << k << " packet " << w << " pixel " << x << "," << y;
          ++checked;
        }
      EXPECT_GT(checked, size_t(cam.width() * cam.height() / 5)) << "camera " << k;
    }
  }
}

TEST(TetKernels, CameraInsideTheMeshShowsTheNearCut) {
  const Camera inside = Camera::lookAt(Vec3d(0.45, 0.52, 0.48), Vec3d(0.9, 0.7, 0.6), Vec3d(0, 0, 1), 70.0, 0.02,
                                       5.0, 64, 64);
  for (RenderMode mode : {RenderMode::kOpaque, RenderMode::kSemiIsoAbove, RenderMode::kIso, RenderMode::kVolume,
                          RenderMode::kMip, RenderMode::kXray}) {
    const Result r = renderTets(tetcube(3), tetObject(mode, 1.1), inside);
    const std::string what = std::string("inside ") + renderModeName(mode);
    if (isSemiTransparent(mode)) expectVolumetric(r, what, mode == RenderMode::kVolume ? 40.0 : 45.0);
    else expectSurface(r, what);
  }
  // Opaque from inside: every pixel is the near plane (depth = zNear).
  const Result r = renderTets(tetcube(3), tetObject(RenderMode::kOpaque), inside);
  for (size_t i = 0; i < r.fast.pixelCount(); ++i) ASSERT_NEAR(r.fast.depth[i], 0.02, 1e-5) << i;
}

TEST(TetKernels, ClipBoxAndMeshClip) {
  ObjectDesc d = tetObject(RenderMode::kOpaque);
  d.clipBox = Box3d{Vec3d(0.1, 0.2, -1.0), Vec3d(0.77, 1.5, 0.61)};
  expectSurface(renderTets(tetcube(3), d, orbit(0.4, 0.5)), "clip box opaque");
  d.mode = RenderMode::kIso;
  expectSurface(renderTets(tetcube(3), d, orbit(0.4, 0.5)), "clip box iso");
  d.mode = RenderMode::kVolume;
  expectVolumetric(renderTets(tetcube(3), d, orbit(0.4, 0.5)), "clip box volume", 40.0);
  // Whole tets: a box keeps the tets entirely inside it.
  d.mode = RenderMode::kOpaque;
  d.tet.meshClip = true;
  const Result mc = renderTets(tetcube(3), d, orbit(0.4, 0.5));
  expectSurface(mc, "mesh clip opaque");
  d.tet.meshClip = false;
  // A clip box of zero thickness keeps intervals of zero length: nothing is drawn.
  d.clipBox = Box3d{Vec3d(0.3, 0.0, 0.0), Vec3d(0.3, 1.0, 1.0)};
  const Result thin = renderTets(tetcube(3), d, orbit(0.4, 0.5));
  EXPECT_EQ(hits(thin.fast), 0u);
  EXPECT_EQ(hits(thin.reference), 0u);
}

TEST(TetKernels, FeaturesMatchTheReference) {
  const auto mesh = featureMesh();
  ObjectDesc d = tetObject(RenderMode::kIso, 1.0);
  d.tet.colorField = "wave";
  expectSurface(renderTets(mesh, d, orbit(0.4, 0.5)), "iso coloured by wave");
  d.tet.isoLines = 8;
  expectSurface(renderTets(mesh, d, orbit(0.4, 0.5)), "iso lines of wave", 30.0);
  d = tetObject(RenderMode::kOpaque);
  d.tet.meshEdges = true;
  expectSurface(renderTets(mesh, d, orbit(0.4, 0.5)), "mesh edges", 30.0);
  // Shadows: the wavy iso surface of "wave" under a low sun shadows itself.
  d = tetObject(RenderMode::kIso, 0.6);
  d.field = "wave";
  d.shadows = true;
  const Camera above = orbit(0.3, 1.1, 2.4);
  const Result a = renderTets(mesh, d, above);
  expectSurface(a, "shadows");
  ObjectDesc lit = d;
  lit.shadows = false;
  const Result b = renderTets(mesh, lit, above);
  size_t darker = 0;
  for (size_t i = 0; i < a.fast.pixelCount(); ++i) darker += a.fast.rgba[i * 4] + 8 < b.fast.rgba[i * 4];
  EXPECT_GT(darker, a.fast.pixelCount() / 50) << "the shadows darken nothing";
}

TEST(TetKernels, RegionsToggleWithoutRebuild) {
  const auto mesh = featureMesh();
  ObjectDesc d = tetObject(RenderMode::kOpaque);
  const auto accel = tetAccelFor(mesh, "", test::accelCache());
  const uint64_t builds = accel->stats().buildSeconds > 0 ? 1 : 0;
  (void)builds;
  for (std::vector<int64_t> labels : {std::vector<int64_t>{0}, std::vector<int64_t>{1}, std::vector<int64_t>{0, 1}}) {
    d.labels = labels;
    const Result r = renderTets(mesh, d, orbit(0.4, 0.5), accel);
    expectSurface(r, "regions opaque " + std::to_string(labels.size()));
    d.mode = RenderMode::kVolume;
    expectVolumetric(renderTets(mesh, d, orbit(0.4, 0.5), accel), "regions volume", 40.0);
    d.mode = RenderMode::kOpaque;
  }
  // The shared tree is the same object before and after (the importance bits are per renderer).
  EXPECT_EQ(tetAccelFor(mesh, "", test::accelCache()).get(), accel.get());
  // Region 1 alone draws nothing left of x = 0.5 (seen from -y, x maps to the image).
  d.labels = {1};
  const Camera front = Camera::lookAtParallel(Vec3d(0.5, -2.0, 0.5), Vec3d(0.5), Vec3d(0, 0, 1), 0.6, 0.1, 6, 48, 48);
  const Result r = renderTets(mesh, d, front, accel);
  for (int y = 4; y < 44; ++y) {
    EXPECT_FALSE(r.fast.hit(size_t(y * 48 + 10))) << y;
    EXPECT_TRUE(r.fast.hit(size_t(y * 48 + 38))) << y;
  }
  ObjectDesc bad = d;
  bad.labels = {0};
  EXPECT_NE(test::errorOf([&] { makeTetRenderer(tetcube(2), bad, {}, test::accelCache()); }).find("region"),
            std::string::npos);
}

// A non-convex mesh (the tetcube with a slab of tets removed): rays enter, leave and
// enter again; volume modes add both parts (re-entry passes), surfaces see the inner walls.
TEST(TetKernels, NonConvexMeshWithSeveralEntries) {
  auto mesh = std::make_shared<TetMesh>(*tetcube(3));
  std::vector<std::array<int32_t, 4>> kept;
  for (const auto& t : mesh->tets) {
    Vec3d c(0.0);
    for (int32_t v : t) c += mesh->points[size_t(v)] / 4.0;
    if (!(c.x > 0.35 && c.x < 0.65 && c.z > 0.2)) kept.push_back(t);
  }
  mesh->tets = kept;
  mesh->buildNeighbors();
  mesh->validate();
  const Camera side = orbit(0.05, 0.15, 2.6);
  for (RenderMode mode : {RenderMode::kOpaque, RenderMode::kIso, RenderMode::kVolume, RenderMode::kMip,
                          RenderMode::kXray}) {
    const Result r = renderTets(mesh, tetObject(mode, 0.9), side);
    const std::string what = std::string("non-convex ") + renderModeName(mode);
    if (isSemiTransparent(mode)) expectVolumetric(r, what, mode == RenderMode::kVolume ? 40.0 : 45.0);
    else expectSurface(r, what);
  }
}

// A jittered lattice with every third tet stored inverted (two vertices swapped): the
// records orient every tet.
TEST(TetKernels, JitteredAndInvertedTets) {
  auto mesh = std::make_shared<TetMesh>(*tetcube(3));
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-0.1, 0.1);  // small enough that no tet folds over
  const double h = 1.0 / 8.0;
  for (auto& p : mesh->points)
    for (int a = 0; a < 3; ++a)
      if (p[a] > 0.0 && p[a] < 1.0) p[a] += u(rng) * h;  // the boundary stays a cube
  for (size_t t = 0; t < mesh->tets.size(); t += 3) std::swap(mesh->tets[t][0], mesh->tets[t][1]);
  mesh->buildNeighbors();
  for (RenderMode mode : {RenderMode::kOpaque, RenderMode::kIso, RenderMode::kVolume, RenderMode::kXray}) {
    const Result r = renderTets(mesh, tetObject(mode, 0.9), orbit(0.7, 0.4));
    const std::string what = std::string("jittered ") + renderModeName(mode);
    if (isSemiTransparent(mode)) expectVolumetric(r, what, mode == RenderMode::kVolume ? 40.0 : 45.0);
    else expectSurface(r, what);
  }
}

// Slivers: the lattice plane z = 1/2 of tetcube:2 moved to 1/4 + eps, so a layer of tets
// eps thick (volume eps / 0.25 of their neighbours') lies inside the mesh. eps = 1e-4:
// walked through; 1e-7 and 1e-12: too thin for float records (flat: never hit, stepped
// over by a re-entry search).
// The x-ray of the constant field 1 is the chord through the cube either way.
TEST(TetKernels, SliversInsideTheMesh) {
  for (double eps : {1e-4, 1e-7, 1e-12}) {
    auto mesh = std::make_shared<TetMesh>(*tetcube(2));
    for (auto& p : mesh->points)
      if (p.z == 0.5) p.z = 0.25 + eps;
    for (float& v : mesh->fields[0].values) v = 1.0f;
    ObjectDesc d = tetObject(RenderMode::kXray);
    d.windowLo = 0.0;
    d.windowHi = 1.0;
    d.volume.transferFunction.unitDistance = 1.0;
    const Camera cam = orbit(0.5, 0.6, 2.6, 64);
    for (int w : {1, 8}) {
      d.packet = w;
      const Result r = renderTets(mesh, d, cam);
      EXPECT_EQ(r.fast.stats.lostRays, 0u) << eps << " packet " << w;
      size_t bad = 0, checked = 0;
      for (int y = 0; y < cam.height(); ++y)
        for (int x = 0; x < cam.width(); ++x) {
          const Ray3d ray = cam.ray(x, y);
          double t0 = cam.zNear(), t1 = cam.zFar();
          if (!clipRayToBox(ray.origin, ray.dir, Box3d{Vec3d(0), Vec3d(1)}, t0, t1)) continue;
          const double chord = (t1 - t0) * glm::length(ray.dir);
          if (chord < 1e-3) continue;
          const size_t i = size_t(y) * size_t(cam.width()) + size_t(x);
          bad += std::abs(r.fast.rgba[i * 4 + 3] / 255.0 - (1.0 - std::exp(-chord))) > 1.5 / 255.0;
          ++checked;
        }
      EXPECT_EQ(bad, 0u) << "eps " << eps << " packet " << w << ": of " << checked;
      EXPECT_GT(checked, 1000u);
      d.mode = RenderMode::kOpaque;
      expectSurface(renderTets(mesh, d, cam), "sliver opaque");
      d.mode = RenderMode::kXray;
    }
  }
}

TEST(TetKernels, DeformationUpdatesTreeAndRecords) {
  auto mesh = std::make_shared<TetMesh>(*tetcube(3));
  auto accel = std::make_shared<TetAccel>(TetAccel::build(*mesh, mesh->fields[0], mesh->bounds().center()));
  // A large twist and bend.
  std::vector<Vec3d> moved = mesh->points;
  for (auto& p : moved) {
    const double a = 0.8 * p.z;
    const Vec3d q = p - Vec3d(0.5, 0.5, 0.0);
    p = Vec3d(0.5 + q.x * std::cos(a) - q.y * std::sin(a), 0.5 + q.x * std::sin(a) + q.y * std::cos(a),
              p.z + 0.2 * std::sin(3.0 * p.x));
  }
  const double seconds = accel->deform(*mesh, moved);
  EXPECT_GE(seconds, 0.0);
  auto deformed = std::make_shared<TetMesh>(*mesh);
  deformed->points = moved;
  for (RenderMode mode : {RenderMode::kOpaque, RenderMode::kIso, RenderMode::kVolume, RenderMode::kMip}) {
    const Result r = renderTets(deformed, tetObject(mode, 0.9), orbit(0.9, 0.4, 3.0), accel);
    const std::string what = std::string("deformed ") + renderModeName(mode);
    if (isSemiTransparent(mode)) expectVolumetric(r, what, mode == RenderMode::kVolume ? 40.0 : 45.0);
    else expectSurface(r, what);
  }
}

TEST(TetKernels, FarBoundCutsVolumeRays) {
  const Camera cam = orbit(0.4, 0.5);
  std::vector<float> bound(size_t(cam.width() * cam.height()), 2.3f);
  for (RenderMode mode : {RenderMode::kVolume, RenderMode::kXray, RenderMode::kMip}) {
    const Result r = renderTets(tetcube(3), tetObject(mode), cam, nullptr, bound.data());
    expectVolumetric(r, std::string("bounded ") + renderModeName(mode), mode == RenderMode::kVolume ? 40.0 : 45.0);
  }
}

TEST(TetKernels, BadOptionsAreClearErrors) {
  ObjectDesc d = tetObject(RenderMode::kIso);
  d.tet.colorField = "nope";
  EXPECT_NE(test::errorOf([&] { makeTetRenderer(tetcube(2), d, {}, test::accelCache()); }).find("nope"),
            std::string::npos);
  d = tetObject(RenderMode::kIso);
  d.packet = 3;
  EXPECT_NE(test::errorOf([&] { makeTetRenderer(tetcube(2), d, {}, test::accelCache()); }).find("packet"),
            std::string::npos);
}

}  // namespace
}  // namespace rs
