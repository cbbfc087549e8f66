// Triangle surfaces (issue 18): Embree's packets against the double reference (own BVH and
// Moller-Trumbore), on analytic meshes built here; the hard cases (rays through shared
// edges and vertices, far from the origin, degenerate triangles); clip box, near plane,
// shadows; and a surface merged by depth with a grid in one scene.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "accel/tet/tet_locator.h"
#include "render/kernels/surface/surface_kernels.h"
#include "data/data_cache.h"
#include "render/reference/reference_surface.h"
#include "render_test_util.h"
#include "test_util.h"

namespace rs {
namespace {

// A UV sphere: nu segments in longitude, nv in latitude; field "z" (the height).
std::shared_ptr<TriMesh> uvSphere(const Vec3d& c, double r, int nu, int nv) {
  auto m = std::make_shared<TriMesh>();
  m->source = "sphere";
  m->points.push_back(c + Vec3d(0, 0, r));
  for (int j = 1; j < nv; ++j)
    for (int i = 0; i < nu; ++i) {
      const double th = M_PI * j / nv, ph = 2 * M_PI * i / nu;
      m->points.push_back(c + r * Vec3d(std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph), std::cos(th)));
    }
  m->points.push_back(c + Vec3d(0, 0, -r));
  const int32_t south = int32_t(m->points.size() - 1);
  auto ring = [&](int j, int i) { return int32_t(1 + (j - 1) * nu + (i % nu)); };
  for (int i = 0; i < nu; ++i) m->triangles.push_back({0, ring(1, i), ring(1, i + 1)});
  for (int j = 1; j < nv - 1; ++j)
    for (int i = 0; i < nu; ++i) {
      m->triangles.push_back({ring(j, i), ring(j + 1, i), ring(j + 1, i + 1)});
      m->triangles.push_back({ring(j, i), ring(j + 1, i + 1), ring(j, i + 1)});
    }
  for (int i = 0; i < nu; ++i) m->triangles.push_back({ring(nv - 1, i), south, ring(nv - 1, i + 1)});
  MeshField z{"z", {}};
  for (const Vec3d& p : m->points) z.values.push_back(float(p.z - c.z));
  m->fields.push_back(z);
  m->validate();
  return m;
}

// A square of n x n quads (two triangles each) in the plane z = h over [x0, x0 + size]^2.
void addPlane(TriMesh& m, double x0, double size, double h, int n) {
  const int32_t base = int32_t(m.points.size());
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) m.points.push_back(Vec3d(x0 + size * i / n, x0 + size * j / n, h));
  auto id = [&](int i, int j) { return base + int32_t(j * (n + 1) + i); };
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      m.triangles.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      m.triangles.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  for (MeshField& f : m.fields) f.values.resize(m.points.size(), 0.0f);
}

struct SurfaceRun {
  Frame fast, ref;
  FrameError error;  // depth in scene diagonals
};

SurfaceRun renderSurface(std::shared_ptr<const TriMesh> mesh, const ObjectDesc& desc, const Camera& cam,
                         const std::vector<Light>& lights = {Light{}},
                         std::shared_ptr<const Volume> colorVolume = nullptr) {
  auto fast = makeSurfaceRenderer(mesh, desc, lights, test::accelCache(), colorVolume);
  auto ref = makeReferenceSurface(mesh, desc, lights, colorVolume);
  SurfaceRun r;
  r.fast = renderFrame({fast.get()}, cam);
  r.ref = renderReference({ref.get()}, cam);
  double range = 1.0;
  if (colorVolume) {
    const ValueRange vr = colorVolume->fieldStep(desc.tet.colorField, desc.timeStep).range();
    range = std::max(1e-30, vr.max - vr.min);
  } else if (!mesh->fields.empty()) {
    const ValueRange vr = mesh->field(desc.field).range();
    range = std::max(1e-30, vr.max - vr.min);
  }
  r.error = compareFrames(r.fast, r.ref, cam, mesh->bounds().diagonal(), range);
  return r;
}

ObjectDesc surfaceObject(const std::string& field = "") {
  ObjectDesc o;
  o.mode = RenderMode::kOpaque;
  o.field = field;
  return o;
}

size_t hits(const Frame& f) {
  size_t n = 0;
  for (size_t i = 0; i < f.pixelCount(); ++i) n += f.hit(i);
  return n;
}

// The targets of issue 18: depth p99.9 <= 1e-4 of the scene diagonal; colours equal but
// for rounding (a few pixels at edges between smooth-normal patches may pick the other
// triangle of a shared edge, whose corner normals differ there).
void expectClose(const SurfaceRun& r, double maxMismatch = 1e-4) {
  EXPECT_LE(r.error.hitMismatchFrac, maxMismatch) << r.error.toJson();
  EXPECT_LE(r.error.depthErrP999, 1e-4) << r.error.toJson();
  EXPECT_LE(r.error.depthErrMax, 1e-3) << r.error.toJson();
  EXPECT_GE(r.error.psnrDb, 50.0) << r.error.toJson();
  if (r.error.hitMismatchFrac > maxMismatch || r.error.psnrDb < 50.0) test::printFrameDifferences(r.fast, r.ref);
}

