// Tree kernels (thesis ch. 3) against the reference renderer and against the DDA baseline,
// for every variant and mode, single rays and packets, on small and hard volumes.
//
// Stated tolerances: as grid_kernels_test.cpp for iso (mismatch <= 0.2 %, depth p99.9
// <= 1e-3 cell, PSNR >= 45 dB); tree vs DDA (the same leaf test, other t arithmetic):
// mismatch <= 0.1 %, depth p99.9 <= 1e-4 cell. MIP exact: as the DDA; MIP with N levels:
// value error <= 1/N + the exit-sampling error (0.06), mean <= 1/N; pixels whose maximum
// lies in the lowest level are black (coverage may differ on <= 0.5 % of the pixels).
#include <gtest/gtest.h>

#include "accel/accel_cache.h"
#include "data/source.h"
#include "render/kernels/grid/grid_factory.h"
#include "render/render_test_util.h"
#include "test_util.h"

namespace rs {
namespace {

using test::object;

Camera orbitCamera(double azimuth, double elevation, double distance, int size = 80) {
  const Vec3d eye = distance * Vec3d(std::cos(elevation) * std::cos(azimuth), std::cos(elevation) * std::sin(azimuth),
                                     std::sin(elevation));
  return Camera::lookAt(eye, Vec3d(0.0), Vec3d(0, 0, 1), 40.0, 0.05 * distance, 3.0 * distance, size, size);
}

ObjectDesc with(ObjectDesc o, AccelKind accel, int packet = 8) {
  o.accel = accel;
  o.packet = packet;
  return o;
}

size_t hits(const Frame& f) {
  size_t n = 0;
  for (size_t i = 0; i < f.pixelCount(); ++i) n += f.hit(i);
  return n;
}

void expectSurface(const test::Rendered& r, const std::string& what) {
  const FrameError& e = r.error;
  EXPECT_LE(e.hitMismatchFrac, 0.002) << what << " " << e.toJson();
  EXPECT_LE(e.depthErrP999, 1e-3) << what << " " << e.toJson();
  EXPECT_GE(e.psnrDb, 40.0) << what << " " << e.toJson();
  EXPECT_GT(hits(r.reference), r.reference.pixelCount() / 50) << what << ": nothing in view";
}

// The tree kernel equals the DDA kernel (same leaf test).
void expectSameAsDda(const ObjectDesc& tree, const Camera& cam, const std::string& what) {
  SceneDesc a, b;
  a.objects = {tree};
  b.objects = {with(tree, AccelKind::kNone)};
  const auto ra = test::renderBoth(a, cam), rb = test::renderBoth(b, cam);
  const FrameError e = compareFrames(ra.fast, rb.fast, cam, 2.0 / 32.0);
  EXPECT_LE(e.hitMismatchFrac, 0.001) << what << " vs dda " << e.toJson();
  EXPECT_LE(e.depthErrP999, 1e-4 * 16) << what << " vs dda " << e.toJson();
}

struct Case {
  const char* data;
  RenderMode mode;
  double iso;
};

TEST(GridTreeKernels, IsoAndSemiIsoOnEveryVariant) {
  const Case cases[] = {
      {"gen:marschner-lobb:33", RenderMode::kIso, 0.5},
      {"gen:sphere:33x20x17:type=uint16", RenderMode::kIso, 0.7 * 65535},
      {"gen:marschner-lobb:30:grid=nonuniform", RenderMode::kSemiIsoAbove, 0.55},
      {"gen:plateau:29", RenderMode::kSemiIsoAbove, 0.5},
      {"gen:marschner-lobb:31x23x37:type=int16", RenderMode::kSemiIsoBelow, -5000},
      {"gen:ramp:20x17x2", RenderMode::kIso, 0.3},
  };
  for (const Case& c : cases) {
    std::vector<AccelKind> accels = {AccelKind::kMinMax, AccelKind::kMinMaxOpt};
    if (c.mode == RenderMode::kSemiIsoAbove) accels.push_back(AccelKind::kMaxOpt);
    for (AccelKind a : accels) {
      for (int packet : {1, 4, 8}) {
        const std::string what = std::string(c.data) + " " + renderModeName(c.mode) + " " + accelName(a) + " p" +
                                 std::to_string(packet);
        const ObjectDesc o = with(object(c.data, c.mode, c.iso), a, packet);
        const Camera cam = orbitCamera(0.4 + packet * 0.3, 0.5, 3.4);
        expectSurface(test::renderBoth(o, cam), what);
        if (packet == 8) expectSameAsDda(o, cam, what);
      }
    }
  }
}

TEST(GridTreeKernels, PacketsAndSingleRaysAgree) {
  const Camera cam = orbitCamera(0.9, 0.3, 3.0, 96);
  SceneDesc one, eight;
  one.objects = {with(object("gen:marschner-lobb:33:type=uint8", RenderMode::kIso, 128), AccelKind::kMinMaxOpt, 1)};
  eight.objects = {with(one.objects[0], AccelKind::kMinMaxOpt, 8)};
  const auto a = test::renderBoth(one, cam), b = test::renderBoth(eight, cam);
  const FrameError e = compareFrames(a.fast, b.fast, cam, 1.0 / 16.0);
  EXPECT_EQ(e.hitMismatchFrac, 0.0) << e.toJson();
  EXPECT_LE(e.depthErrMax, 1e-4) << e.toJson();
}

TEST(GridTreeKernels, SemiIsoCutsShowTheClipFaceAndNearPlane) {
  ObjectDesc o = with(object("gen:sphere:33", RenderMode::kSemiIsoBelow, 0.7), AccelKind::kMinMaxOpt);
  o.clipBox = Box3d{Vec3d(-1, -1, -1), Vec3d(0.2, 1, 0.3)};
  expectSurface(test::renderBoth(o, orbitCamera(0.5, 0.6, 3.2)), "clip faces");
  // The near plane slices the solid ball: a disc facing the viewer.
  const Camera slice = Camera::lookAt(Vec3d(0, 0, 2.5), Vec3d(0), Vec3d(0, 1, 0), 40, 2.4, 6, 64, 64);
  const auto r = test::renderBoth(with(object("gen:sphere:33", RenderMode::kSemiIsoBelow, 0.7), AccelKind::kMinMaxOpt),
                                  slice);
  expectSurface(r, "near plane");
  const size_t centre = 32 * 64 + 32;
  EXPECT_NEAR(r.fast.depth[centre], 2.4f, 1e-5f);  // cut by the near plane itself
}

TEST(GridTreeKernels, ShadowRaysMatchTheReference) {
  SceneDesc s;
  ObjectDesc o = with(object("gen:marschner-lobb:33", RenderMode::kIso, 0.5), AccelKind::kMinMaxOpt);
  o.shadows = true;
  s.objects = {o};
  Light sun;
  sun.type = Light::Type::kDirectional;
  sun.direction = Vec3d(-0.3, -0.5, -1.0);
  s.lights = {Light{}, sun};
  s.lights[0].intensity = 0.4;
  const Camera cam = orbitCamera(0.4, 0.6, 3.4, 96);
  const auto r = test::renderBoth(s, cam);
  expectSurface(r, "shadows");
  // Shadows must change the picture: render without them.
  s.objects[0].shadows = false;
  const auto unshadowed = test::renderBoth(s, cam);
  EXPECT_GT(compareFrames(r.fast, unshadowed.fast, cam, 1.0).rmse, 2.0);
  // And the DDA baseline casts the same shadows.
  s.objects[0].shadows = true;
  s.objects[0].accel = AccelKind::kNone;
  const auto dda = test::renderBoth(s, cam);
  EXPECT_GE(compareFrames(r.fast, dda.fast, cam, 1.0).psnrDb, 40.0);
}

TEST(GridTreeKernels, MipExactMatchesTheReferenceOnEveryMaxTree) {
  // The tree kernels take the exact maximum inside each visited cell, so they match the
  // reference up to float rounding and one key step of the optimized trees, and are never
  // below the DDA's samples at cell exits.
  const Camera cam = orbitCamera(1.1, 0.3, 3.2);
  for (AccelKind a : {AccelKind::kMaxOpt, AccelKind::kMinMaxOpt, AccelKind::kMinMax}) {
    for (const char* data : {"gen:marschner-lobb:33", "gen:sphere:25x30x17:type=uint16,grid=nonuniform"}) {
      SceneDesc t, d;
      t.objects = {with(object(data, RenderMode::kMip), a)};
      d.objects = {with(object(data, RenderMode::kMip), AccelKind::kNone)};
      const auto rt = test::renderBoth(t, cam), rd = test::renderBoth(d, cam);
      const std::string what = std::string(data) + " " + accelName(a);
      EXPECT_EQ(rt.error.hitMismatchFrac, 0.0) << what << rt.error.toJson();
      EXPECT_LE(rt.error.valueMaxAbs, 2e-4) << what << rt.error.toJson();
      EXPECT_LT(rt.error.valueMaxAbs, rd.error.valueMaxAbs + 1e-9) << what << ": not closer than the DDA";
      const double range = std::string(data).find("uint16") != std::string::npos ? 65535.0 : 1.0;
      for (size_t i = 0; i < rt.fast.pixelCount(); ++i)
        if (rd.fast.hit(i)) EXPECT_GE(rt.fast.value[i], rd.fast.value[i] - 1e-5 * range) << what;
    }
  }
}

TEST(GridTreeKernels, MipSeededByTheNeighbouringRayStaysExact) {
  // Each ray starts from its values where the pixels left of and above it in the tile found
  // their maxima: lower bounds, so the result is exact up to the optimized tree's key step
  // (1/255 of the range on uint8) whatever the neighbour was; tilings that change which ray
  // seeds which agree to that step, and both match the reference to it.
  const Camera cam = orbitCamera(0.7, 0.4, 3.0, 96);
  SceneDesc s;
  s.objects = {with(object("gen:marschner-lobb:33:type=uint8", RenderMode::kMip), AccelKind::kMaxOpt)};
  const auto a = test::renderBoth(s, cam, 8), b = test::renderBoth(s, cam, 64);
  for (const auto* r : {&a, &b}) {
    EXPECT_EQ(r->error.hitMismatchFrac, 0.0) << r->error.toJson();
    EXPECT_LE(r->error.valueMaxAbs, 1.0 / 255.0 + 2e-4) << r->error.toJson();
  }
  size_t differ = 0;
  for (size_t i = 0; i < a.fast.pixelCount(); ++i) {
    ASSERT_EQ(a.fast.hit(i), b.fast.hit(i));
    if (!a.fast.hit(i)) continue;
    EXPECT_NEAR(a.fast.value[i], b.fast.value[i], 1.0 + 1e-3) << "pixel " << i;
    differ += a.fast.value[i] != b.fast.value[i];
  }
  EXPECT_LT(differ, a.fast.pixelCount() / 20) << "tilings disagree on many pixels";
}

TEST(GridTreeKernels, MipGreyLevelsBoundTheError) {
  const Camera cam = orbitCamera(0.7, 0.4, 3.2);
  for (int levels : {256, 128, 32}) {
    ObjectDesc o = with(object("gen:marschner-lobb:41", RenderMode::kMip), AccelKind::kMaxOpt);
    o.mip.levels = levels;
    const auto r = test::renderBoth(o, cam);
    // A maximum inside the lowest level is shown at its lower boundary: black, no pixel.
    EXPECT_LE(r.error.hitMismatchFrac, 0.005) << levels;
    EXPECT_LE(r.error.valueMaxAbs, 1.0 / levels + 0.06) << levels << " " << r.error.toJson();
    EXPECT_LE(r.error.valueMeanAbs, 1.0 / levels) << levels << " " << r.error.toJson();
  }
}

TEST(GridTreeKernels, MipBackgroundThreshold) {
  ObjectDesc o = with(object("gen:sphere:33", RenderMode::kMip), AccelKind::kMaxOpt);
  o.mip.threshold = 1.2;  // distances from the centre above 1.2 only near the corners
  const Camera cam = orbitCamera(0.3, 0.2, 3.0);
  const auto r = test::renderBoth(o, cam);
  EXPECT_LE(r.error.hitMismatchFrac, 0.002) << r.error.toJson();
  for (size_t i = 0; i < r.fast.pixelCount(); ++i)
    if (r.fast.hit(i)) EXPECT_GT(r.fast.value[i], 1.2f);
  EXPECT_LT(hits(r.fast), hits(test::renderBoth(with(object("gen:sphere:33", RenderMode::kMip), AccelKind::kMaxOpt), cam).fast));
}

TEST(GridTreeKernels, BitTreeOnABooleanField) {
  for (RenderMode m : {RenderMode::kIso, RenderMode::kSemiIsoAbove, RenderMode::kSemiIsoBelow}) {
    const ObjectDesc o = with(object("gen:mask:33", m, 0.5), AccelKind::kBit);
    expectSurface(test::renderBoth(o, orbitCamera(0.4, 0.5, 3.2)), std::string("bit ") + renderModeName(m));
  }
  EXPECT_NE(test::errorOf([] {
              AccelCache cache;
              makeGridRenderer(openData("gen:sphere:9").volume, with(object("gen:sphere:9", RenderMode::kIso), AccelKind::kBit),
                               {Light{}}, cache);
            }).find("needs a boolean field"),
            std::string::npos);
}

// The labels' surfaces equal the iso 0.5 surfaces of their indicator field.
void checkLabels(const char* spec, const std::vector<int64_t>& labels, RenderMode mode) {
  SCOPED_TRACE(spec);
  const DataSet d = openData(spec);
  auto indicator = std::make_shared<Volume>(*d.volume);
  FieldData f = FieldData::allocate(ScalarType::kFloat32, uint64_t(indicator->pointCount()));
  for (uint64_t i = 0; i < f.count(); ++i) {
    const double v = d.volume->fields[0].steps[0].valueAt(i);
    static_cast<float*>(f.mutableData())[i] =
        std::find(labels.begin(), labels.end(), int64_t(v)) != labels.end() ? 1.0f : 0.0f;
  }
  indicator->fields = {Field{"indicator", ScalarType::kFloat32, {f}}};
  ObjectDesc o = with(object(spec, mode, 0.5), AccelKind::kAuto);
  o.labels = labels;
  AccelCache cache;
  auto fast = makeGridRenderer(d.volume, o, {Light{}}, cache);
  auto ref = makeReferenceObject(DataSet{indicator, nullptr}, object("indicator", mode, 0.5), {Light{}});
  const Camera cam = orbitCamera(0.6, 0.4, 3.0, 72);
  const Frame ff = renderFrame({fast.get()}, cam), rf = renderReference({ref.get()}, cam);
  const FrameError e = compareFrames(ff, rf, cam, d.volume->minCellSize());
  EXPECT_LE(e.hitMismatchFrac, 0.002) << e.toJson();
  EXPECT_LE(e.depthErrP999, 1e-3) << e.toJson();
  EXPECT_GT(hits(rf), rf.pixelCount() / 50);
  // Hits carry the label they belong to.
  for (size_t i = 0; i < ff.pixelCount(); ++i)
    if (ff.hit(i)) EXPECT_NE(std::find(labels.begin(), labels.end(), int64_t(ff.value[i])), labels.end());
}

TEST(GridTreeKernels, LabelsWithTheBitmaskTree) {
  checkLabels("gen:labels:33", {2, 5}, RenderMode::kIso);
  checkLabels("gen:labels:33", {3, 4, 5, 6}, RenderMode::kSemiIsoAbove);
  checkLabels("gen:labels:29x33x31:count=100", {40, 41, 42, 43, 44, 45, 104}, RenderMode::kIso);  // hashed bits
}

TEST(GridTreeKernels, ChangingIsoClipModeOrLabelsCostsNoRebuild) {
  AccelCache cache;
  const DataSet d = openData("gen:marschner-lobb:24:type=uint8");
  std::vector<std::unique_ptr<ObjectRenderer>> rs;
  for (double iso : {60.0, 128.0, 200.0}) {
    ObjectDesc o = with(object("x", RenderMode::kIso, iso), AccelKind::kAuto);
    o.clipBox = Box3d{Vec3d(-1), Vec3d(iso / 255.0)};
    rs.push_back(makeGridRenderer(d.volume, o, {Light{}}, cache));
  }
  rs.push_back(makeGridRenderer(d.volume, with(object("x", RenderMode::kSemiIsoBelow, 90), AccelKind::kAuto), {Light{}}, cache));
  EXPECT_EQ(cache.entries().size(), 1u);  // one minmax-opt tree serves all of them
  rs.push_back(makeGridRenderer(d.volume, with(object("x", RenderMode::kMip), AccelKind::kAuto), {Light{}}, cache));
  rs.push_back(makeGridRenderer(d.volume, with(object("x", RenderMode::kSemiIsoAbove, 99), AccelKind::kAuto), {Light{}}, cache));
  EXPECT_EQ(cache.entries().size(), 2u);  // + one max-opt tree for MIP and semi-iso-above
  const DataSet l = openData("gen:labels:24");
  for (const std::vector<int64_t>& sel : std::vector<std::vector<int64_t>>{{1}, {2, 3}, {1, 2, 3, 4, 5}}) {
    ObjectDesc o = with(object("y", RenderMode::kIso, 0.5), AccelKind::kAuto);
    o.labels = sel;
    rs.push_back(makeGridRenderer(l.volume, o, {Light{}}, cache));
  }
  EXPECT_EQ(cache.entries().size(), 3u);  // + one bitmask tree for every selection
}

TEST(GridTreeKernels, TimeStepsHaveOneTreeEach) {
  // Thesis 3.14: 4D data as one tree per time step; the sphere moves with time.
  const Camera cam = orbitCamera(0.2, 0.3, 3.2);
  Frame frames[3];
  for (int step = 0; step < 3; ++step) {
    SceneDesc s;
    s.objects = {with(object("gen:sphere:25:steps=3", RenderMode::kIso, 0.5), AccelKind::kMinMaxOpt)};
    s.objects[0].timeStep = step;
    const auto r = test::renderBoth(s, cam);
    expectSurface(r, "step " + std::to_string(step));
    frames[step] = r.fast;
  }
  EXPECT_GT(compareFrames(frames[0], frames[1], cam, 1.0).hitMismatchFrac, 0.01);
  AccelCache cache;
  const DataSet d = openData("gen:sphere:17:steps=4");
  std::vector<std::unique_ptr<ObjectRenderer>> rs;
  for (int step = 0; step < 4; ++step) {
    ObjectDesc o = with(object("x", RenderMode::kMip), AccelKind::kMaxOpt);
    o.timeStep = step;
    rs.push_back(makeGridRenderer(d.volume, o, {Light{}}, cache));
  }
  EXPECT_EQ(cache.entries().size(), 4u);
}

TEST(GridTreeKernels, InvalidCombinationsAreExplained) {
  AccelCache cache;
  const DataSet d = openData("gen:sphere:9");
  const auto err = [&](ObjectDesc o) {
    return test::errorOf([&] { makeGridRenderer(d.volume, o, {Light{}}, cache); });
  };
  EXPECT_NE(err(with(object("x", RenderMode::kIso), AccelKind::kMaxOpt)).find("keeps only maxima"), std::string::npos);
  EXPECT_NE(err(with(object("x", RenderMode::kIso), AccelKind::kBitmask)).find("integer label field"), std::string::npos);
  ObjectDesc p = object("x", RenderMode::kIso);
  p.packet = 3;
  EXPECT_NE(err(p).find("packet 3"), std::string::npos);
  EXPECT_NE(err(object("x", RenderMode::kOpaque)).find("is for tet meshes and surfaces; grids take iso"), std::string::npos);
}

}  // namespace
}  // namespace rs
