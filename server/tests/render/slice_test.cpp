// Slices (render/kernels/slice, render/slice_image.h): against analytic fields, against the
// reference, merged with the object's own mode, and the 2D images' geometry.
#include "render/kernels/slice/slice_renderer.h"

#include <gtest/gtest.h>

#include "data/source.h"
#include "render/render_test_util.h"
#include "render/scene_json.h"
#include "render/slice_image.h"

namespace rs {
namespace {

SlicePlane axisPlane(int axis, double position) {
  SlicePlane s;
  s.axis = axis;
  s.normal = Vec3d(0.0);
  s.normal[axis] = 1.0;
  s.point = Vec3d(0.0);
  s.point[axis] = position;
  return s;
}

SlicePlane plane(const Vec3d& point, const Vec3d& normal) {
  SlicePlane s;
  s.point = point;
  s.normal = glm::normalize(normal);
  return s;
}

const Camera kCam = Camera::lookAt(Vec3d(2.2, 1.6, 2.8), Vec3d(0), Vec3d(0, 0, 1), 45, 0.1, 20, 64, 64);

TEST(Slice, RampValuesAreExactOnEveryPlane) {
  // ramp along x: (x + 1) / 2, which trilinear interpolation reproduces anywhere, on
  // non-uniform grids too; the plane's depth is the ray-plane intersection.
  for (const char* spec : {"gen:ramp:9x7x5", "gen:ramp:9x7x5:grid=nonuniform"}) {
    ObjectDesc o = test::object(spec, RenderMode::kSlice);
    o.slices = {plane(Vec3d(0.1, -0.2, 0.05), Vec3d(0.3, 1.0, 0.6))};
    const test::Rendered r = test::renderBoth(o, kCam);
    size_t hits = 0;
    for (int y = 0; y < 64; ++y)
      for (int x = 0; x < 64; ++x) {
        const size_t i = size_t(y * 64 + x);
        if (!r.fast.hit(i)) continue;
        const Ray3d ray = kCam.ray(x, y);
        const double t = glm::dot(o.slices[0].normal, o.slices[0].point - ray.origin) / glm::dot(o.slices[0].normal, ray.dir);
        const Vec3d p = ray.origin + t * ray.dir;
        EXPECT_NEAR(r.fast.depth[i], kCam.linearDepth(p), 1e-5) << spec;
        EXPECT_NEAR(r.fast.value[i], (p.x + 1.0) * 0.5, 2e-6) << spec << " at " << x << "," << y;
        ++hits;
      }
    EXPECT_GT(hits, 600u) << spec;
    EXPECT_EQ(r.error.hitMismatchFrac, 0.0) << spec;
  }
}

TEST(Slice, MatchesTheReference) {
  struct Case {
    const char* name;
    ObjectDesc o;
  };
  std::vector<Case> cases;
  {
    ObjectDesc o = test::object("gen:marschner-lobb:24", RenderMode::kSlice);
    o.slices = {axisPlane(0, 0.13), axisPlane(1, -0.4), axisPlane(2, 0.0)};
    cases.push_back({"three axis planes", o});
  }
  {
    ObjectDesc o = test::object("gen:marschner-lobb:24", RenderMode::kSlice);
    o.slices = {plane(Vec3d(0.0), Vec3d(1, 1, 1)), axisPlane(2, 1.0)};  // oblique, and one on the box's face
    o.clipBox = Box3d{Vec3d(-0.6, -1, -1), Vec3d(0.7, 0.5, 1)};
    o.colormap = "coolwarm";
    o.windowLo = 0.2;
    o.windowHi = 0.7;
    cases.push_back({"oblique, clipped, windowed", o});
  }
  {
    ObjectDesc o = test::object("gen:labels:20", RenderMode::kSlice);
    o.labels = {2, 3, 5};
    o.slices = {axisPlane(2, 0.05), plane(Vec3d(0.0), Vec3d(1, -0.5, 0.2))};
    cases.push_back({"labels", o});
  }
  {
    ObjectDesc o = test::object("gen:tetcube:3", RenderMode::kSlice);
    o.slices = {axisPlane(0, 0.4), plane(Vec3d(0.5), Vec3d(-1, 2, 1))};
    cases.push_back({"tet mesh", o});
  }
  {
    ObjectDesc o = test::object("gen:sphere:16", RenderMode::kSlice);  // no planes: the three through the centre
    cases.push_back({"default planes", o});
  }
  for (const Case& c : cases) {
    const Camera cam = c.o.data.find("tetcube") != std::string::npos
                           ? Camera::lookAt(Vec3d(2.1, 1.7, 2.4), Vec3d(0.5), Vec3d(0, 0, 1), 45, 0.1, 20, 64, 64)
                           : kCam;
    const test::Rendered r = test::renderBoth(c.o, cam);
    size_t hits = 0;
    for (size_t i = 0; i < r.fast.pixelCount(); ++i) hits += r.fast.hit(i);
    EXPECT_GT(hits, 200u) << c.name;
    EXPECT_EQ(r.error.hitMismatchFrac, 0.0) << c.name;
    EXPECT_LE(r.error.depthErrMax, 1e-5) << c.name;
    EXPECT_LE(r.error.maxAbs, 1.0) << c.name;  // 8-bit rounding of the same colour
    EXPECT_LE(r.error.valueMaxAbs, 1e-6) << c.name;
  }
}

TEST(Slice, DrawnWithTheObjectsMode) {
  // Iso + a slice: each pixel shows the nearer of the two. Volume + a slice: the volume in
  // front of the slice is composited over it, nothing behind it is seen.
  SceneDesc iso;
  iso.objects = {test::object("gen:sphere:24", RenderMode::kIso, 0.6)};
  iso.objects[0].slices = {axisPlane(0, 0.2)};
  const test::Rendered a = test::renderBoth(iso, kCam);
  EXPECT_EQ(a.error.hitMismatchFrac, 0.0);
  EXPECT_LE(a.error.depthErrP99, 1e-3);
  SceneDesc isoAlone = iso;
  isoAlone.objects[0].slices.clear();
  const test::Rendered b = test::renderBoth(isoAlone, kCam);
  size_t nearer = 0, extra = 0;
  for (size_t i = 0; i < a.fast.pixelCount(); ++i) {
    if (!a.fast.hit(i)) continue;
    if (b.fast.hit(i)) {
      EXPECT_LE(a.fast.depth[i], b.fast.depth[i] + 1e-6f);
      nearer += a.fast.depth[i] < b.fast.depth[i] - 1e-4f;
    } else {
      ++extra;
    }
  }
  EXPECT_GT(nearer, 50u);  // the slice in front of the sphere's far half
  EXPECT_GT(extra, 50u);   // the slice beyond the sphere's outline
  SceneDesc vol;
  vol.objects = {test::object("gen:sphere:24", RenderMode::kVolume)};
  vol.objects[0].accel = AccelKind::kAuto;
  vol.objects[0].slices = {axisPlane(2, 0.0)};
  const test::Rendered v = test::renderBoth(vol, kCam);
  // The volume's own difference to the reference (its sampling) stays what it is alone.
  SceneDesc volAlone = vol;
  volAlone.objects[0].slices.clear();
  const test::Rendered va = test::renderBoth(volAlone, kCam);
  EXPECT_LE(v.error.rmse, va.error.rmse + 0.1) << va.error.rmse;
  EXPECT_LE(v.error.hitMismatchFrac, va.error.hitMismatchFrac + 1e-9) << va.error.hitMismatchFrac;
  size_t opaque = 0;
  for (size_t i = 0; i < v.fast.pixelCount(); ++i) opaque += v.fast.rgba[i * 4 + 3] == 255;
  EXPECT_GT(opaque, 500u);  // where the slice is, the pixel is opaque
}

TEST(Slice, ImagesSampleThePlane) {
  const DataSet d = openData("gen:ramp:9x7x5:dir=y");
  ObjectDesc o = test::object("gen:ramp:9x7x5:dir=y", RenderMode::kSlice);
  const SliceSampler sampler(d.volume, o);
  // Axial (z): u = +x, v = +y, s and t are world x and y; the box [-1, 1]^2 fills a square
  // image; the values are (y + 1) / 2 at each pixel's centre.
  const SliceView view = makeSliceView(axisPlane(2, 0.3), sampler.box(), 40, 20);
  EXPECT_EQ(view.u, Vec3d(1, 0, 0));
  EXPECT_EQ(view.v, Vec3d(0, 1, 0));
  EXPECT_NEAR(view.rect[0], -2.0, 1e-12);  // widened to square pixels: 4 x 2 world units
  EXPECT_NEAR(view.rect[2], 2.0, 1e-12);
  EXPECT_NEAR(view.rect[1], -1.0, 1e-12);
  const SliceImage img = renderSliceImage(sampler, view);
  int inside = 0;
  for (int j = 0; j < 20; ++j)
    for (int i = 0; i < 40; ++i) {
      const Vec3d p = view.pixelCentre(i, j);
      EXPECT_NEAR(p.z, 0.3, 1e-12);
      const float v = img.values[size_t(j * 40 + i)];
      if (std::abs(p.x) > 1.0) {
        EXPECT_TRUE(std::isnan(v));
        EXPECT_EQ(img.rgba[size_t(j * 40 + i) * 4 + 3], 0);
      } else {
        EXPECT_NEAR(v, (p.y + 1.0) * 0.5, 1e-6);
        EXPECT_EQ(img.rgba[size_t(j * 40 + i) * 4 + 3], 255);
        ++inside;
      }
    }
  EXPECT_EQ(inside, 20 * 20);
  EXPECT_EQ(img.samples, 400u);
  // Row 0 is the top: the largest t (y).
  EXPECT_GT(view.pixelCentre(0, 0).y, view.pixelCentre(0, 19).y);
  // Sagittal and coronal axes; an oblique plane's frame is orthonormal and right-handed.
  EXPECT_EQ(makeSliceView(axisPlane(0, 0.0), sampler.box(), 8, 8).u, Vec3d(0, 1, 0));
  EXPECT_EQ(makeSliceView(axisPlane(1, 0.0), sampler.box(), 8, 8).v, Vec3d(0, 0, 1));
  const SliceView ob = makeSliceView(plane(Vec3d(0.1), Vec3d(1, 2, 0.5)), sampler.box(), 16, 16);
  EXPECT_NEAR(glm::dot(ob.u, ob.v), 0.0, 1e-12);
  EXPECT_NEAR(glm::dot(glm::cross(ob.u, ob.v), ob.plane.normal), 1.0, 1e-12);
  EXPECT_THROW(makeSliceView(axisPlane(2, 0.0), sampler.box(), 8, 8, std::nullopt, Vec3d(0, 0, 2)), Error);
  EXPECT_THROW(makeSliceView(axisPlane(2, 0.0), sampler.box(), 8, 8, std::array<double, 4>{0, 0, 0, 1}), Error);
}

TEST(Slice, SceneKeys) {
  const auto parse = [](const std::string& slices) {
    SceneDesc s = parseScene(nlohmann::json::parse(R"({"objects": [{"data": "gen:sphere:8", "slices": )" + slices + "}]}"), "");
    return s.objects[0].slices;
  };
  const auto s = parse(R"([{"axis": "y", "position": 0.25}, {"point": [0, 0, 1], "normal": [0, 0, -3]}])");
  ASSERT_EQ(s.size(), 2u);
  EXPECT_EQ(s[0].axis, 1);
  EXPECT_EQ(s[0].point, Vec3d(0, 0.25, 0));
  EXPECT_EQ(s[1].normal, Vec3d(0, 0, -1));
  EXPECT_EQ(s[1].axis, -1);
  const auto err = [&](const std::string& slices) {
    try {
      parse(slices);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(err(R"([{"axis": "w", "position": 0}])").find("'w' is not one of x, y, z"), std::string::npos);
  EXPECT_NE(err(R"([{"axis": "x"}])").find("position"), std::string::npos);
  EXPECT_NE(err(R"([{"point": [0, 0, 0], "normal": [0, 0, 0]}])").find("zero vector"), std::string::npos);
  EXPECT_NE(err(R"([{"axis": "x", "position": 0, "normal": [1, 0, 0]}])").find("either"), std::string::npos);
  EXPECT_NE(err(R"([{"axis": "x", "position": 0, "size": 2}])").find("unknown key"), std::string::npos);
  EXPECT_NE(err(R"([{}, {}, {}, {}, {}, {}, {}, {}, {}])").find("at most 8"), std::string::npos);
  EXPECT_NE(err(R"({"axis": "x"})").find("array"), std::string::npos);
}

TEST(Slice, ObjectsInOtherModesGetASliceRenderer) {
  SceneDesc desc;
  ObjectDesc o = test::object("gen:sphere:8", RenderMode::kSlice);
  desc.objects = {o};
  DataCache cache;
  BuiltScene scene = loadScene(desc, cache);
  EXPECT_NO_THROW(makeRenderers(scene, test::accelCache()));
  EXPECT_EQ(scene.renderers.front()->describe(), "slice");
  EXPECT_TRUE(scene.sliceRenderers.empty());
  scene.desc.objects[0].mode = RenderMode::kIso;
  scene.desc.objects[0].slices = {axisPlane(0, 0.0)};
  makeRenderers(scene, test::accelCache());
  EXPECT_EQ(scene.sliceRenderers.size(), 1u);
  EXPECT_EQ(scene.objects().size(), 2u);
  EXPECT_EQ(scene.sliceOwners(), std::vector<size_t>{0});
}

}  // namespace
}  // namespace rs