TEST(SurfaceReference, SphereMatchesTheReferenceAndTheAnalyticDepth) {
  auto sphere = uvSphere(Vec3d(0.3, -0.2, 0.1), 1.0, 96, 48);
  const Camera cam = Camera::lookAt(Vec3d(0.5, 0.4, 4.0), Vec3d(0.3, -0.2, 0.1), Vec3d(0, 1, 0), 40.0, 0.1, 20.0, 160, 120);
  for (const std::string field : {"", "z"}) {
    SurfaceRun r = renderSurface(sphere, surfaceObject(field), cam);
    SCOPED_TRACE("field '" + field + "'");
    expectClose(r);
    EXPECT_GT(hits(r.fast), 4000u);
    if (!field.empty()) {
      EXPECT_LE(r.error.valueMaxAbs, 1e-4) << r.error.toJson();
    }
    // The reference against the true sphere: a facet spans pi / 48 in longitude and
    // latitude, so the mesh lies within twice the sagitta r (1 - cos(pi / 96)) of the sphere,
    // 1.07e-3 r; along a ray meeting the sphere at angle theta from its normal, within that
    // over cos(theta).
    size_t checked = 0;
    for (int y = 0; y < cam.height(); ++y)
      for (int x = 0; x < cam.width(); ++x) {
        const size_t i = size_t(y) * size_t(cam.width()) + size_t(x);
        if (!r.ref.hit(i)) continue;
        const Ray3d ray = cam.ray(x, y);
        const Vec3d oc = ray.origin - Vec3d(0.3, -0.2, 0.1);
        const double a = glm::dot(ray.dir, ray.dir), b = glm::dot(oc, ray.dir), c = glm::dot(oc, oc) - 1.0;
        const double disc = b * b - a * c;
        if (disc < 0.05 * a) continue;  // near the silhouette the depth is ill-conditioned
        const double t = (-b - std::sqrt(disc)) / a;
        const double cosTheta = std::sqrt(disc / a);  // r = 1
        const double bound = 2.0 * (1.0 - std::cos(M_PI / 96)) / (cosTheta * std::sqrt(a));
        EXPECT_NEAR(r.ref.depth[i], t, 1.05 * bound) << x << "," << y;
        ++checked;
      }
    EXPECT_GT(checked, 3000u);
  }
}

TEST(SurfaceKernels, PacketWidthsGiveTheSameFrame) {
  auto sphere = uvSphere(Vec3d(0.0), 1.0, 48, 24);
  const Camera cam = Camera::lookAt(Vec3d(1.0, 2.0, 3.0), Vec3d(0.0), Vec3d(0, 0, 1), 45.0, 0.1, 20.0, 97, 61);
  std::vector<Frame> frames;
  for (int packet : {1, 4, 8}) {
    ObjectDesc o = surfaceObject("z");
    o.packet = packet;
    auto r = makeSurfaceRenderer(sphere, o, {Light{}}, test::accelCache());
    EXPECT_NE(r->describe().find("x" + std::to_string(packet)), std::string::npos) << r->describe();
    frames.push_back(renderFrame({r.get()}, cam));
  }
  for (size_t k = 1; k < frames.size(); ++k) {
    const FrameError e = compareFrames(frames[k], frames[0], cam, sphere->bounds().diagonal(), 2.0);
    EXPECT_EQ(e.hitMismatchFrac, 0.0) << e.toJson();
    EXPECT_LE(e.depthErrMax, 1e-6) << e.toJson();
    EXPECT_LE(e.maxAbs, 1.0) << e.toJson();
  }
}

TEST(SurfaceReference, ClipBoxAndNearPlaneCutTheSurfaceOpen) {
  auto sphere = uvSphere(Vec3d(0.0), 1.0, 96, 48);
  const Camera cam = Camera::lookAt(Vec3d(0.0, 0.0, 4.0), Vec3d(0.0), Vec3d(0, 1, 0), 40.0, 0.1, 20.0, 128, 128);
  ObjectDesc o = surfaceObject("z");
  o.clipBox = Box3d{Vec3d(-2.0, -2.0, -2.0), Vec3d(2.0, 2.0, 0.25)};  // the cap towards the camera cut off
  SurfaceRun r = renderSurface(sphere, o, cam);
  expectClose(r);
  // At the centre the ray passes the cut (z = 0.25) and meets the inside of the far side.
  const size_t centre = size_t(64) * 128 + 64;
  ASSERT_TRUE(r.fast.hit(centre));
  EXPECT_NEAR(r.fast.depth[centre], 5.0, 0.01);
  // The near plane inside the sphere: the same, from the camera's side.
  const Camera inside = Camera::lookAt(Vec3d(0.0, 0.0, 4.0), Vec3d(0.0), Vec3d(0, 1, 0), 40.0, 4.2, 20.0, 128, 128);
  SurfaceRun n = renderSurface(sphere, surfaceObject("z"), inside);
  expectClose(n);
  ASSERT_TRUE(n.fast.hit(centre));
  EXPECT_NEAR(n.fast.depth[centre], 5.0, 0.01);
  // A clip box without interior draws nothing (as grids and tets).
  o.clipBox = Box3d{Vec3d(-2.0, -2.0, 0.0), Vec3d(2.0, 2.0, 0.0)};
  SurfaceRun e = renderSurface(sphere, o, cam);
  EXPECT_EQ(hits(e.fast), 0u);
  EXPECT_EQ(hits(e.ref), 0u);
}

