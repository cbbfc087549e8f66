// Hard cases of numerical stability for the tetrahedral-mesh ray tracer (issue 8): the SIMD
// kernels the server runs (render/kernels/tet/tet_kernels.cpp over the skd-tree and records of
// accel/tet/, packets of 8, 4 and single rays) against the double-precision reference
// (render/reference/reference_tets.cpp) in every tet mode, on the meshes and rays where float
// arithmetic breaks first. Each case is a named test; a failure is a bug in the kernels, the
// accel or the data code, not in the test.
//
// Stated tolerances (fast path vs reference; depth in units of 1.5 x the mean tet edge, as
// tet_kernels_test.cpp), unless a case states its own:
//   opaque, iso, semi iso: hit/miss mismatch <= 0.3 % of the pixels, depth error p99.9 <=
//     1e-4, colour PSNR >= 40 dB;
//   volume: colour PSNR >= 40 dB, hit mismatch <= 0.3 %; mip, xray: PSNR >= 45 dB, hit
//     mismatch <= 0.3 %; MIP values within 1e-4 of the field's range;
//   cracks: on convex meshes no ray is lost between tets (stats.lostRays == 0), and every
//     ray through the inside of the mesh hits in opaque mode and in MIP / x-ray of a field
//     that is positive everywhere (misses counted: 0).
// Rays that only graze the mesh's box, or enter it through one of its edges or corners, are
// left out of the comparisons (blankGrazing: their hit and normal are decided by rounding).
//
// Defined behaviour of non-finite values: a tet with a NaN or +-Inf vertex value is empty in
// every mode (it is not drawn, adds nothing to volume rendering, MIP or x-ray, and rays
// pass through it to the tets behind), and such values are left out of the field's range;
// the same rule as for grid cells. See tet_kernels.h and reference_renderer.h. Also pinned
// down here (tet_kernels.h): a clip box without interior draws nothing; tets that repeat a
// vertex id take no part in the neighbour matching; hits that tie on a shared edge or
// vertex take the surface met most head-on, and face the viewer on a crease.
//
// Set RAYSTREAM_HARD_CASES_LOG=1 to print the measured errors of every comparison.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <functional>
#include <map>

#include "accel/accel_cache.h"
#include "data/source.h"
#include "render/kernels/tet/tet_kernels.h"
#include "render/reference/reference_tets.h"
#include "render/hard_cases_util.h"
#include "render/render_test_util.h"

