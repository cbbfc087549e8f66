// Hard cases of numerical stability for the grid fast paths (issue 8): the kernels the
// server runs (accel auto: the minmax-opt and max-opt implicit kd-trees in packets of 8;
// for surfaces also single rays, the minmax tree and the DDA baseline; for MIP also the
// min/max trees) against the double-precision reference renderer (render/reference/), in
// every grid mode, on the inputs where float arithmetic breaks first. Each case is a named
// test; a failure is a bug in the kernels, the trees or the data code, not in the test.
//
// Stated tolerances (fast path vs reference), unless a case states its own:
//   iso, semi-iso-above, semi-iso-below: hit/miss mismatch <= 0.2 % of the pixels, depth
//     error p99 and p99.9 <= 1e-3 cells (the grid's smallest cell edge), colour PSNR >= 40 dB;
//   mip (exact maxima of the trees): hit mismatch <= 0.2 %, value error <= 2e-4 of the
//     field's range (float rounding plus one key step of the optimized trees), PSNR >= 40 dB
//     (MIP depth is not compared: a flat maximum has no well-defined position);
//   volume, xray: hit mismatch (alpha > 0 in one frame only) <= 5 % (faint rims: the
//     reference's 8x finer steps see values the coarse samples step over), colour PSNR >=
//     40 dB; where the half-cell midpoint samples are the limit (chords shorter than a step,
//     features thinner than a cell) >= 34 dB, and then both renderers at a quarter of the
//     step must reach 40 dB (the error is the sampling's and converges; see expectClose).
// Every case also checks that the reference shows something (a blank frame would pass
// trivially), or, where nothing is the defined result, that neither renderer shows anything.
//
// Other defined behaviour the cases pin down (grid_kernels.h): a clip box without interior
// draws nothing, and a ray that only touches the box (through an edge) sees nothing;
// denormal direction components are 0 (ray_packet.h); a ray in a grid plane belongs to the
// cells above it, on the grid's upper face to the last cells; a gradient that cancels to
// nothing (plateaus, checkerboards) faces the viewer.
//
// Defined behaviour of non-finite values (float fields): a cell with a NaN or +-Inf corner
// is empty in every mode (no surface, no MIP candidate, no volume or x-ray sample), and such
// values are left out of the field's range (the default window and transfer function).
// Inf is not "the extreme": trilinear interpolation of an Inf corner gives Inf or NaN across
// the whole cell, so there is no finite surface or value to show there. Kernels: grid_view.h
// (GridView::corners), grid_volume_simd.h, the trees' CellKeys (accel/grid/grid_trees.cpp);
// the reference: reference_renderer.h.
//
// Set RAYSTREAM_HARD_CASES_LOG=1 to print the measured errors of every comparison.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <functional>
#include <map>
#include <random>

#include "accel/accel_cache.h"
#include "data/source.h"
#include "render/kernels/grid/grid_factory.h"
#include "render/hard_cases_util.h"
#include "render/render_test_util.h"