TEST(SurfaceReference, ShadowsOfADirectionalLight) {
  // A sphere floating over a floor, lit from above at an angle: its shadow on the floor.
  auto mesh = uvSphere(Vec3d(0.0, 0.0, 1.0), 0.5, 64, 32);
  addPlane(*mesh, -2.0, 4.0, 0.0, 8);
  mesh->validate();
  Light head;
  head.intensity = 0.4;
  Light sun;
  sun.type = Light::Type::kDirectional;
  sun.direction = Vec3d(0.3, 0.2, -1.0);
  sun.intensity = 0.7;
  ObjectDesc o = surfaceObject();
  mesh->fields.clear();
  o.shadows = true;
  const Camera cam = Camera::lookAt(Vec3d(0.0, -4.0, 4.0), Vec3d(0.0, 0.0, 0.3), Vec3d(0, 0, 1), 45.0, 0.1, 30.0, 128, 128);
  SurfaceRun r = renderSurface(mesh, o, cam, {head, sun});
  expectClose(r);
  // The sun's shadow of the sphere's centre falls at (0, 0, 1) + s (0.3, 0.2, -1) at s = 1.
  const Vec3d inShadow(0.3, 0.2, 0.0), lit(-1.2, 1.0, 0.0);
  auto pixelOf = [&](const Vec3d& p) {
    const Vec3d px = cam.project(p);
    return size_t(std::floor(px.y)) * 128 + size_t(std::floor(px.x));
  };
  const size_t a = pixelOf(inShadow), b = pixelOf(lit);
  ASSERT_TRUE(r.fast.hit(a) && r.fast.hit(b));
  EXPECT_LT(int(r.fast.rgba[4 * a]) + 60, int(r.fast.rgba[4 * b]));
  EXPECT_LT(int(r.ref.rgba[4 * a]) + 60, int(r.ref.rgba[4 * b]));
}

TEST(HardCasesSurface, RaysThroughSharedEdgesAndVerticesFindNoPinholes) {
  // A plane of 32 x 32 quads seen head-on by a parallel camera whose pixel centres lie on
  // the mesh's vertices, edges and diagonals: every ray meets an edge or a vertex.
  auto mesh = std::make_shared<TriMesh>();
  mesh->source = "plane";
  addPlane(*mesh, 0.0, 1.0, 0.0, 32);
  const Camera cam =
      Camera::lookAtParallel(Vec3d(0.5, 0.5, 2.0), Vec3d(0.5, 0.5, 0.0), Vec3d(0, 1, 0), 0.5, 0.1, 10.0, 64, 64);
  SurfaceRun r = renderSurface(mesh, surfaceObject(), cam);
  // The square fills the view; the outermost rays touch its border (they may hit or not).
  for (int y = 1; y < 63; ++y)
    for (int x = 1; x < 63; ++x) {
      const size_t i = size_t(y) * 64 + size_t(x);
      EXPECT_TRUE(r.fast.hit(i)) << "fast pinhole at " << x << "," << y;
      EXPECT_TRUE(r.ref.hit(i)) << "reference pinhole at " << x << "," << y;
    }
  EXPECT_LE(r.error.depthErrMax, 1e-6) << r.error.toJson();
}

TEST(HardCasesSurface, FarFromTheOriginKeepsFloatPrecision) {
  // 1e6 away, the world frame's float spacing (0.06) is larger than the sphere's facets:
  // the local frame keeps the depth at 1e-7 of the diagonal.
  auto sphere = uvSphere(Vec3d(1e6, -2e6, 3e6), 1.0, 64, 32);
  const Vec3d c(1e6, -2e6, 3e6);
  const Camera cam = Camera::lookAt(c + Vec3d(0.0, 0.5, 4.0), c, Vec3d(0, 1, 0), 40.0, 0.1, 20.0, 96, 96);
  SurfaceRun r = renderSurface(sphere, surfaceObject("z"), cam);
  expectClose(r);
  EXPECT_LE(r.error.depthErrP999, 1e-5) << r.error.toJson();
}

