// The unaccelerated grid kernels (DDA + Marmitt iso, DDA MIP at cell exits) against the
// double-precision reference renderer, on analytic volumes and hard cases.
//
// Stated tolerances (fast float path vs reference):
//   iso: hit/miss mismatch <= 0.2 % of pixels, depth error p99.9 <= 1e-3 cell, colour
//        PSNR >= 45 dB; plateaus exactly at the iso value (where float rounding decides
//        in which cell a zero starts): depth p99 <= 1e-3 cell, p99.9 <= 0.02 cell.
//   MIP: no mismatch, max value error <= 6 % of the range (samples at cell exits miss
//        maxima inside cells), mean <= 0.2 %, PSNR >= 40 dB. MIP depth is not compared
//        (a flat maximum has no well-defined position).
#include <gtest/gtest.h>

#include "render/render_test_util.h"
#include "test_util.h"

namespace rs {
namespace {

using test::object;
using test::renderBoth;

Camera orbitCamera(double azimuth, double elevation, double distance, int size = 96,
                   Vec3d target = Vec3d(0.0)) {
  const Vec3d eye = target + distance * Vec3d(std::cos(elevation) * std::cos(azimuth),
                                              std::cos(elevation) * std::sin(azimuth), std::sin(elevation));
  return Camera::lookAt(eye, target, Vec3d(0, 0, 1), 40.0, 0.05 * distance, 3.0 * distance, size, size);
}

void expectIso(const test::Rendered& r, const char* what, double depthP999 = 1e-3) {
  const FrameError& e = r.error;
  EXPECT_LE(e.hitMismatchFrac, 0.002) << what << " " << e.toJson();
  EXPECT_LE(e.depthErrP999, depthP999) << what << " " << e.toJson();
  EXPECT_GE(e.psnrDb, 45.0) << what << " " << e.toJson();
  // The test must see something: a frame of nothing would pass trivially.
  size_t hits = 0;
  for (size_t i = 0; i < r.reference.pixelCount(); ++i) hits += r.reference.hit(i);
  EXPECT_GT(hits, r.reference.pixelCount() / 50) << what << ": the surface is not in view";
}

void expectMip(const test::Rendered& r, const char* what) {
  const FrameError& e = r.error;
  EXPECT_EQ(e.hitMismatchFrac, 0.0) << what << " " << e.toJson();
  EXPECT_LE(e.valueMaxAbs, 0.06) << what << " " << e.toJson();
  EXPECT_LE(e.valueMeanAbs, 0.002) << what << " " << e.toJson();
  EXPECT_GE(e.psnrDb, 40.0) << what << " " << e.toJson();
}

TEST(GridIso, MarschnerLobb) {
  expectIso(renderBoth(object("gen:marschner-lobb:41", RenderMode::kIso, 0.5), orbitCamera(0.4, 0.5, 3.5)), "ML");
}

TEST(GridIso, OddAndPrimeDims) {
  expectIso(renderBoth(object("gen:sphere:33x20x17", RenderMode::kIso, 0.7), orbitCamera(1.1, 0.3, 3.0)), "odd");
  expectIso(renderBoth(object("gen:marschner-lobb:31x37x23", RenderMode::kIso, 0.5), orbitCamera(2.5, 0.7, 3.2)), "prime");
}

TEST(GridIso, TwoPointsThinAxis) {
  // dims 2 along z: one layer of cells.
  expectIso(renderBoth(object("gen:ramp:20x17x2:dir=x", RenderMode::kIso, 0.3), orbitCamera(0.5, 0.9, 3.0)), "thin");
}

TEST(GridIso, NonUniformRectilinear) {
  expectIso(renderBoth(object("gen:marschner-lobb:30:grid=nonuniform", RenderMode::kIso, 0.5),
                       orbitCamera(2.0, -0.4, 3.5)),
            "nonuniform");
}

TEST(GridIso, IntegerTypes) {
  expectIso(renderBoth(object("gen:marschner-lobb:41:type=uint8", RenderMode::kIso, 128), orbitCamera(0.4, 0.5, 3.5)), "u8");
  expectIso(renderBoth(object("gen:sphere:25:type=uint16", RenderMode::kIso, 40000), orbitCamera(0.1, 0.2, 3.0)), "u16");
  expectIso(renderBoth(object("gen:sphere:25:type=int16", RenderMode::kIso, 0), orbitCamera(0.1, 0.2, 3.0)), "i16");
}

TEST(GridIso, PlateauExactlyAtTheIsoValue) {
  const auto r = renderBoth(object("gen:plateau:33", RenderMode::kIso, 0.5), orbitCamera(0.3, 0.2, 3.0));
  EXPECT_LE(r.error.hitMismatchFrac, 0.002) << r.error.toJson();
  EXPECT_LE(r.error.depthErrP99, 1e-3) << r.error.toJson();
  EXPECT_LE(r.error.depthErrP999, 0.02) << r.error.toJson();
}

TEST(GridIso, IsoEqualToVoxelValuesOnASheet) {
  // A one-voxel-thin sheet of 1s; iso 1 is exactly the voxel value (touching surface).
  expectIso(renderBoth(object("gen:sheet:16", RenderMode::kIso, 0.5), orbitCamera(0.3, 0.6, 3.0)), "sheet 0.5");
  const auto r = renderBoth(object("gen:sheet:16", RenderMode::kIso, 1.0), orbitCamera(0.3, 0.6, 3.0));
  EXPECT_LE(r.error.hitMismatchFrac, 0.002) << r.error.toJson();
}

TEST(GridIso, ParallelProjectionAndAxisAlignedRays) {
  // Looking exactly down -z: direction components are exactly 0 and rays run along planes.
  const Camera down = Camera::lookAtParallel(Vec3d(0, 0, 4), Vec3d(0), Vec3d(0, 1, 0), 1.2, 0.5, 8.0, 64, 64);
  expectIso(renderBoth(object("gen:marschner-lobb:33", RenderMode::kIso, 0.5), down), "parallel down z");
  // Half-pixel offsets put ray origins exactly on grid planes (33 points on [-1, 1]).
  const Camera grid = Camera::lookAtParallel(Vec3d(0, 0, 4), Vec3d(0), Vec3d(0, 1, 0), 1.0, 0.5, 8.0, 32, 32);
  expectIso(renderBoth(object("gen:sphere:33", RenderMode::kIso, 0.6), grid), "rays on planes");
}

TEST(GridIso, CameraInsideTheVolumeAndNearPlaneCutting) {
  const Camera inside = Camera::lookAt(Vec3d(0.05, 0.02, 0.01), Vec3d(1, 0.3, 0.2), Vec3d(0, 0, 1), 70, 0.01, 5, 64, 64);
  expectIso(renderBoth(object("gen:sphere:33", RenderMode::kIso, 0.8), inside), "inside");
  const Camera cut = Camera::lookAt(Vec3d(0, 0, 2.5), Vec3d(0), Vec3d(0, 1, 0), 40, 2.2, 6, 64, 64);
  expectIso(renderBoth(object("gen:marschner-lobb:33", RenderMode::kIso, 0.5), cut), "near cut");
}

TEST(GridIso, ClipBoxIncludingZeroThickness) {
  ObjectDesc o = object("gen:marschner-lobb:33", RenderMode::kIso, 0.5);
  o.clipBox = Box3d{Vec3d(-0.6, -1, -0.5), Vec3d(0.7, 0.4, 1)};
  expectIso(renderBoth(o, orbitCamera(0.7, 0.4, 3.0)), "clip box");
  o.clipBox = Box3d{Vec3d(-1, -1, 0.25), Vec3d(1, 1, 0.25)};  // zero thickness: nothing or a line
  const auto r = renderBoth(o, orbitCamera(0.7, 0.4, 3.0));
  EXPECT_LE(r.error.hitMismatchFrac, 0.002) << r.error.toJson();
}

TEST(GridIso, FarFromTheOriginKeepsPrecision) {
  // The grid sits at 1e6: rays are generated in the object's local frame.
  const Vec3d c(1e6, 1e6, 1e6);
  const auto r = renderBoth(object("gen:marschner-lobb:33:origin=1000000", RenderMode::kIso, 0.5),
                            orbitCamera(0.4, 0.5, 3.5, 96, c));
  expectIso(r, "origin 1e6");
}

TEST(GridIso, NanAndInfCellsAreEmpty) {
  // Behaviour defined in grid_view.h: a cell with a non-finite corner holds no surface.
  test::TempDir dir;
  std::vector<float> v(16 * 16 * 16);
  for (int k = 0; k < 16; ++k)
    for (int j = 0; j < 16; ++j)
      for (int i = 0; i < 16; ++i) {
        const double x = i / 7.5 - 1, y = j / 7.5 - 1, z = k / 7.5 - 1;
        v[size_t((k * 16 + j) * 16 + i)] = float(std::sqrt(x * x + y * y + z * z));
      }
  v[size_t((8 * 16 + 8) * 16 + 3)] = std::nanf("");
  v[size_t((4 * 16 + 8) * 16 + 8)] = std::numeric_limits<float>::infinity();
  test::writeFile(dir.file("nan.raw"), std::string(reinterpret_cast<const char*>(v.data()), v.size() * 4));
  test::writeFile(dir.file("nan.raw.json"), R"({"dims": [16, 16, 16], "type": "float32", "origin": [-1, -1, -1],
                                               "spacing": [0.13333333333333333, 0.13333333333333333, 0.13333333333333333]})");
  expectIso(renderBoth(object(dir.file("nan.raw"), RenderMode::kIso, 0.6), orbitCamera(0.0, 0.0, 3.0)), "nan iso");
  expectMip(renderBoth(object(dir.file("nan.raw"), RenderMode::kMip), orbitCamera(0.0, 0.0, 3.0)), "nan mip");
}

TEST(GridMip, MarschnerLobbSphereNonUniform) {
  expectMip(renderBoth(object("gen:marschner-lobb:41", RenderMode::kMip), orbitCamera(0.4, 0.5, 3.5)), "ML");
  expectMip(renderBoth(object("gen:sphere:33x20x17", RenderMode::kMip), orbitCamera(1.1, 0.3, 3.0)), "sphere");
  expectMip(renderBoth(object("gen:marschner-lobb:25:grid=nonuniform,type=uint16", RenderMode::kMip),
                       orbitCamera(2.0, -0.4, 3.5)),
            "nonuniform u16");
}

TEST(GridMip, WindowAndParallel) {
  ObjectDesc o = object("gen:marschner-lobb:33", RenderMode::kMip);
  o.windowLo = 0.4;
  o.windowHi = 0.9;
  const Camera cam = Camera::lookAtParallel(Vec3d(3, 0, 0), Vec3d(0), Vec3d(0, 0, 1), 1.2, 0.5, 8.0, 64, 64);
  expectMip(renderBoth(o, cam), "window parallel");
}

}  // namespace
}  // namespace rs