namespace rs {
namespace {

using namespace hard_cases;

constexpr RenderMode kTetModes[] = {RenderMode::kOpaque, RenderMode::kIso,    RenderMode::kSemiIsoAbove,
                                    RenderMode::kSemiIsoBelow, RenderMode::kVolume, RenderMode::kMip,
                                    RenderMode::kXray};

bool isSurface(RenderMode m) { return !isSemiTransparent(m); }

AccelCache& trees() {
  static AccelCache cache;
  return cache;
}

std::shared_ptr<const TetMesh> tetcube(int q) {
  static std::map<int, std::shared_ptr<const TetMesh>> cache;
  auto& m = cache[q];
  if (!m) m = openData("gen:tetcube:" + std::to_string(q)).mesh;
  return m;
}

// A copy of mesh with its field replaced by f(point).
std::shared_ptr<TetMesh> withField(const TetMesh& mesh, const std::function<double(const Vec3d&)>& f) {
  auto m = std::make_shared<TetMesh>(mesh);
  for (size_t p = 0; p < m->points.size(); ++p) m->fields[0].values[p] = float(f(m->points[p]));
  return m;
}

// A copy without the tets whose centroid satisfies drop; neighbours rebuilt.
std::shared_ptr<TetMesh> without(const TetMesh& mesh, const std::function<bool(const Vec3d&)>& drop) {
  auto m = std::make_shared<TetMesh>(mesh);
  std::vector<std::array<int32_t, 4>> kept;
  for (const auto& t : m->tets) {
    Vec3d c(0.0);
    for (int32_t v : t) c += m->points[size_t(v)] / 4.0;
    if (!drop(c)) kept.push_back(t);
  }
  m->tets = kept;
  m->buildNeighbors();
  m->validate();
  return m;
}

std::vector<Light> lights() {
  Light sun;
  sun.type = Light::Type::kDirectional;
  sun.direction = Vec3d(-1.0, -0.3, -0.35);
  sun.intensity = 0.6;
  return {Light{}, sun};
}

Camera orbit(double azimuth, double elevation, double distance = 2.6, int size = 48, Vec3d target = Vec3d(0.5)) {
  const Vec3d eye = target + distance * Vec3d(std::cos(elevation) * std::cos(azimuth),
                                              std::cos(elevation) * std::sin(azimuth), std::sin(elevation));
  return Camera::lookAt(eye, target, Vec3d(0, 0, 1), 40.0, 0.05, 3.0 * distance, size, size);
}

struct Limits {
  double mismatch = 0.003, depthP999 = 1e-4, psnr = 40.0;  // surfaces
  double isoPsnr = 40.0;                                   // iso surfaces (semi iso's iso part too)
  double volumePsnr = 40.0, lineModePsnr = 45.0;           // volume; mip and x-ray
  double mipValue = 1e-4;                                  // of the range
  bool convex = true;          // no lost rays; every ray through the inside hits (opaque, mip, x-ray)
  bool expectNothing = false;  // the defined result is an empty frame
};

double edgeUnit(const TetMesh& mesh) {
  const Vec3d s = mesh.bounds().size();
  return std::cbrt(s.x * s.y * s.z / double(mesh.tets.size())) * 1.5;
}

double rangeOf(const TetMesh& mesh, const ObjectDesc& o) {
  const ValueRange r = mesh.field(o.field).range();
  return r.valid() && r.max > r.min ? r.max - r.min : 1.0;
}

// The world rays of a frame's pixels: the camera's, or explicit ones.
using RayOf = std::function<Ray3d(int x, int y)>;

// Whether the ray passes through the inside of box within [tNear, tFar]: a chord of more
// than 1e-6 of its diagonal through the box shrunk by that much.
bool throughInside(const Ray3d& r, const Box3d& box, double tNear, double tFar) {
  const double eps = 1e-6 * box.diagonal();
  const Box3d inner{box.lo + Vec3d(eps), box.hi - Vec3d(eps)};
  double t0 = tNear, t1 = tFar;
  return clipRayToBox(r.origin, r.dir, inner, t0, t1) && (t1 - t0) * glm::length(r.dir) > eps;
}

// Pixels whose ray passes through the inside of box but that show nothing.
size_t missesInside(const Frame& f, const RayOf& rayOf, const Box3d& box, double tNear, double tFar) {
  size_t n = 0;
  for (int y = 0; y < f.height; ++y)
    for (int x = 0; x < f.width; ++x)
      n += throughInside(rayOf(x, y), box, tNear, tFar) && !f.hit(size_t(y) * size_t(f.width) + size_t(x));
  return n;
}

// Whether the ray enters box through one of its edges or corners (within 1e-6 of the
// diagonal of two of its faces' planes).
bool entersThroughEdge(const Ray3d& r, const Box3d& box, double tNear, double tFar) {
  double t0 = tNear, t1 = tFar;
  if (!clipRayToBox(r.origin, r.dir, box, t0, t1)) return false;
  const Vec3d p = r.origin + t0 * r.dir;
  const double eps = 1e-6 * box.diagonal();
  int faces = 0;
  for (int a = 0; a < 3; ++a) faces += std::abs(p[a] - box.lo[a]) <= eps || std::abs(p[a] - box.hi[a]) <= eps;
  return faces >= 2;
}

// Rays that only graze the mesh's bounding box (along a boundary face, through an edge or a
// corner, tilted out of a face by 1e-30) hit or miss by the rounding of the tet planes, in
// double as in float, and rays entering it through an edge or a corner meet the surface
// where it has no normal (a crease: either face's shading, or the viewer-facing one, is
// right, and which one a renderer sees depends on its rounding of the ray): such pixels are
// left out of the comparison (blanked in both frames).
void blankGrazing(Frame& a, Frame& b, const RayOf& rayOf, const Box3d& box, double tNear, double tFar) {
  for (int y = 0; y < a.height; ++y)
    for (int x = 0; x < a.width; ++x) {
      const Ray3d r = rayOf(x, y);
      if (throughInside(r, box, tNear, tFar) && !entersThroughEdge(r, box, tNear, tFar)) continue;
      const size_t i = size_t(y) * size_t(a.width) + size_t(x);
      for (Frame* f : {&a, &b}) {
        f->depth[i] = kInfF;
        f->value[i] = std::numeric_limits<float>::quiet_NaN();
        std::fill_n(f->rgba.begin() + int64_t(i * 4), 4, uint8_t(0));
      }
    }
}

void expectClose(Frame fast, Frame ref, const Camera& metric, double cell, double range, RenderMode mode,
                 const Limits& lim, const std::string& what, const RayOf& rayOf, const Box3d& meshBox, double tNear,
                 double tFar) {
  if (lim.convex && !lim.expectNothing &&
      (mode == RenderMode::kOpaque || mode == RenderMode::kMip || mode == RenderMode::kXray)) {
    EXPECT_EQ(missesInside(fast, rayOf, meshBox, tNear, tFar), 0u) << what << ": cracks";
  }
  blankGrazing(fast, ref, rayOf, meshBox, tNear, tFar);
  const FrameError e = compareFrames(fast, ref, metric, cell, range);
  if (logging()) {
    std::printf("[hard-case] %s: %s lost %llu\n", what.c_str(), e.toJson().c_str(),
                static_cast<unsigned long long>(fast.stats.lostRays));
    test::printFrameDifferences(fast, ref);
  }
  if (lim.expectNothing) {
    EXPECT_EQ(hits(fast), 0u) << what;
    EXPECT_EQ(hits(ref), 0u) << what;
    return;
  }
  EXPECT_GT(hits(ref), ref.pixelCount() / 50) << what << ": the reference shows nothing";
  EXPECT_LE(e.hitMismatchFrac, lim.mismatch) << what << " " << e.toJson();
  if (isSurface(mode)) {
    EXPECT_LE(e.depthErrP999, lim.depthP999) << what << " " << e.toJson();
    EXPECT_GE(e.psnrDb, mode == RenderMode::kOpaque ? lim.psnr : std::min(lim.psnr, lim.isoPsnr))
        << what << " " << e.toJson();
  } else {
    EXPECT_GE(e.psnrDb, mode == RenderMode::kVolume ? lim.volumePsnr : lim.lineModePsnr) << what << " " << e.toJson();
    if (mode == RenderMode::kMip) {
      EXPECT_LE(e.valueMaxAbs, lim.mipValue) << what << " " << e.toJson();
    }
  }
  if (lim.convex) {
    EXPECT_EQ(fast.stats.lostRays, 0u) << what << ": rays lost between tets";
  }
}

// Every mode of `modes` through the camera, packets of 8, 4 and single rays against one
// reference frame each.
void checkCamera(const std::shared_ptr<const TetMesh>& mesh, ObjectDesc desc, const Camera& cam,
                 std::initializer_list<RenderMode> modes, const Limits& lim, const std::string& what) {
  const std::vector<Light> ls = lights();
  RenderOptions options;
  options.tileSize = 16;
  for (RenderMode m : modes) {
    desc.mode = m;
    const auto ref = makeReferenceTets(mesh, desc, ls);
    const Frame rf = renderReference({ref.get()}, cam);
    for (int packet : {8, 4, 1}) {
      ObjectDesc d = desc;
      d.packet = packet;
      const auto fast = makeTetRenderer(mesh, d, ls, trees());
      expectClose(renderFrame({fast.get()}, cam, options), rf, cam, edgeUnit(*mesh), rangeOf(*mesh, d), m, lim,
                  what + " " + renderModeName(m) + " p" + std::to_string(packet),
                  [&](int x, int y) { return cam.ray(x, y); }, mesh->bounds(), cam.zNear(), cam.zFar());
    }
  }
}
void checkCamera(const std::shared_ptr<const TetMesh>& mesh, const ObjectDesc& desc, const Camera& cam,
                 const Limits& lim, const std::string& what) {
  checkCamera(mesh, desc, cam,
              {RenderMode::kOpaque, RenderMode::kIso, RenderMode::kSemiIsoAbove, RenderMode::kSemiIsoBelow,
               RenderMode::kVolume, RenderMode::kMip, RenderMode::kXray},
              lim, what);
}

void checkRays(const std::shared_ptr<const TetMesh>& mesh, ObjectDesc desc, const RaySet& set, int w, int h,
               const Limits& lim, const std::string& what) {
  const std::vector<Light> ls = lights();
  const RayGen gen = rayGen(set);
  const Camera metric = Camera::lookAtParallel(Vec3d(0, 0, 1), Vec3d(0), Vec3d(0, 1, 0), 1.0, 0.1, 10.0, w, h);
  const double cell = edgeUnit(*mesh) / double(glm::length(set.dir));
  const Vec3d origin = mesh->bounds().lo;
  const RayOf rayOf = [&](int x, int y) {
    Vec3f o, d;
    gen.ray(x, y, o, d);
    return Ray3d{origin + Vec3d(o), Vec3d(flushDenormals(d))};
  };
  for (RenderMode m : kTetModes) {
    desc.mode = m;
    const auto ref = makeReferenceTets(mesh, desc, ls);
    const Frame rf = test::traceRaysReference(*ref, gen, origin, w, h);
    for (int packet : {8, 4, 1}) {
      ObjectDesc d = desc;
      d.packet = packet;
      const auto fast = makeTetRenderer(mesh, d, ls, trees());
      ASSERT_EQ(fast->localOrigin(), origin);
      expectClose(test::traceRaysFast(*fast, gen, w, h), rf, metric, cell, rangeOf(*mesh, d), m, lim,
                  what + " " + set.name + " " + renderModeName(m) + " p" + std::to_string(packet), rayOf,
                  mesh->bounds(), gen.tNear, gen.tFar);
    }
  }
}

// The tetcube's field "distance" plus 0.1: positive everywhere, so MIP and x-ray show every
// ray through the mesh (their crack checks need that).
std::shared_ptr<const TetMesh> positiveCube(int q) {
  static std::map<int, std::shared_ptr<const TetMesh>> cache;
  auto& m = cache[q];
  if (!m) m = withField(*tetcube(q), [](const Vec3d& p) { return glm::length(p) + 0.1; });
  return m;
}

ObjectDesc windowed(RenderMode mode, double iso) {
  ObjectDesc o = objectOf(mode, iso);
  o.windowLo = 0.0;  // below the field's minimum: every sample counts in MIP and x-ray
  return o;
}

// ---- rays: exact zero, negative zero and tiny direction components; lattice rays ----------

TEST(HardCasesTet, RayDirectionsWithZeroNegativeZeroAndTinyComponents) {
  // tetcube:3: vertices at multiples of 1/8. 17 x 17 origins in steps of 1/16 over [0, 1]:
  // every other one on the vertex lattice (rays along shared edges), the others through
  // shared faces; the first and last on the cube's faces.
  const float s = 1.0f / 16.0f;
  const RaySet sets[] = {
      {"-z", Vec3f(0.0f, 0.0f, -1.0f), Vec3f(0.0f, 0.0f, 2.0f), Vec3f(s, 0, 0), Vec3f(0, s, 0)},
      {"-z with -0", Vec3f(-0.0f, -0.0f, -1.0f), Vec3f(0.0f, 0.0f, 2.0f), Vec3f(s, 0, 0), Vec3f(0, s, 0)},
      {"-z with 1e-30", Vec3f(1e-30f, -1e-30f, -1.0f), Vec3f(0.0f, 0.0f, 2.0f), Vec3f(s, 0, 0), Vec3f(0, s, 0)},
      {"+x with -0 and 1e-30", Vec3f(1.0f, -0.0f, 1e-30f), Vec3f(-1.0f, 0.0f, 0.0f), Vec3f(0, s, 0), Vec3f(0, 0, s)},
      {"-y with denormal 1e-40", Vec3f(1e-40f, -1.0f, -0.0f), Vec3f(0.0f, 2.0f, 0.0f), Vec3f(s, 0, 0), Vec3f(0, 0, s)},
      // In the planes z = const, along the sub-cubes' face diagonals (through shared edges).
      {"face diagonal", Vec3f(0.5f, 0.5f, -0.0f), Vec3f(-0.5f, -0.5f, 0.0f), Vec3f(s, -s, 0), Vec3f(0, 0, s)},
      // Along the main diagonal through shared vertices (origins 1 before the cube).
      {"diagonal", Vec3f(0.5f, 0.5f, 0.5f), Vec3f(-1.0f, -1.0f, -1.0f), Vec3f(s, 0, 0), Vec3f(0, s, 0)},
  };
  // A ray lying in a shared face or along a shared edge meets the iso surface on a crease of
  // the piecewise linear field, where the tets' gradients differ by a few degrees; float and
  // double may take different sides (hits and depths agree): iso colour PSNR >= 35 dB.
  Limits lim;
  lim.isoPsnr = 35.0;
  for (const RaySet& set : sets) checkRays(positiveCube(3), windowed(RenderMode::kIso, 1.0), set, 17, 17, lim, "cube");
}

TEST(HardCasesTet, LatticeRaysAlongFacesAndThroughSharedVerticesAndEdges) {
  // Parallel views whose pixel centres lie on the vertex lattice (n pixels over a half height
  // of n/16 around 0.5: centres at k/8) or also halfway (2n - 1 pixels), along the axes, a
  // face diagonal and the main diagonal.
  const Camera cams[] = {
      Camera::lookAtParallel(Vec3d(0.5, 0.5, 3.0), Vec3d(0.5), Vec3d(0, 1, 0), 9.0 / 16.0, 0.1, 6.0, 9, 9),
      Camera::lookAtParallel(Vec3d(0.5, 0.5, 3.0), Vec3d(0.5), Vec3d(0, 1, 0), 17.0 / 32.0, 0.1, 6.0, 17, 17),
      Camera::lookAtParallel(Vec3d(3.0, 0.5, 0.5), Vec3d(0.5), Vec3d(0, 0, 1), 33.0 / 64.0, 0.1, 6.0, 33, 33),
      Camera::lookAtParallel(Vec3d(2.5, 2.5, 0.5), Vec3d(0.5), Vec3d(0, 0, 1), 17.0 / 32.0, 0.1, 6.0, 33, 17),
      Camera::lookAtParallel(Vec3d(2.5), Vec3d(0.5), Vec3d(0, 0, 1), 17.0 / 32.0, 0.1, 8.0, 33, 33),
  };
  for (size_t k = 0; k < std::size(cams); ++k)
    checkCamera(positiveCube(3), windowed(RenderMode::kIso, 1.0), cams[k], Limits{}, "lattice camera " + std::to_string(k));
}

// ---- the camera inside, the near plane cutting, zero-thickness clip boxes ------------------

TEST(HardCasesTet, CameraInsideTheMesh) {
  const Camera inside = Camera::lookAt(Vec3d(0.45, 0.52, 0.48), Vec3d(0.9, 0.7, 0.6), Vec3d(0, 0, 1), 70.0, 0.02, 5.0,
                                       48, 48);
  checkCamera(positiveCube(3), windowed(RenderMode::kIso, 1.0), inside, Limits{}, "inside");
  // The eye exactly on a shared vertex, looking along a lattice edge.
  const Camera onVertex = Camera::lookAt(Vec3d(0.5), Vec3d(1.0, 0.5, 0.5), Vec3d(0, 0, 1), 60.0, 0.0625, 5.0, 48, 48);
  checkCamera(positiveCube(3), windowed(RenderMode::kIso, 1.0), onVertex, Limits{}, "on vertex");
}

TEST(HardCasesTet, NearPlaneCutsTheMesh) {
  // Obliquely; and exactly on the lattice plane z = 0.75 (looking straight down).
  checkCamera(positiveCube(3), windowed(RenderMode::kIso, 1.0),
              Camera::lookAt(Vec3d(0.6, 0.4, 2.2), Vec3d(0.5), Vec3d(0, 1, 0), 40.0, 1.5, 6.0, 48, 48), Limits{},
              "near cut");
  checkCamera(positiveCube(3), windowed(RenderMode::kIso, 1.0),
              Camera::lookAt(Vec3d(0.5, 0.5, 2.0), Vec3d(0.5), Vec3d(0, 1, 0), 40.0, 1.25, 6.0, 48, 48), Limits{},
              "near on lattice plane");
}

TEST(HardCasesTet, ClipBoxesOfZeroThicknessShowNothing) {
  // A clip box without interior holds nothing in any mode: on a lattice plane, between
  // planes, on the mesh's face, zero on two axes; seen obliquely and edge-on (lattice rays
  // lying in the plane x = 0.25).
  const Box3d boxes[] = {Box3d{Vec3d(0.25, 0, 0), Vec3d(0.25, 1, 1)}, Box3d{Vec3d(0, 0.3, 0), Vec3d(1, 0.3, 1)},
                         Box3d{Vec3d(1, 0, 0), Vec3d(2, 1, 1)}, Box3d{Vec3d(0.25, 0.5, 0), Vec3d(0.25, 0.5, 1)}};
  const Camera cams[] = {orbit(0.4, 0.5),
                         Camera::lookAtParallel(Vec3d(0.5, 0.5, 3.0), Vec3d(0.5), Vec3d(0, 1, 0), 9.0 / 16.0, 0.1, 6.0, 9, 9)};
  Limits nothing;
  nothing.expectNothing = true;
  for (size_t b = 0; b < std::size(boxes); ++b)
    for (size_t c = 0; c < std::size(cams); ++c) {
      ObjectDesc o = windowed(RenderMode::kIso, 1.0);
      o.clipBox = boxes[b];
      checkCamera(positiveCube(3), o, cams[c], nothing, "box " + std::to_string(b) + " camera " + std::to_string(c));
    }
}

// ---- iso values on vertex values, plateaus, the field's extremes -------------------------

TEST(HardCasesTet, IsoExactlyAtVertexValuesPlateausAndExtremes) {
  const Camera cam = orbit(0.7, 0.4);
  // x + 2y takes multiples of 1/8 at the vertices: iso 0.5 runs through vertices, along
  // shared edges and faces.
  const auto linear = withField(*tetcube(3), [](const Vec3d& p) { return p.x + 2.0 * p.y; });
  checkCamera(linear, objectOf(RenderMode::kIso, 0.5), cam, Limits{}, "x + 2y at 0.5");
  // A plateau at the iso value: clamp(x, 0.25, 0.75) is 0.25 on every vertex with x <= 0.25.
  const auto plateau = withField(*tetcube(3), [](const Vec3d& p) { return std::clamp(p.x, 0.25, 0.75); });
  checkCamera(plateau, objectOf(RenderMode::kIso, 0.25), cam,
              {RenderMode::kIso, RenderMode::kSemiIsoAbove, RenderMode::kSemiIsoBelow}, Limits{}, "plateau at 0.25");
  checkCamera(plateau, objectOf(RenderMode::kIso, 0.75), orbit(2.5, -0.3),
              {RenderMode::kIso, RenderMode::kSemiIsoAbove, RenderMode::kSemiIsoBelow}, Limits{}, "plateau at 0.75");
  // The field's minimum and maximum: x is 0 on the face x = 0 and 1 on x = 1.
  const auto ramp = withField(*tetcube(3), [](const Vec3d& p) { return p.x; });
  checkCamera(ramp, objectOf(RenderMode::kIso, 0.0), orbit(3.0, 0.3),
              {RenderMode::kIso, RenderMode::kSemiIsoAbove, RenderMode::kSemiIsoBelow}, Limits{}, "x at 0");
  checkCamera(ramp, objectOf(RenderMode::kIso, 1.0), orbit(0.2, 0.3),
              {RenderMode::kIso, RenderMode::kSemiIsoAbove, RenderMode::kSemiIsoBelow}, Limits{}, "x at 1");
}

// ---- degenerate and odd tets ------------------------------------------------------------

// tetcube:2 with the lattice plane z = 1/2 moved to 1/4 + eps: a layer of tets eps thick
// (volume ratio eps / 0.25 to their neighbours) inside the mesh; the field (distance + 0.1)
// at the moved points, so it crosses the layer smoothly. (A field that jumps inside a tet
// thinner than float records can hold is not representable: such tets are flat, see
// SliverTets.)
std::shared_ptr<const TetMesh> sliverLayer(double eps) {
  auto m = std::make_shared<TetMesh>(*tetcube(2));
  for (auto& p : m->points)
    if (p.z == 0.5) p.z = 0.25 + eps;
  return withField(*m, [](const Vec3d& p) { return glm::length(p) + 0.1; });
}

TEST(HardCasesTet, SliverTets) {
  // Volumes 4e-6 and 1e-12 of their neighbours' (the mean tet volume). A float record cannot
  // hold a tet that thin: it is flat, never hit, and volume rays step over it (a re-entry
  // search), losing at most its thickness.
  for (double eps : {1e-6, 0.25e-12}) {
    const auto m = sliverLayer(eps);
    const std::string what = "sliver " + std::to_string(eps);
    checkCamera(m, windowed(RenderMode::kIso, 0.9), orbit(0.5, 0.6), Limits{}, what);
    // Looking along the layer (rays in its plane, z = 1/4 + eps).
    checkCamera(m, windowed(RenderMode::kIso, 0.9),
                Camera::lookAtParallel(Vec3d(3.0, 0.5, 0.25 + eps), Vec3d(0.5, 0.5, 0.25 + eps), Vec3d(0, 0, 1), 0.6, 0.1,
                                       6.0, 48, 48),
                Limits{}, what + " edge-on");
  }
}

TEST(HardCasesTet, InvertedTets) {
  // Every tet stored with negative orientation, and every other one.
  for (int every : {1, 2}) {
    auto m = std::make_shared<TetMesh>(*positiveCube(3));
    for (size_t t = 0; t < m->tets.size(); t += size_t(every)) std::swap(m->tets[t][0], m->tets[t][1]);
    m->buildNeighbors();
    checkCamera(m, windowed(RenderMode::kIso, 1.0), orbit(0.7, 0.4), Limits{}, "inverted 1/" + std::to_string(every));
  }
}

TEST(HardCasesTet, DuplicateVertices) {
  // (a) The points of the lattice plane x = 1/2 duplicated, the tets right of it on the copies:
  // the same geometry, but no neighbours across the plane (a seam the walk must re-enter
  // across; lostRays counts the seam, which is a crack in the topology: not checked).
  auto seam = std::make_shared<TetMesh>(*positiveCube(3));
  std::map<int32_t, int32_t> copyOf;
  for (size_t p = 0, n = seam->points.size(); p < n; ++p)
    if (seam->points[p].x == 0.5) {
      copyOf[int32_t(p)] = int32_t(seam->points.size());
      seam->points.push_back(seam->points[p]);
      seam->fields[0].values.push_back(seam->fields[0].values[p]);
    }
  for (auto& t : seam->tets) {
    Vec3d c(0.0);
    for (int32_t v : t) c += seam->points[size_t(v)] / 4.0;
    if (c.x > 0.5)
      for (int32_t& v : t)
        if (copyOf.count(v)) v = copyOf[v];
  }
  seam->buildNeighbors();
  seam->validate();
  Limits lim;
  lim.convex = false;
  checkCamera(seam, windowed(RenderMode::kIso, 1.0), orbit(0.3, 0.4), lim, "seam");
  // (b) Degenerate tets that repeat a vertex (no volume), added beside the real ones.
  auto degenerate = std::make_shared<TetMesh>(*positiveCube(3));
  const size_t n = degenerate->tets.size();
  for (size_t t = 0; t < n; t += 7) {
    const std::array<int32_t, 4> v = degenerate->tets[t];  // a copy: push_back reallocates
    degenerate->tets.push_back({v[0], v[0], v[1], v[2]});
    degenerate->tets.push_back({v[1], v[2], v[3], v[3]});
  }
  degenerate->buildNeighbors();
  degenerate->validate();
  checkCamera(degenerate, windowed(RenderMode::kIso, 1.0), orbit(0.3, 0.4), Limits{}, "repeated vertex ids");
}

TEST(HardCasesTet, NonConvexMeshesWithSeveralEntriesAndExits) {
  Limits lim;
  lim.convex = false;
  // A comb: two slabs removed, rays from the side enter and leave three times.
  const auto comb = without(*positiveCube(3), [](const Vec3d& c) {
    return ((c.x > 0.25 && c.x < 0.375) || (c.x > 0.625 && c.x < 0.75)) && c.z > 0.25;
  });
  checkCamera(comb, windowed(RenderMode::kIso, 1.0), orbit(0.05, 0.15), lim, "comb");
  // A hollow cube: the centre 4 x 4 x 4 sub-cubes removed, seen through a lattice axis.
  const auto hollow = without(*positiveCube(3), [](const Vec3d& c) {
    return c.x > 0.25 && c.x < 0.75 && c.y > 0.25 && c.y < 0.75 && c.z > 0.25 && c.z < 0.75;
  });
  checkCamera(hollow, windowed(RenderMode::kIso, 1.0),
              Camera::lookAtParallel(Vec3d(0.5, 0.5, 3.0), Vec3d(0.5), Vec3d(0, 1, 0), 17.0 / 32.0, 0.1, 6.0, 17, 17),
              lim, "hollow lattice");
  checkCamera(hollow, windowed(RenderMode::kIso, 1.0), orbit(0.6, 0.3), lim, "hollow");
}

TEST(HardCasesTet, OriginAtAMillion) {
  auto far = std::make_shared<TetMesh>(*positiveCube(3));
  for (auto& p : far->points) p += Vec3d(1e6);
  checkCamera(far, windowed(RenderMode::kIso, 1.0), orbit(0.7, 0.4, 2.6, 48, Vec3d(1e6 + 0.5)), Limits{}, "at 1e6");
}

// ---- NaN and Inf ------------------------------------------------------------------------

TEST(HardCasesTet, NanAndInfTetsAreEmptyInEveryMode) {
  // NaN, +Inf and -Inf on a few vertices each (every 37th, 41st, 43rd point).
  auto m = std::make_shared<TetMesh>(*positiveCube(3));
  const float inf = std::numeric_limits<float>::infinity();
  for (size_t p = 0; p < m->points.size(); ++p) {
    if (p % 37 == 5) m->fields[0].values[p] = std::nanf("");
    if (p % 41 == 7) m->fields[0].values[p] = inf;
    if (p % 43 == 9) m->fields[0].values[p] = -inf;
  }
  ASSERT_GT(m->fields[0].range().nonFinite, 20u);
  Limits lim;
  lim.convex = false;  // the empty tets are holes
  checkCamera(m, windowed(RenderMode::kIso, 1.0), orbit(0.7, 0.4), lim, "non-finite");
  checkCamera(m, windowed(RenderMode::kIso, 0.8),
              Camera::lookAtParallel(Vec3d(0.5, 0.5, 3.0), Vec3d(0.5), Vec3d(0, 1, 0), 17.0 / 32.0, 0.1, 6.0, 17, 17),
              lim, "non-finite lattice");
}

// ---- MIP maxima on shared vertices and faces --------------------------------------------

TEST(HardCasesTet, MipMaximaOnSharedVerticesAndFaces) {
  // Spikes on every 4th lattice vertex (shared by up to 24 tets), seen by lattice rays
  // through them and obliquely; and a ridge on the lattice plane x = 1/2 (shared faces).
  const auto spikes = withField(*tetcube(3), [](const Vec3d& p) {
    const auto on = [](double c) { return std::fmod(c * 8.0, 4.0) == 0.0; };
    return on(p.x) && on(p.y) && on(p.z) ? 1.0 + 0.1 * p.x : 0.2 + 0.05 * p.y;
  });
  const auto ridge = withField(*tetcube(3), [](const Vec3d& p) { return 1.0 - std::abs(p.x - 0.5) + 0.1 * p.z; });
  const Camera cams[] = {
      Camera::lookAtParallel(Vec3d(0.5, 0.5, 3.0), Vec3d(0.5), Vec3d(0, 1, 0), 9.0 / 16.0, 0.1, 6.0, 9, 9),
      Camera::lookAtParallel(Vec3d(2.5), Vec3d(0.5), Vec3d(0, 0, 1), 17.0 / 32.0, 0.1, 8.0, 33, 33),
      orbit(0.4, 0.3),
  };
  for (size_t c = 0; c < std::size(cams); ++c) {
    checkCamera(spikes, objectOf(RenderMode::kMip, 0.0), cams[c], {RenderMode::kMip}, Limits{}, "spikes " + std::to_string(c));
    checkCamera(ridge, objectOf(RenderMode::kMip, 0.0), cams[c], {RenderMode::kMip}, Limits{}, "ridge " + std::to_string(c));
  }
}

}  // namespace
}  // namespace rs