TEST(HardCasesSurface, DegenerateTrianglesAreNeverDrawn) {
  // A repeated vertex, three collinear points, a needle of width 1e-30, and one good
  // triangle: only the good one is drawn, by both renderers.
  auto m = std::make_shared<TriMesh>();
  m->source = "degenerate";
  m->points = {Vec3d(0, 0, 0), Vec3d(1, 0, 0), Vec3d(0, 1, 0), Vec3d(0.5, 0, 0), Vec3d(1, 1e-30, 0),
               Vec3d(-1, -1, 0.5), Vec3d(-0.2, -1, 0.5), Vec3d(-1, -0.2, 0.5)};
  m->triangles = {{0, 0, 1}, {0, 3, 1}, {0, 1, 4}, {5, 6, 7}, {2, 2, 2}};
  m->validate();
  EXPECT_EQ(m->degenerateCount(), 3u);  // the needle has area (1e-30)
  const Camera cam =
      Camera::lookAtParallel(Vec3d(0.0, 0.0, 3.0), Vec3d(0.0), Vec3d(0, 1, 0), 1.2, 0.1, 10.0, 64, 64);
  SurfaceRun r = renderSurface(m, surfaceObject(), cam);
  EXPECT_EQ(r.error.hitMismatchFrac, 0.0) << r.error.toJson();
  EXPECT_GT(hits(r.fast), 100u);
  for (size_t i = 0; i < r.fast.pixelCount(); ++i) {
    if (r.fast.hit(i)) {
      EXPECT_NEAR(r.fast.depth[i], 2.5, 1e-5);  // the good triangle at z = 0.5
    }
  }
}