namespace rs {
namespace {

using namespace hard_cases;

bool isSurface(RenderMode m) { return !isSemiTransparent(m); }

AccelCache& trees() {
  static AccelCache cache;
  return cache;
}

std::shared_ptr<const Volume> generated(const std::string& spec) {
  static std::map<std::string, std::shared_ptr<const Volume>> cache;
  auto& v = cache[spec];
  if (!v) v = openData(spec).volume;
  return v;
}

// A volume on the given planes with values f(x, y, z) at the points (integer types: rounded
// and clamped to the type's range).
std::shared_ptr<const Volume> makeVolume(const std::string& name, std::array<std::vector<double>, 3> planes,
                                         const std::function<double(double, double, double)>& f,
                                         ScalarType type = ScalarType::kFloat32) {
  auto v = std::make_shared<Volume>();
  v->source = name;
  for (size_t a = 0; a < 3; ++a) v->dims[a] = int64_t(planes[a].size());
  v->planes = std::move(planes);
  FieldData data = FieldData::allocate(type, uint64_t(v->pointCount()));
  visitScalar(type, [&](auto tag) {
    using T = decltype(tag);
    T* out = static_cast<T*>(data.mutableData());
    for (int64_t k = 0; k < v->dims[2]; ++k)
      for (int64_t j = 0; j < v->dims[1]; ++j)
        for (int64_t i = 0; i < v->dims[0]; ++i) {
          const double x = f(v->planes[0][size_t(i)], v->planes[1][size_t(j)], v->planes[2][size_t(k)]);
          T& o = out[(k * v->dims[1] + j) * v->dims[0] + i];
          if constexpr (std::is_floating_point_v<T>)
            o = T(x);
          else
            o = T(std::clamp(std::round(x), double(std::numeric_limits<T>::lowest()),
                             double(std::numeric_limits<T>::max())));
        }
  });
  v->fields.push_back(Field{"value", type, {data}});
  v->validate();
  return v;
}

std::vector<double> evenPlanes(int n, double lo, double step) {
  std::vector<double> p(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) p[size_t(i)] = lo + step * i;
  return p;
}

Camera orbit(double azimuth, double elevation, double distance, int size = 48, Vec3d target = Vec3d(0.0)) {
  const Vec3d eye = target + distance * Vec3d(std::cos(elevation) * std::cos(azimuth),
                                              std::cos(elevation) * std::sin(azimuth), std::sin(elevation));
  return Camera::lookAt(eye, target, Vec3d(0, 0, 1), 40.0, 0.05 * distance, 3.0 * distance, size, size);
}

struct Limits {
  double mismatch = 0.002, depthP99 = 1e-3, depthP999 = 1e-3, psnr = 40.0;  // surfaces
  double mipValue = 2e-4;                                  // MIP, of the range
  double volumeMismatch = 0.05, volumePsnr = 40.0;         // volume, x-ray
  double volumeFloor = 34.0;  // volume, x-ray below volumePsnr: the sampling's error, see expectClose
  bool expectNothing = false;  // the defined result is an empty frame
  double cell = 0.0;           // the depth unit; 0: the volume's smallest cell edge
};

// The fast paths a mode is checked on.
struct Variant {
  AccelKind accel;
  int packet;
};
std::vector<Variant> variantsOf(RenderMode m) {
  if (isSurface(m)) return {{AccelKind::kAuto, 8}, {AccelKind::kAuto, 1}, {AccelKind::kMinMax, 4}, {AccelKind::kNone, 8}};
  if (m == RenderMode::kMip) return {{AccelKind::kAuto, 8}, {AccelKind::kMinMaxOpt, 8}, {AccelKind::kMinMax, 8}};
  return {{AccelKind::kAuto, 8}};
}

// Checks one fast frame against the reference frame by the mode's tolerances. Volume and
// x-ray: the fast path's midpoint samples every half cell are coarse where a ray's chord is
// shorter than a step or a feature thinner than a cell (one-voxel sheets, checkerboards,
// rays through the box's edges); below volumePsnr the frame must still reach volumeFloor,
// and finer(4) (both renderers at a quarter of the step) must reach volumePsnr: the error
// is the sampling's, converging, not a kernel's.
void expectClose(const Frame& fast, const Frame& ref, const Camera& metric, double cell, double range,
                 RenderMode mode, const Limits& lim, const std::string& what,
                 const std::function<FrameError(double)>& finer = nullptr) {
  const FrameError e = compareFrames(fast, ref, metric, cell, range);
  if (logging()) {
    std::printf("[hard-case] %s: %s\n", what.c_str(), e.toJson().c_str());
    test::printFrameDifferences(fast, ref);
  }
  if (lim.expectNothing) {
    EXPECT_EQ(hits(fast), 0u) << what;
    EXPECT_EQ(hits(ref), 0u) << what;
    return;
  }
  EXPECT_GT(hits(ref), ref.pixelCount() / 50) << what << ": the reference shows nothing";
  if (isSurface(mode)) {
    EXPECT_LE(e.hitMismatchFrac, lim.mismatch) << what << " " << e.toJson();
    EXPECT_LE(e.depthErrP99, lim.depthP99) << what << " " << e.toJson();
    EXPECT_LE(e.depthErrP999, lim.depthP999) << what << " " << e.toJson();
    EXPECT_GE(e.psnrDb, lim.psnr) << what << " " << e.toJson();
  } else if (mode == RenderMode::kMip) {
    EXPECT_LE(e.hitMismatchFrac, lim.mismatch) << what << " " << e.toJson();
    EXPECT_LE(e.valueMaxAbs, lim.mipValue) << what << " " << e.toJson();
    EXPECT_GE(e.psnrDb, lim.psnr) << what << " " << e.toJson();
  } else {
    EXPECT_LE(e.hitMismatchFrac, lim.volumeMismatch) << what << " " << e.toJson();
    if (e.psnrDb >= lim.volumePsnr) return;
    EXPECT_GE(e.psnrDb, lim.volumeFloor) << what << " " << e.toJson();
    ASSERT_TRUE(finer) << what << " " << e.toJson();
    const FrameError f = finer(4.0);
    if (logging()) std::printf("[hard-case] %s at a quarter step: %s\n", what.c_str(), f.toJson().c_str());
    EXPECT_GE(f.psnrDb, lim.volumePsnr) << what << " at a quarter of the step " << f.toJson();
  }
}

double rangeOf(const Volume& v, const ObjectDesc& o) {
  const ValueRange& r = v.fieldStep(o.field, o.timeStep).range();
  return r.valid() && r.max > r.min ? r.max - r.min : 1.0;
}

std::string label(const std::string& what, RenderMode m, const Variant& v) {
  return what + " " + renderModeName(m) + " " + accelName(v.accel) + " p" + std::to_string(v.packet);
}

// Every mode of `modes` through the camera, each fast variant against one reference frame.
void checkCamera(const std::shared_ptr<const Volume>& v, ObjectDesc desc, const Camera& cam,
                 std::initializer_list<RenderMode> modes, const Limits& lim, const std::string& what) {
  const std::vector<Light> lights{Light{}};
  const double cell = lim.cell > 0.0 ? lim.cell : v->minCellSize();
  RenderOptions options;
  options.tileSize = 16;
  for (RenderMode m : modes) {
    desc.mode = m;
    const auto ref = makeReferenceObject(DataSet{v, nullptr}, desc, lights);
    const Frame rf = renderReference({ref.get()}, cam);
    for (const Variant& var : variantsOf(m)) {
      ObjectDesc d = desc;
      d.accel = var.accel;
      d.packet = var.packet;
      const auto fast = makeGridRenderer(v, d, lights, trees());
      const auto finer = [&](double k) {
        ObjectDesc fine = d;
        fine.volume.sampleStep /= k;
        const auto f = makeGridRenderer(v, fine, lights, trees());
        const auto r = makeReferenceObject(DataSet{v, nullptr}, fine, lights);
        return compareFrames(renderFrame({f.get()}, cam, options), renderReference({r.get()}, cam), cam, cell,
                             rangeOf(*v, d));
      };
      expectClose(renderFrame({fast.get()}, cam, options), rf, cam, cell, rangeOf(*v, d), m, lim, label(what, m, var),
                  finer);
    }
  }
}
void checkCamera(const std::shared_ptr<const Volume>& v, const ObjectDesc& desc, const Camera& cam, const Limits& lim,
                 const std::string& what) {
  checkCamera(v, desc, cam,
              {RenderMode::kIso, RenderMode::kSemiIsoAbove, RenderMode::kSemiIsoBelow, RenderMode::kMip,
               RenderMode::kVolume, RenderMode::kXray},
              lim, what);
}
// The surface modes only (further iso values of a case whose other modes ran already).
void checkSurfaces(const std::shared_ptr<const Volume>& v, const ObjectDesc& desc, const Camera& cam,
                   const Limits& lim, const std::string& what) {
  checkCamera(v, desc, cam, {RenderMode::kIso, RenderMode::kSemiIsoAbove, RenderMode::kSemiIsoBelow}, lim, what);
}

void checkRays(const std::shared_ptr<const Volume>& v, ObjectDesc desc, const RaySet& set, int w, int h,
               std::initializer_list<RenderMode> modes, const Limits& lim, const std::string& what) {
  const std::vector<Light> lights{Light{}};
  const RayGen gen = rayGen(set);
  // Depth errors of t along |dir| ~ 1: a parallel camera's rays have unit length.
  const Camera metric = Camera::lookAtParallel(Vec3d(0, 0, 1), Vec3d(0), Vec3d(0, 1, 0), 1.0, 0.1, 10.0, w, h);
  const double cell = (lim.cell > 0.0 ? lim.cell : v->minCellSize()) / double(glm::length(set.dir));
  for (RenderMode m : modes) {
    desc.mode = m;
    const auto ref = makeReferenceObject(DataSet{v, nullptr}, desc, lights);
    const Vec3d origin = v->bounds().lo;
    const Frame rf = test::traceRaysReference(*ref, gen, origin, w, h);
    for (const Variant& var : variantsOf(m)) {
      ObjectDesc d = desc;
      d.accel = var.accel;
      d.packet = var.packet;
      const auto fast = makeGridRenderer(v, d, lights, trees());
      ASSERT_EQ(fast->localOrigin(), origin);
      const auto finer = [&](double k) {
        ObjectDesc fine = d;
        fine.volume.sampleStep /= k;
        const auto f = makeGridRenderer(v, fine, lights, trees());
        const auto r = makeReferenceObject(DataSet{v, nullptr}, fine, lights);
        return compareFrames(test::traceRaysFast(*f, gen, w, h), test::traceRaysReference(*r, gen, origin, w, h),
                             metric, cell, rangeOf(*v, d));
      };
      expectClose(test::traceRaysFast(*fast, gen, w, h), rf, metric, cell, rangeOf(*v, d), m, lim,
                  label(what + " " + set.name, m, var), finer);
    }
  }
}

// ---- rays: exact zero, negative zero and tiny direction components ------------------------

// 16 x 17 x 16 points at spacing 1/8 from -1 (odd cell counts on x and z: the optimized
// trees pad those axes), a ball around an off-lattice centre. Local frame [0, 1.875] x
// [0, 2] x [0, 1.875]: origins at multiples of 1/16 lie on planes (even) or between them.
std::shared_ptr<const Volume> latticeBall() {
  static const auto v = makeVolume("lattice ball", {evenPlanes(16, -1.0, 0.125), evenPlanes(17, -1.0, 0.125),
                                                    evenPlanes(16, -1.0, 0.125)},
                                   [](double x, double y, double z) {
                                     return std::sqrt((x + 0.06) * (x + 0.06) + (y - 0.03) * (y - 0.03) +
                                                      (z + 0.0625) * (z + 0.0625));
                                   });
  return v;
}

TEST(HardCasesGrid, RayDirectionsWithZeroNegativeZeroAndTinyComponents) {
  const float s = 1.0f / 16.0f;
  // 33 x 33 origins cover [0, 2] in steps of 1/16, the boundary faces included: rays run
  // exactly along the grid's faces, along its planes and through its edges.
  const RaySet sets[] = {
      {"-z", Vec3f(0.0f, 0.0f, -1.0f), Vec3f(0.0f, 0.0f, 3.0f), Vec3f(s, 0, 0), Vec3f(0, s, 0)},
      {"-z with -0", Vec3f(-0.0f, -0.0f, -1.0f), Vec3f(0.0f, 0.0f, 3.0f), Vec3f(s, 0, 0), Vec3f(0, s, 0)},
      {"-z with 1e-30", Vec3f(1e-30f, -1e-30f, -1.0f), Vec3f(0.0f, 0.0f, 3.0f), Vec3f(s, 0, 0), Vec3f(0, s, 0)},
      {"+z with -0 and 1e-30", Vec3f(-0.0f, 1e-30f, 1.0f), Vec3f(0.0f, 0.0f, -1.0f), Vec3f(s, 0, 0), Vec3f(0, s, 0)},
      {"+x with -0 and 1e-30", Vec3f(1.0f, -0.0f, 1e-30f), Vec3f(-1.0f, 0.0f, 0.0f), Vec3f(0, s, 0), Vec3f(0, 0, s)},
      {"-y with -1e-30 and 0", Vec3f(-1e-30f, -1.0f, 0.0f), Vec3f(0.0f, 3.0f, 0.0f), Vec3f(s, 0, 0), Vec3f(0, 0, s)},
      {"-z with denormal 1e-40", Vec3f(1e-40f, -1e-40f, -1.0f), Vec3f(0.0f, 0.0f, 3.0f), Vec3f(s, 0, 0),
       Vec3f(0, s, 0)},
      // In the planes z = const (-0 along z), diagonally across x and y.
      {"in z planes", Vec3f(0.6f, 0.8f, -0.0f), Vec3f(-1.0f, -1.0f, 0.0f), Vec3f(0, s, 0), Vec3f(0, 0, s)},
      // Along the main diagonal through the lattice's vertices (origins 1 before z = 0).
      {"diagonal", Vec3f(0.5f, 0.5f, 0.5f), Vec3f(-1.0f, -1.0f, -1.0f), Vec3f(s, 0, 0), Vec3f(0, s, 0)},
  };
  for (const RaySet& set : sets) checkRays(latticeBall(), objectOf(RenderMode::kIso, 0.62), set, 33, 33,
                                           {RenderMode::kIso, RenderMode::kSemiIsoAbove, RenderMode::kSemiIsoBelow,
                                            RenderMode::kMip, RenderMode::kVolume, RenderMode::kXray},
                                           Limits{}, "ball");
}

// ---- rays along grid planes, edges and through vertices (camera pixel centres) ----------

TEST(HardCasesGrid, ParallelRaysOnTheLatticeOfPlanesEdgesAndVertices) {
  // gen:sphere:17 has planes at -1 + k/8. n pixels over a half height of n/16 put the pixel
  // centres at -1 + k/8 (rays along grid edges, through vertices); 2n-1 pixels over (2n-1)/32
  // halfway as well (through face centres, along planes).
  const auto v = generated("gen:sphere:17");
  const Camera cams[] = {
      Camera::lookAtParallel(Vec3d(0, 0, 3), Vec3d(0), Vec3d(0, 1, 0), 17.0 / 16.0, 0.5, 6.0, 17, 17),
      Camera::lookAtParallel(Vec3d(0, 0, 3), Vec3d(0), Vec3d(0, 1, 0), 33.0 / 32.0, 0.5, 6.0, 33, 33),
      Camera::lookAtParallel(Vec3d(-3, 0, 0), Vec3d(0), Vec3d(0, 0, 1), 33.0 / 32.0, 0.5, 6.0, 33, 33),
      // Along the main diagonal (the centre pixel through the vertex at the origin) and along a
      // face diagonal inside the planes z = -1 + k/8.
      Camera::lookAtParallel(Vec3d(3, 3, 3), Vec3d(0), Vec3d(0, 0, 1), 33.0 / 32.0, 0.5, 9.0, 33, 33),
      Camera::lookAtParallel(Vec3d(3, 3, 0), Vec3d(0), Vec3d(0, 0, 1), 17.0 / 16.0, 0.5, 9.0, 33, 17),
  };
  for (size_t k = 0; k < std::size(cams); ++k)
    checkCamera(v, objectOf(RenderMode::kIso, 0.6), cams[k], Limits{}, "sphere:17 camera " + std::to_string(k));
}

// ---- the camera inside the data, the near plane cutting it, zero-thickness clip boxes ----

TEST(HardCasesGrid, CameraInsideTheData) {
  const Camera inside = Camera::lookAt(Vec3d(0.05, 0.02, 0.01), Vec3d(1, 0.3, 0.2), Vec3d(0, 0, 1), 70, 0.01, 5, 48, 48);
  checkCamera(generated("gen:marschner-lobb:25"), objectOf(RenderMode::kIso, 0.5), inside, Limits{}, "ML inside");
  // The eye exactly on a grid vertex (the centre of gen:sphere:17), looking along an axis.
  const Camera onVertex = Camera::lookAt(Vec3d(0.0), Vec3d(1, 0, 0), Vec3d(0, 0, 1), 60, 0.125, 5, 48, 48);
  checkCamera(generated("gen:sphere:17"), objectOf(RenderMode::kIso, 0.7), onVertex, Limits{}, "sphere on vertex");
}

TEST(HardCasesGrid, NearPlaneCutsTheData) {
  // Oblique cut; and the near plane exactly on the grid plane z = 0.25 (k = 10 of 17).
  const Camera cut = Camera::lookAt(Vec3d(0.3, -0.2, 2.5), Vec3d(0), Vec3d(0, 1, 0), 40, 2.2, 6, 48, 48);
  checkCamera(generated("gen:marschner-lobb:25"), objectOf(RenderMode::kIso, 0.5), cut, Limits{}, "ML near cut");
  const Camera onPlane = Camera::lookAt(Vec3d(0, 0, 3), Vec3d(0), Vec3d(0, 1, 0), 40, 2.75, 6, 48, 48);
  checkCamera(generated("gen:sphere:17"), objectOf(RenderMode::kIso, 0.7), onPlane, Limits{}, "sphere near on plane");
}

TEST(HardCasesGrid, ClipBoxesOfZeroThicknessShowNothing) {
  // A clip box without interior holds nothing in any mode, as in the tet kernels: at a grid
  // plane, inside a cell, on the grid's face, zero on two axes; seen obliquely and edge-on
  // (lattice rays lying in the box's plane x = 0.25).
  const auto v = generated("gen:sphere:17");
  const Box3d boxes[] = {Box3d{Vec3d(0.25, -1, -1), Vec3d(0.25, 1, 1)}, Box3d{Vec3d(-1, 0.3, -1), Vec3d(1, 0.3, 1)},
                         Box3d{Vec3d(1, -1, -1), Vec3d(2, 1, 1)}, Box3d{Vec3d(-0.5, 0.25, -1), Vec3d(-0.5, 0.25, 1)}};
  const Camera cams[] = {orbit(0.7, 0.4, 3.0),
                         Camera::lookAtParallel(Vec3d(0, 0, 3), Vec3d(0), Vec3d(0, 1, 0), 17.0 / 16.0, 0.5, 6.0, 17, 17)};
  Limits nothing;
  nothing.expectNothing = true;
  for (size_t b = 0; b < std::size(boxes); ++b)
    for (size_t c = 0; c < std::size(cams); ++c) {
      ObjectDesc o = objectOf(RenderMode::kIso, 0.6);
      o.clipBox = boxes[b];
      checkCamera(v, o, cams[c], nothing, "box " + std::to_string(b) + " camera " + std::to_string(c));
    }
}

// ---- iso values on voxel values, plateaus, the data's extremes, thin sheets, checkers ----

TEST(HardCasesGrid, IsoExactlyEqualToVoxelValues) {
  // gen:ramp:17 holds (x + 1) / 2 = k / 16 exactly: iso 0.5 is the grid plane x = 0 itself
  // (every point of it a voxel value), iso 0.25 the plane x = -0.5. uint8: 0.5 quantizes to
  // 128 on the plane x = 0 (lround(127.5)).
  const Camera cam = orbit(0.5, 0.4, 3.0);
  checkCamera(generated("gen:ramp:17"), objectOf(RenderMode::kIso, 0.5), cam, Limits{}, "ramp iso 0.5");
  checkSurfaces(generated("gen:ramp:17"), objectOf(RenderMode::kIso, 0.25), cam, Limits{}, "ramp iso 0.25");
  checkSurfaces(generated("gen:ramp:17:type=uint8"), objectOf(RenderMode::kIso, 128), cam, Limits{}, "ramp u8 iso 128");
  // A ball quantized to uint8: iso on a value several points hold.
  checkCamera(generated("gen:sphere:17:type=uint8"), objectOf(RenderMode::kIso, 128), orbit(1.1, 0.3, 3.0), Limits{},
              "sphere u8 iso 128");
}

TEST(HardCasesGrid, PlateausAtTheIsoValue) {
  // gen:plateau: exactly 0.5 on the shell 0.3 <= r <= 0.6; float and uint8 (128 there).
  // Where float rounding decides in which cell a zero starts, a hit may move along the
  // plateau: depth p99.9 <= 0.02 cells (as grid_kernels_test.cpp).
  Limits lim;
  lim.depthP999 = 0.02;
  checkCamera(generated("gen:plateau:25"), objectOf(RenderMode::kIso, 0.5), orbit(0.3, 0.2, 3.0), lim, "plateau");
  checkCamera(generated("gen:plateau:25:type=uint8"), objectOf(RenderMode::kIso, 128), orbit(2.3, -0.5, 3.0),
              {RenderMode::kIso, RenderMode::kSemiIsoAbove, RenderMode::kSemiIsoBelow}, lim, "plateau u8");
}

TEST(HardCasesGrid, IsoAtTheMinimumAndTheMaximum) {
  // ramp: the minimum 0 is the face x = -1, the maximum 1 the face x = 1 (surfaces on the
  // grid's boundary); sphere:17: the minimum 0 is the single vertex at the centre, the
  // maximum sqrt(3) the eight corners (points: next to nothing is hit, by either).
  const Camera cam = orbit(0.4, 0.3, 3.0);
  for (double iso : {0.0, 1.0})
    checkSurfaces(generated("gen:ramp:17"), objectOf(RenderMode::kIso, iso), orbit(iso == 0.0 ? 3.0 : 0.2, 0.3, 3.0),
                  Limits{}, "ramp iso " + std::to_string(int(iso)));
  const auto ball = generated("gen:sphere:17");
  const double lo = ball->fieldStep("", 0).range().min, hi = ball->fieldStep("", 0).range().max;
  checkCamera(ball, objectOf(RenderMode::kSemiIsoAbove, lo), cam, {RenderMode::kSemiIsoAbove}, Limits{}, "sphere above min");
  checkCamera(ball, objectOf(RenderMode::kSemiIsoBelow, hi), cam, {RenderMode::kSemiIsoBelow}, Limits{}, "sphere below max");
  Limits nothing;
  nothing.expectNothing = true;  // points: no pixel centre's ray passes exactly through them
  checkCamera(ball, objectOf(RenderMode::kIso, lo), cam, {RenderMode::kIso, RenderMode::kSemiIsoBelow}, nothing,
              "sphere at min");
  checkCamera(ball, objectOf(RenderMode::kIso, hi), cam, {RenderMode::kIso, RenderMode::kSemiIsoAbove}, nothing,
              "sphere at max");
}

TEST(HardCasesGrid, OneVoxelThinSheets) {
  // gen:sheet:17: 1 on the plane z = 0 (k = 8: also the trees' root split), 0 elsewhere.
  // iso 1 and semi-above 1 touch the sheet (a surface of zero thickness exactly on the
  // plane); semi-below 0 is everything but the sheet's plane.
  const auto sheet = generated("gen:sheet:17");
  const Camera cam = orbit(0.3, 0.6, 3.0);
  checkCamera(sheet, objectOf(RenderMode::kIso, 0.5), cam, Limits{}, "sheet 0.5");
  checkSurfaces(sheet, objectOf(RenderMode::kIso, 1.0), cam, Limits{}, "sheet 1");
  checkCamera(sheet, objectOf(RenderMode::kSemiIsoBelow, 0.0), cam, {RenderMode::kSemiIsoBelow}, Limits{}, "sheet below 0");
  // uint16 full range: 65535 on the sheet, 0 elsewhere; iso at the top of the type and
  // halfway, semi-below at 0.
  const auto u16 = generated("gen:sheet:17:type=uint16");
  for (double iso : {65535.0, 32768.0})
    checkSurfaces(u16, objectOf(RenderMode::kIso, iso), cam, Limits{}, "sheet u16 " + std::to_string(int(iso)));
  checkCamera(u16, objectOf(RenderMode::kSemiIsoBelow, 0.0), cam, {RenderMode::kSemiIsoBelow}, Limits{}, "sheet u16 below 0");
}

TEST(HardCasesGrid, Checkerboards) {
  // 0 and 1 on alternate points, odd (9) and even (10) point counts. Inside a cell the field
  // is 0.5 + c (1 - 2u)(1 - 2v)(1 - 2w): the iso 0.5 surface is the cell's three mid planes,
  // and a ray through a line where two of them meet has a double root, a touch without a
  // sign change that float and double round to opposite sides. Such rays (one or two pixels
  // here) find the next crossing instead, up to a cell further: depth p99 <= 1e-3 cells,
  // p99.9 <= 0.01 cells, and since one such pixel alone costs ~4 dB of a 48 x 48 frame's
  // PSNR, colour >= 34 dB.
  Limits lim;
  lim.depthP999 = 0.01;
  lim.psnr = 34.0;
  for (const char* spec : {"gen:checker:9", "gen:checker:10"})
    checkCamera(generated(spec), objectOf(RenderMode::kIso, 0.5), orbit(0.6, 0.5, 3.0), lim, spec);
}

// ---- shapes of grids -------------------------------------------------------------------

TEST(HardCasesGrid, TwoPointsAlongAnAxis) {
  // One layer of cells; a single cell (2 x 2 x 2: one leaf, the optimized trees all padding;
  // volume and x-ray sample it every 1/20 of the cell instead of every half: two or three
  // samples a ray would measure the midpoint rule, not the kernels).
  const Camera cam = orbit(0.5, 0.9, 3.0);
  checkCamera(generated("gen:ramp:20x17x2:dir=x"), objectOf(RenderMode::kIso, 0.3), cam, Limits{}, "ramp 20x17x2");
  checkCamera(generated("gen:sphere:2x9x9"), objectOf(RenderMode::kIso, 1.2), orbit(0.3, 0.3, 3.0), Limits{}, "sphere 2x9x9");
  checkCamera(generated("gen:marschner-lobb:9x2x9"), objectOf(RenderMode::kIso, 0.4), orbit(1.4, 0.3, 3.0), Limits{},
              "ML 9x2x9");
  ObjectDesc one = objectOf(RenderMode::kIso, 0.3);
  one.volume.sampleStep = 0.05;
  checkCamera(generated("gen:ramp:2:dir=y"), one, orbit(0.3, 0.5, 3.0), Limits{}, "one cell");
}

TEST(HardCasesGrid, OddAndPrimeDims) {
  checkCamera(generated("gen:marschner-lobb:7x11x13"), objectOf(RenderMode::kIso, 0.5), orbit(0.4, 0.5, 3.2), Limits{},
              "ML 7x11x13");
  // Odd cell counts on every axis: the optimized trees pad every axis.
  checkCamera(generated("gen:sphere:8x12x14:type=uint16"), objectOf(RenderMode::kIso, 0.7 * 65535), orbit(2.2, -0.4, 3.2),
              Limits{}, "sphere 8x12x14 u16");
}

TEST(HardCasesGrid, HugeAnisotropy) {
  // Cells of 0.01 x 0.01 x 100 (17 x 17 x 5 points: 0.16 x 0.16 x 400), a ball in grid
  // coordinates (an ellipsoid 2500 times longer than wide). Seen down the long axis, along
  // it at a slant of 1/600 (the rays cross the thin cells as often as the long ones), and
  // from the side across the thin cells. Depth is in units of the long cell edge (100):
  // t is a float of up to 800 whose ulp alone is 6e-3 short cells. Volume and x-ray sample
  // every 200 short cells (the default half cell would be 80 000 samples a ray).
  const auto v = makeVolume("anisotropic", {evenPlanes(17, 0.0, 0.01), evenPlanes(17, 0.0, 0.01), evenPlanes(5, 0.0, 100.0)},
                            [](double x, double y, double z) {
                              const double u = x / 0.08 - 1.0, w = y / 0.08 - 1.0, s = z / 200.0 - 1.0;
                              return std::sqrt(u * u + w * w + s * s);
                            });
  Limits lim;
  lim.cell = 100.0;
  ObjectDesc o = objectOf(RenderMode::kIso, 0.7);
  o.volume.sampleStep = 200.0;
  const Vec3d centre(0.08, 0.08, 200);
  const Camera down = Camera::lookAtParallel(Vec3d(0.08, 0.08, 450), Vec3d(0.08, 0.08, 0), Vec3d(0, 1, 0), 0.09, 1.0,
                                             600.0, 32, 32);
  checkCamera(v, o, down, lim, "anisotropic down z");
  const Camera slant = Camera::lookAtParallel(centre + 600.0 * Vec3d(0.0016, 0.001, 1.0), centre, Vec3d(0, 1, 0), 0.12,
                                              1.0, 1000.0, 32, 32);
  checkCamera(v, o, slant, lim, "anisotropic slant");
  const Camera side = Camera::lookAtParallel(Vec3d(2.0, 0.08, 250), Vec3d(0.08, 0.08, 250), Vec3d(0, 0, 1), 0.1, 0.5,
                                             4.0, 32, 32);
  lim.cell = 0.0;  // across the thin cells: the short edge, and the default sampling step
  checkCamera(v, objectOf(RenderMode::kIso, 0.7), side, lim, "anisotropic side");
}

TEST(HardCasesGrid, NonUniformRectilinearPlanes) {
  // Seeded random spacings over three orders of magnitude between neighbours, a smooth
  // field; and the generators' graded grid. Volume and x-ray take the scalar sampler here
  // (the SIMD one needs uniform planes).
  std::mt19937 rng(8);
  std::uniform_real_distribution<double> u(0.0, std::log(1000.0));
  std::array<std::vector<double>, 3> planes;
  for (auto& p : planes) {
    p = {0.0};
    for (int i = 1; i < 15; ++i) p.push_back(p.back() + std::exp(u(rng)));
    for (double& x : p) x = -1.0 + 2.0 * x / p.back();
  }
  const auto v = makeVolume("random planes", planes, [](double x, double y, double z) {
    return std::sqrt(x * x + 0.8 * y * y + 1.3 * z * z) + 0.1 * std::sin(5.0 * x);
  });
  // Cells differ 1000-fold, and a hit's error scales with its cell: depth in units of the
  // mean cell edge (2/14). Volume and x-ray step a quarter of it (the default half of the
  // smallest cell would be 200 times finer).
  Limits lim;
  lim.cell = 2.0 / 14.0;
  ObjectDesc o = objectOf(RenderMode::kIso, 0.6);
  o.volume.sampleStep = 0.25 * lim.cell / v->minCellSize();
  checkCamera(v, o, orbit(0.8, 0.4, 3.2), lim, "random planes");
  checkCamera(generated("gen:marschner-lobb:20:grid=nonuniform"), objectOf(RenderMode::kIso, 0.5), orbit(2.0, -0.4, 3.4),
              Limits{}, "ML nonuniform");
}

// Issue 23: planes geometric along x (cells grow 1.03-fold, the largest 18x the smallest),
// a sinusoidal perturbation along y, uniform z; a ball's distance field whose iso surface
// crosses cells of every size. Depth in units of the smallest cell, the bench's metric. At
// silhouettes a ray grazes the surface: the float ray and the float cubic put those pixels up
// to 5e-3 smallest cells off until grazing hits were polished in double
// (GridKernelBase::polishedDepth); the ray traversal and its cells are the fast path's.
TEST(HardCasesGrid, StronglyGradedPlanes) {
  std::array<std::vector<double>, 3> planes;
  double x = 0.0, step = 1.0;
  for (int i = 0; i < 97; ++i, x += step, step *= 1.03) planes[0].push_back(x);
  for (double& p : planes[0]) p = -1.0 + 2.0 * p / planes[0].back();
  for (int j = 0; j < 81; ++j) {
    const double u = -1.0 + 2.0 * j / 80.0;
    planes[1].push_back(u + 0.35 * (2.0 / 80.0) * std::sin(3.0 * M_PI * u));
  }
  planes[2] = evenPlanes(61, -1.0, 2.0 / 60.0);
  const auto v = makeVolume("graded planes", planes, [](double px, double py, double pz) {
    return std::sqrt((px - 0.13) * (px - 0.13) + (py + 0.07) * (py + 0.07) + (pz - 0.05) * (pz - 0.05));
  });
  for (const RenderMode mode : {RenderMode::kIso, RenderMode::kSemiIsoAbove})
    checkCamera(v, objectOf(mode, 0.6), orbit(0.7, 0.35, 3.4, 160), {mode}, Limits{}, "graded planes");
}

TEST(HardCasesGrid, OriginsAtAMillion) {
  const Vec3d c(1e6);
  checkCamera(generated("gen:marschner-lobb:17:origin=1000000"), objectOf(RenderMode::kIso, 0.5),
              orbit(0.4, 0.5, 3.5, 48, c), Limits{}, "ML at 1e6");
  checkCamera(generated("gen:sphere:17:origin=1000000,grid=nonuniform"), objectOf(RenderMode::kIso, 0.6),
              orbit(2.4, -0.3, 3.2, 48, c), Limits{}, "sphere at 1e6 nonuniform");
}

// ---- integer full ranges, NaN and Inf -----------------------------------------------------

TEST(HardCasesGrid, IntegerFullRanges) {
  // uint16 0 .. 65535 (the ramp spans the type; the ball saturates at 65535 beyond r = 1:
  // a plateau at the type's maximum), iso at both ends; int16 -32768 .. 32767.
  const auto ramp = generated("gen:ramp:17:type=uint16");
  checkSurfaces(ramp, objectOf(RenderMode::kIso, 65535), orbit(0.2, 0.3, 3.0), Limits{}, "ramp u16 at 65535");
  checkSurfaces(ramp, objectOf(RenderMode::kIso, 0), orbit(3.0, 0.3, 3.0), Limits{}, "ramp u16 at 0");
  const auto ball = generated("gen:sphere:17:type=uint16");
  Limits plateau;
  plateau.depthP999 = 0.02;  // the saturated region is a plateau at the iso value
  checkCamera(ball, objectOf(RenderMode::kIso, 65535), orbit(0.7, 0.5, 3.0), plateau, "sphere u16 at 65535");
  const auto i16 = generated("gen:ramp:17:type=int16");
  checkSurfaces(i16, objectOf(RenderMode::kIso, -32768), orbit(3.0, 0.3, 3.0), Limits{}, "ramp i16 at -32768");
  checkSurfaces(i16, objectOf(RenderMode::kIso, 32767), orbit(0.2, 0.3, 3.0), Limits{}, "ramp i16 at 32767");
}

std::shared_ptr<const Volume> nonFiniteBall() {
  // A ball with 2 % of its points NaN, +Inf or -Inf (seeded), one whole plane of NaN and a
  // +Inf line.
  static const auto v = [] {
    std::mt19937 rng(88);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    const double inf = std::numeric_limits<double>::infinity();
    return makeVolume("non-finite ball", {evenPlanes(17, -1.0, 0.125), evenPlanes(17, -1.0, 0.125), evenPlanes(17, -1.0, 0.125)},
                      [&](double x, double y, double z) {
                        const double r = u(rng);
                        if (r < 0.007) return std::nan("");
                        if (r < 0.014) return inf;
                        if (r < 0.02) return -inf;
                        if (z == 0.25) return std::nan("");
                        if (x == -0.5 && y == 0.125) return inf;
                        return std::sqrt(x * x + y * y + z * z);
                      });
  }();
  return v;
}

TEST(HardCasesGrid, NanAndInfCellsAreEmptyInEveryMode) {
  const auto v = nonFiniteBall();
  ASSERT_GT(v->fieldStep("", 0).range().nonFinite, 100u);
  // The window and transfer function come from the finite values only.
  EXPECT_TRUE(std::isfinite(v->fieldStep("", 0).range().max));
  checkCamera(v, objectOf(RenderMode::kIso, 0.7), orbit(0.3, 0.4, 3.0), Limits{}, "non-finite ball");
  checkCamera(v, objectOf(RenderMode::kIso, 0.9), orbit(2.0, -0.7, 3.0), Limits{}, "non-finite ball 2");
  // Explicit rays along the lattice, through the NaN plane edge-on.
  const float s = 1.0f / 16.0f;
  checkRays(v, objectOf(RenderMode::kIso, 0.7),
            RaySet{"+x", Vec3f(1.0f, -0.0f, 0.0f), Vec3f(-1.0f, 0.0f, 0.0f), Vec3f(0, s, 0), Vec3f(0, 0, s)}, 33, 33,
            {RenderMode::kIso, RenderMode::kSemiIsoAbove, RenderMode::kSemiIsoBelow, RenderMode::kMip,
             RenderMode::kVolume, RenderMode::kXray},
            Limits{}, "non-finite ball");
  // A field of nothing but NaN: nothing, anywhere.
  const auto nan = makeVolume("nan", {evenPlanes(5, 0, 1), evenPlanes(6, 0, 1), evenPlanes(7, 0, 1)},
                              [](double, double, double) { return std::nan(""); });
  Limits nothing;
  nothing.expectNothing = true;
  checkCamera(nan, objectOf(RenderMode::kIso, 0.5), orbit(0.3, 0.4, 12.0, 32, Vec3d(2, 2.5, 3)), nothing, "all NaN");
}

// ---- MIP maxima on leaf and cell boundaries ---------------------------------------------

TEST(HardCasesGrid, MipMaximaOnLeafAndCellBoundaries) {
  // Maxima exactly on grid vertices and planes, where a ray's maximum is at a cell's (and
  // a tree node's) boundary, and lattice rays pass through them: isolated spikes on every
  // 4th vertex (the even splits' planes), the sheet on the root's split plane, the ramp
  // (every ray's maximum at its exit), and the checkerboard.
  const auto spikes = makeVolume("spikes", {evenPlanes(17, -1.0, 0.125), evenPlanes(17, -1.0, 0.125),
                                            evenPlanes(17, -1.0, 0.125)},
                                 [](double x, double y, double z) {
                                   const auto on = [](double c) { return std::fmod(std::abs(c) * 8.0, 4.0) == 0.0; };
                                   return on(x) && on(y) && on(z) ? 1.0 + 0.1 * x : 0.2 + 0.05 * y;
                                 });
  const Camera cams[] = {
      Camera::lookAtParallel(Vec3d(0, 0, 3), Vec3d(0), Vec3d(0, 1, 0), 17.0 / 16.0, 0.5, 6.0, 17, 17),
      Camera::lookAtParallel(Vec3d(3, 3, 3), Vec3d(0), Vec3d(0, 0, 1), 33.0 / 32.0, 0.5, 9.0, 33, 33),
      orbit(0.4, 0.3, 3.0),
  };
  for (size_t c = 0; c < std::size(cams); ++c) {
    const std::string cam = " camera " + std::to_string(c);
    checkCamera(spikes, objectOf(RenderMode::kMip, 0.0), cams[c], {RenderMode::kMip}, Limits{}, "spikes" + cam);
    checkCamera(generated("gen:sheet:17"), objectOf(RenderMode::kMip, 0.0), cams[c], {RenderMode::kMip}, Limits{}, "sheet" + cam);
    checkCamera(generated("gen:ramp:17:type=uint8"), objectOf(RenderMode::kMip, 0.0), cams[c], {RenderMode::kMip}, Limits{},
                "ramp u8" + cam);
    checkCamera(generated("gen:checker:16"), objectOf(RenderMode::kMip, 0.0), cams[c], {RenderMode::kMip}, Limits{},
                "checker" + cam);
  }
}

}  // namespace
}  // namespace rs