TEST(SurfaceKernels, BadObjectsAreClearErrors) {
  auto sphere = uvSphere(Vec3d(0.0), 1.0, 8, 4);
  auto message = [&](ObjectDesc o) {
    try {
      makeSurfaceRenderer(sphere, o, {Light{}}, test::accelCache());
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  ObjectDesc o = surfaceObject();
  o.mode = RenderMode::kIso;
  EXPECT_EQ(message(o), "mode 'iso' is for grids and tet meshes; surfaces take opaque, casting");
  o = surfaceObject("nope");
  EXPECT_NE(message(o).find("'nope'"), std::string::npos) << message(o);
  EXPECT_NE(message(o).find("z"), std::string::npos) << message(o);
  o = surfaceObject();
  o.accel = AccelKind::kMinMax;
  EXPECT_NE(message(o).find("surfaces use Embree's BVH"), std::string::npos) << message(o);
  o = surfaceObject();
  o.timeStep = 2;
  EXPECT_NE(message(o).find("one time step"), std::string::npos) << message(o);
  o = surfaceObject();
  o.labels = {1};
  EXPECT_NE(message(o).find("labels"), std::string::npos) << message(o);
  o = surfaceObject();
  o.tet.meshEdges = true;
  EXPECT_NE(message(o).find("for tet meshes"), std::string::npos) << message(o);
  o = surfaceObject();
  o.packet = 2;
  EXPECT_NE(message(o).find("packets of 1, 4 or 8"), std::string::npos) << message(o);
  auto bare = std::make_shared<TriMesh>(*sphere);
  bare->fields.clear();
  try {
    makeSurfaceRenderer(bare, surfaceObject("z"), {Light{}}, test::accelCache());
    ADD_FAILURE() << "a field of a surface without fields";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("has no fields"), std::string::npos) << e.what();
  }
}

// Results mapped onto a surface (thesis 5.6.3): a grid's field at the hit points, trilinear
// and nearest, against the reference's own lookup; the material colour outside the grid.
TEST(SurfaceReference, ColouredByAGridFieldAtTheHitPoints) {
  DataCache data;
  const std::shared_ptr<const Volume> grid = data.get("gen:marschner-lobb:24").volume;
  // A sphere of radius 1.2 about the grid's centre: its caps lie outside the [-1, 1] grid.
  auto sphere = uvSphere(Vec3d(0.0), 1.2, 96, 48);
  const Camera cam = Camera::lookAt(Vec3d(0.3, 0.4, 5.0), Vec3d(0.0), Vec3d(0, 1, 0), 40.0, 0.1, 20.0, 128, 128);
  ObjectDesc o = surfaceObject();
  o.surface.colorData = "gen:marschner-lobb:24";
  o.colormap = "coolwarm";
  o.material.color = Vec3d(0.0, 1.0, 0.0);  // pure green where the grid has no value
  o.material.specular = 0.0;
  Frame linear;
  for (bool nearest : {false, true}) {
    SCOPED_TRACE(nearest ? "nearest" : "linear");
    o.surface.nearest = nearest;
    SurfaceRun r = renderSurface(sphere, o, cam, {Light{}}, grid);
    expectClose(r);
    EXPECT_LE(r.error.valueMaxAbs, 1e-4) << r.error.toJson();
    size_t inside = 0, outside = 0;
    for (size_t i = 0; i < r.fast.pixelCount(); ++i) {
      if (!r.fast.hit(i)) continue;
      (std::isfinite(r.fast.value[i]) ? inside : outside)++;
      if (!std::isfinite(r.fast.value[i])) {
        EXPECT_EQ(r.fast.rgba[4 * i], 0);
        EXPECT_EQ(r.fast.rgba[4 * i + 2], 0);
      }
    }
    EXPECT_GT(inside, 2000u);
    EXPECT_GT(outside, 100u);  // the cap towards the camera (z > 1)
    if (!nearest) linear = r.fast;
    else EXPECT_GT(compareFrames(r.fast, linear, cam, 1.0, 1.0).valueMaxAbs, 0.05);  // voxels, not a blend
  }
  // Keys of color_data surfaces: a field or time step color_data does not have.
  o.tet.colorField = "nope";
  EXPECT_THROW(makeSurfaceRenderer(sphere, o, {Light{}}, test::accelCache(), grid), Error);
  o.tet.colorField = "";
  o.timeStep = 3;
  EXPECT_THROW(makeSurfaceRenderer(sphere, o, {Light{}}, test::accelCache(), grid), Error);
}

// color_data a tet mesh (thesis 5.6.3 with an unstructured simulation): the point field
// at the hit by point location and P1 interpolation. A linear field is reproduced exactly,
// so fast and reference agree to float rounding of the hit points; the sphere's caps outside
// the cube get the material colour; nearest takes the tet's nearest vertex's value.
TEST(SurfaceReference, ColouredByATetMeshFieldAtTheHitPoints) {
  DataCache data;
  auto cube = std::make_shared<TetMesh>(*data.get("gen:tetcube:3").mesh);
  MeshField lin{"lin", {}};
  for (const Vec3d& p : cube->points) lin.values.push_back(float(p.x + 2.0 * p.y - 0.5 * p.z));
  cube->fields = {lin};
  auto sphere = uvSphere(Vec3d(0.5), 0.62, 96, 48);
  const Camera cam = Camera::lookAt(Vec3d(0.8, 0.9, 3.4), Vec3d(0.5), Vec3d(0, 1, 0), 40.0, 0.1, 20.0, 112, 112);
  ObjectDesc o = surfaceObject();
  o.surface.colorData = "tet cube";
  o.colormap = "coolwarm";
  o.material.color = Vec3d(0.0, 1.0, 0.0);
  o.material.specular = 0.0;
  Frame linear;
  for (bool nearest : {false, true}) {
    SCOPED_TRACE(nearest ? "nearest" : "linear");
    o.surface.nearest = nearest;
    auto fast = makeSurfaceRenderer(sphere, o, {Light{}}, test::accelCache(), nullptr, nullptr, cube);
    auto ref = makeReferenceSurface(sphere, o, {Light{}}, nullptr, cube);
    SurfaceRun r;
    r.fast = renderFrame({fast.get()}, cam);
    r.ref = renderReference({ref.get()}, cam);
    r.error = compareFrames(r.fast, r.ref, cam, sphere->bounds().diagonal(), 3.5);
    // nearest: a hit within rounding of a tet's mid-plane may take either vertex.
    expectClose(r, nearest ? 2e-3 : 1e-4);
    if (!nearest) {
      EXPECT_LE(r.error.valueMaxAbs, 1e-4) << r.error.toJson();
    }
    size_t inside = 0, outside = 0;
    for (size_t i = 0; i < r.fast.pixelCount(); ++i) {
      if (!r.fast.hit(i)) continue;
      const float v = r.fast.value[i];
      (std::isfinite(v) ? inside : outside)++;
      if (std::isfinite(v)) {
        EXPECT_GE(v, -0.5f - 1e-4f);
        EXPECT_LE(v, 3.0f + 1e-4f);
      } else {
        EXPECT_EQ(r.fast.rgba[4 * i], 0);  // the material colour: pure green
      }
    }
    EXPECT_GT(inside, 1000u);
    EXPECT_GT(outside, 100u);
    if (!nearest) linear = r.fast;
    else EXPECT_GT(compareFrames(r.fast, linear, cam, 1.0, 1.0).valueMaxAbs, 0.05);
  }
  // The locator alone: a vertex, a face centre, a point outside; the linear field exactly.
  const TetLocator loc = TetLocator::build(cube);
  for (const Vec3d& p : {Vec3d(0.25, 0.5, 0.75), Vec3d(0.0, 0.3, 0.9), Vec3d(1.0, 1.0, 1.0), Vec3d(0.51, 0.49, 0.5)})
  for (int32_t start : {-1, 0, int32_t(cube->tetCount() - 1)}) {  // from the bins, and walks from far tets
    int32_t hint = start;
    EXPECT_NEAR(loc.sample(cube->fields[0], p, false, &hint), p.x + 2.0 * p.y - 0.5 * p.z, 1e-6) << p.x << " " << p.y;
  }
  EXPECT_TRUE(std::isnan(loc.sample(cube->fields[0], Vec3d(1.01, 0.5, 0.5), false)));
  // Keys: a field the mesh does not have, a time step, and mode casting (grids only).
  o.surface.nearest = false;
  o.tet.colorField = "nope";
  EXPECT_THROW(makeSurfaceRenderer(sphere, o, {Light{}}, test::accelCache(), nullptr, nullptr, cube), Error);
  o.tet.colorField = "";
  o.timeStep = 1;
  EXPECT_THROW(makeSurfaceRenderer(sphere, o, {Light{}}, test::accelCache(), nullptr, nullptr, cube), Error);
  o.timeStep = 0;
  o.mode = RenderMode::kCasting;
  try {
    makeSurfaceRenderer(sphere, o, {Light{}}, test::accelCache(), nullptr, nullptr, cube);
    ADD_FAILURE() << "casting over a tet mesh";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("needs a grid"), std::string::npos) << e.what();
  }
}

// The casting mode's analytic case: a unit-box mold (outward triangles) over a grid whose
// metal fills x < 0.6 except a spherical air pocket, the result field y.
std::shared_ptr<TriMesh> boxMold(int n) {
  auto m = std::make_shared<TriMesh>();
  m->source = "box mold";
  // Face of the unit box normal to axis a at side s (0 or 1), wound outwards.
  for (int a = 0; a < 3; ++a)
    for (int side = 0; side < 2; ++side) {
      const int b = (a + 1) % 3, c = (a + 2) % 3;
      const int32_t base = int32_t(m->points.size());
      for (int j = 0; j <= n; ++j)
        for (int i = 0; i <= n; ++i) {
          Vec3d p;
          p[a] = side;
          p[b] = double(i) / n;
          p[c] = double(j) / n;
          m->points.push_back(p);
        }
      auto id = [&](int i, int j) { return base + int32_t(j * (n + 1) + i); };
      for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
          // (b, c) is right-handed about +a: counter-clockwise seen from +a is outward at side 1.
          if (side == 1) {
            m->triangles.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
            m->triangles.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
          } else {
            m->triangles.push_back({id(i, j), id(i + 1, j + 1), id(i + 1, j)});
            m->triangles.push_back({id(i, j), id(i, j + 1), id(i + 1, j + 1)});
          }
        }
    }
  m->validate();
  return m;
}

std::shared_ptr<Volume> castingGrid() {
  auto v = std::make_shared<Volume>();
  v->source = "casting grid";
  const int n = 21;
  const double h = 1.25 / (n - 1);
  v->setRegularGrid({n, n, n}, Vec3d(-0.125), Vec3d(h));
  Field metal{"fill", ScalarType::kFloat32, {FieldData::allocate(ScalarType::kFloat32, uint64_t(n) * n * n)}};
  Field result{"temperature", ScalarType::kFloat32, {FieldData::allocate(ScalarType::kFloat32, uint64_t(n) * n * n)}};
  auto* mv = static_cast<float*>(metal.steps[0].mutableData());
  auto* rv = static_cast<float*>(result.steps[0].mutableData());
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const Vec3d p = Vec3d(-0.125) + h * Vec3d(i, j, k);
        const bool in = p.x >= 0 && p.x <= 1 && p.y >= 0 && p.y <= 1 && p.z >= 0 && p.z <= 1;
        const bool pocket = glm::length(p - Vec3d(0.3, 0.5, 0.5)) < 0.15;
        const size_t idx = size_t(i + n * (j + n * k));
        mv[idx] = in && !pocket ? float(std::clamp((0.6 - p.x) / h + 0.5, 0.0, 1.0)) : 0.0f;
        rv[idx] = float(p.y);
      }
  v->fields = {metal, result};
  v->validate();
  return v;
}

ObjectDesc castingObject() {
  ObjectDesc o;
  o.mode = RenderMode::kCasting;
  o.surface.colorData = "casting grid";
  o.casting.metalField = "fill";
  o.casting.metalIso = 0.5;
  o.tet.colorField = "temperature";
  o.colormap = "coolwarm";
  o.windowLo = 0.0;
  o.windowHi = 1.0;
  return o;
}

TEST(SurfaceReference, CastingMoldMetalMappingAndRegions) {
  auto mold = boxMold(8);
  auto grid = castingGrid();
  // From the -z side (below), looking up at the mold's bottom face.
  const Camera cam = Camera::lookAt(Vec3d(0.5, 0.5, -2.2), Vec3d(0.5, 0.5, 0.5), Vec3d(0, 1, 0), 40.0, 0.1, 10.0, 96, 96);
  ObjectDesc o = castingObject();
  SurfaceRun r = renderSurface(mold, o, cam, {Light{}}, grid);
  EXPECT_LE(r.error.hitMismatchFrac, 1e-3) << r.error.toJson();
  EXPECT_LE(r.error.depthErrP999, 1e-4) << r.error.toJson();
  EXPECT_GE(r.error.psnrDb, 40.0) << r.error.toJson();
  // Where the metal fills the box (x < 0.6) it touches the bottom wall: its result is mapped
  // onto the mold (opaque, at the wall's depth 2.2); where it does not, the mold is drawn
  // semi-transparent, its two walls over each other: alpha 1 - 0.75^2.
  auto pixelOf = [&](const Vec3d& p) {
    const Vec3d px = cam.project(p);
    return size_t(std::floor(px.y)) * 96 + size_t(std::floor(px.x));
  };
  const size_t metal = pixelOf(Vec3d(0.2, 0.5, 0.0)), empty = pixelOf(Vec3d(0.85, 0.5, 0.0));
  ASSERT_TRUE(r.fast.hit(metal) && r.fast.hit(empty));
  EXPECT_EQ(r.fast.rgba[4 * metal + 3], 255);
  EXPECT_NEAR(r.fast.depth[metal], 2.2, 1e-3);
  EXPECT_NEAR(r.fast.value[metal], 0.5, 0.03);  // the result y at the hit
  EXPECT_NEAR(r.fast.rgba[4 * empty + 3], std::lround(255 * (1 - 0.75 * 0.75)), 1);
  EXPECT_FALSE(std::isfinite(r.fast.value[empty]));
  // Regions: without the bins of y in [0.25, 0.75) the metal there is gone (the mold shows
  // semi-transparent), the rest stays; nothing is rebuilt but the mask.
  o.casting.regionMask = 0;
  for (int b = 0; b < CastingOptions::kBins; ++b)
    if (b < 8 || b >= 24) o.casting.regionMask |= 1u << b;
  SurfaceRun g = renderSurface(mold, o, cam, {Light{}}, grid);
  EXPECT_LE(g.error.hitMismatchFrac, 1e-3) << g.error.toJson();
  EXPECT_GE(g.error.psnrDb, 40.0) << g.error.toJson();
  if (g.error.psnrDb < 40.0) test::printFrameDifferences(g.fast, g.ref);
  EXPECT_LT(g.fast.rgba[4 * metal + 3], 255);
  const size_t low = pixelOf(Vec3d(0.2, 0.1, 0.0));
  EXPECT_EQ(g.fast.rgba[4 * low + 3], 255);
  // A cut through the air pocket (the clip box's face at z = 0.5, seen from below): the
  // pocket is a hole in the metal's cut face, the metal around it is at the cut.
  o = castingObject();
  o.clipBox = Box3d{Vec3d(-1.0), Vec3d(2.0, 2.0, 0.5)};
  const Camera top = Camera::lookAt(Vec3d(0.5, 0.5, 2.5), Vec3d(0.5, 0.5, 0.0), Vec3d(0, 1, 0), 40.0, 0.1, 10.0, 96, 96);
  SurfaceRun c = renderSurface(mold, o, top, {Light{}}, grid);
  EXPECT_LE(c.error.hitMismatchFrac, 1e-3) << c.error.toJson();
  EXPECT_GE(c.error.psnrDb, 40.0) << c.error.toJson();
  auto topPixel = [&](const Vec3d& p) {
    const Vec3d px = top.project(p);
    return size_t(std::floor(px.y)) * 96 + size_t(std::floor(px.x));
  };
  const size_t cut = topPixel(Vec3d(0.15, 0.2, 0.5)), pocket = topPixel(Vec3d(0.3, 0.5, 0.5));
  ASSERT_TRUE(c.fast.hit(cut) && c.fast.hit(pocket));
  EXPECT_NEAR(c.fast.depth[cut], 2.0, 1e-3);      // the metal at the cut (the ray starts inside)
  EXPECT_GT(c.fast.depth[pocket], 2.0 + 0.05);     // through the pocket to its far side
  // Bad keys: casting without color_data, or a metal field color_data does not have.
  ObjectDesc bad = castingObject();
  EXPECT_THROW(makeSurfaceRenderer(mold, bad, {Light{}}, test::accelCache()), Error);
  bad.casting.metalField = "nope";
  EXPECT_THROW(makeSurfaceRenderer(mold, bad, {Light{}}, test::accelCache(), grid), Error);
}

// 4D animation (5.6.5): the steps' renderers share the mold's first pass. Every frame with
// the cache equals the frame without it bit for bit: while the camera stands, after it moves,
// and when the client's depth bound shortens and then lengthens the rays again.
TEST(SurfaceKernels, CastingCachedFirstPassEqualsRecomputing) {
  auto mold = boxMold(8);
  auto grid = castingGrid();
  // Four steps: the metal front advances in x (0.2, 0.4, 0.6, 0.8); the result is y + step.
  {
    const int n = int(grid->dims[0]);
    const double h = grid->planes[0][1] - grid->planes[0][0];
    Field& metal = grid->fields[0];
    Field& result = grid->fields[1];
    const FieldData first = result.steps[0];
    metal.steps.clear();
    result.steps.clear();
    for (int k = 0; k < 4; ++k) {
      FieldData m = FieldData::allocate(ScalarType::kFloat32, uint64_t(n) * n * n);
      FieldData r = FieldData::allocate(ScalarType::kFloat32, uint64_t(n) * n * n);
      auto* mv = static_cast<float*>(m.mutableData());
      auto* rv = static_cast<float*>(r.mutableData());
      for (int z = 0; z < n; ++z)
        for (int y = 0; y < n; ++y)
          for (int x = 0; x < n; ++x) {
            const Vec3d p(grid->planes[0][size_t(x)], grid->planes[1][size_t(y)], grid->planes[2][size_t(z)]);
            const bool in = p.x >= 0 && p.x <= 1 && p.y >= 0 && p.y <= 1 && p.z >= 0 && p.z <= 1;
            const size_t idx = size_t(x + n * (y + n * z));
            mv[idx] = in ? float(std::clamp((0.2 * (k + 1) - p.x) / h + 0.5, 0.0, 1.0)) : 0.0f;
            rv[idx] = float(first.valueAt(idx) + 0.1 * k);
          }
      metal.steps.push_back(m);
      result.steps.push_back(r);
    }
    grid->validate();
  }
  ObjectDesc o = castingObject();
  o.windowHi = 1.5;
  std::shared_ptr<StepShare> share = makeCastingPassCache();
  std::vector<std::unique_ptr<ObjectRenderer>> cached, fresh;
  for (int k = 0; k < 4; ++k) {
    o.timeStep = k;
    cached.push_back(makeSurfaceRenderer(mold, o, {Light{}}, test::accelCache(), grid, share));
    fresh.push_back(makeSurfaceRenderer(mold, o, {Light{}}, test::accelCache(), grid));
  }
  EXPECT_NE(cached[0]->describe().find("pass-cache"), std::string::npos);
  const Camera a = Camera::lookAt(Vec3d(-0.8, -1.4, 1.9), Vec3d(0.5), Vec3d(0, 0, 1), 40.0, 0.1, 10.0, 80, 64);
  const Camera b = Camera::lookAt(Vec3d(1.9, -1.2, 1.1), Vec3d(0.5), Vec3d(0, 0, 1), 40.0, 0.1, 10.0, 80, 64);
  // The client's bound: a plane through the box (rays end inside it), then none.
  std::vector<float> bound(size_t(80 * 64));
  for (size_t i = 0; i < bound.size(); ++i) bound[i] = float(2.2 + 0.4 * double(i % 80) / 80.0);
  struct Shot {
    const Camera* cam;
    int step;
    bool bounded;
  };
  std::vector<Shot> shots;
  for (int round = 0; round < 2; ++round)
    for (int k = 0; k < 4; ++k) shots.push_back({&a, k, false});
  for (int k = 0; k < 4; ++k) shots.push_back({&a, k, true});
  for (int k = 0; k < 4; ++k) shots.push_back({&a, 3 - k, false});
  // Camera b stores its lists under the bound first (they end past the bound's depth), then
  // the unbounded rays need more than was kept and are traced again.
  for (int round = 0; round < 2; ++round)
    for (int k = 0; k < 4; ++k) shots.push_back({&b, k, true});
  for (int round = 0; round < 2; ++round)
    for (int k = 0; k < 4; ++k) shots.push_back({&b, k, false});
  size_t lit = 0;
  for (const Shot& s : shots) {
    RenderOptions opt;
    if (s.bounded) opt.farBound = bound.data();
    const Frame x = renderFrame({cached[size_t(s.step)].get()}, *s.cam, opt);
    const Frame y = renderFrame({fresh[size_t(s.step)].get()}, *s.cam, opt);
    ASSERT_EQ(x.rgba, y.rgba) << "step " << s.step << (s.bounded ? " bounded" : "");
    for (size_t i = 0; i < x.pixelCount(); ++i) {
      ASSERT_EQ(x.depth[i], y.depth[i]) << i;
      ASSERT_TRUE(x.value[i] == y.value[i] || (std::isnan(x.value[i]) && std::isnan(y.value[i]))) << i;
      lit += x.rgba[4 * i + 3] == 255;
    }
  }
  EXPECT_GT(lit, 1000u);  // the metal is seen (opaque pixels)
  // Each camera's first frame traces, its second stores, the rest reuse (most rays hit the box).
  EXPECT_GT(share->reusedRays(), uint64_t(10 * 80 * 64 / 2)) << share->reusedRays();
  // The steps differ: the front moves (a frame per step is not one frame four times).
  const Frame s0 = renderFrame({cached[0].get()}, a), s3 = renderFrame({cached[3].get()}, a);
  EXPECT_NE(s0.rgba, s3.rgba);
}

// A surface file in a scene with a grid: both drawn, merged by depth, as the reference.
TEST(SurfaceReference, MergesByDepthWithAGridInOneScene) {
  test::TempDir dir;
  const std::string obj = dir.file("plane.obj");
  {
    std::ofstream f(obj);
    // A square through the middle of the grid's iso sphere (radius 0.3 about the origin),
    // tilted a little: half the sphere shows above it, the plane around it.
    f << "v -0.8 -0.8 -0.05\nv 0.8 -0.8 -0.05\nv 0.8 0.8 0.05\nv -0.8 0.8 0.05\nf 1 2 3\nf 1 3 4\n";
  }
  SceneDesc desc;
  ObjectDesc grid = test::object("gen:sphere:32", RenderMode::kIso, 0.3);
  grid.accel = AccelKind::kAuto;
  ObjectDesc surf = surfaceObject();
  surf.data = obj;
  surf.material.color = Vec3d(0.9, 0.2, 0.2);
  desc.objects = {grid, surf};
  const Camera cam = Camera::lookAt(Vec3d(0.0, -2.0, 1.6), Vec3d(0.0), Vec3d(0, 0, 1), 45.0, 0.1, 10.0, 96, 96);
  const test::Rendered r = test::renderBoth(desc, cam);
  EXPECT_LE(r.error.hitMismatchFrac, 1e-3) << r.error.toJson();
  EXPECT_LE(r.error.depthErrP999, 1e-2) << r.error.toJson();
  // Both objects show: red plane pixels and grey-white sphere pixels.
  size_t red = 0, other = 0;
  for (size_t i = 0; i < r.fast.pixelCount(); ++i) {
    if (!r.fast.hit(i)) continue;
    const int R = r.fast.rgba[4 * i], G = r.fast.rgba[4 * i + 1];
    (R > 2 * G + 20 ? red : other)++;
  }
  EXPECT_GT(red, 500u);
  EXPECT_GT(other, 300u);
}

}  // namespace
}  // namespace rs
