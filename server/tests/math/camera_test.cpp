// Camera math against GLM's projection of known points (thesis 2.5.1, 2.5.2).
#include "math/camera.h"

#include <gtest/gtest.h>
#include <glm/gtc/matrix_transform.hpp>

#include <random>

#include "util/error.h"

namespace rs {
namespace {

struct Case {
  const char* name;
  Mat4d modelview;
  Mat4d projection;
  int width, height;
};

std::vector<Case> cases() {
  const Mat4d view = glm::lookAt(Vec3d(3, -2, 5), Vec3d(0.2, 0.1, -0.3), Vec3d(0, 1, 0));
  // A modelview with a model transform (rotation, non-uniform scale, translation).
  const Mat4d model = glm::scale(glm::rotate(glm::translate(Mat4d(1.0), Vec3d(1, 2, 3)), 0.7,
                                             Vec3d(1, 1, 0)),
                                 Vec3d(2.0, 0.5, 1.5));
  return {
      {"perspective", view, glm::perspective(glm::radians(45.0), 640.0 / 480.0, 0.5, 50.0), 640, 480},
      {"off_axis_frustum", view, glm::frustum(-0.3, 0.5, -0.1, 0.4, 0.8, 30.0), 320, 200},
      {"parallel", view, glm::ortho(-2.0, 3.0, -1.0, 2.5, 0.1, 20.0), 300, 210},
      {"parallel_negative_near", view, glm::ortho(-2.0, 2.0, -2.0, 2.0, -5.0, 5.0), 64, 64},
      {"scaled_modelview", view * model, glm::perspective(glm::radians(60.0), 1.0, 0.1, 100.0), 101, 101},
      {"tiny_viewport", view, glm::perspective(glm::radians(30.0), 1.0, 1.0, 10.0), 1, 1},
  };
}

class CameraCases : public ::testing::TestWithParam<Case> {};

TEST_P(CameraCases, RaysProjectToTheirPixelCentre) {
  const Case& c = GetParam();
  const Camera cam = Camera::fromMatrices(c.modelview, c.projection, c.width, c.height);
  const glm::dvec4 viewport(0, 0, c.width, c.height);
  for (int y = 0; y < c.height; y += std::max(1, c.height / 7)) {
    for (int x = 0; x < c.width; x += std::max(1, c.width / 9)) {
      const Ray3d ray = cam.ray(x, y);
      for (double f : {0.0, 0.3, 1.0}) {
        const double t = cam.zNear() + f * (cam.zFar() - cam.zNear());
        const Vec3d p = ray.origin + t * ray.dir;
        // GLM's window coordinates have y up; ours have y down.
        const Vec3d w = glm::project(p, c.modelview, c.projection, viewport);
        EXPECT_NEAR(w.x, x + 0.5, 1e-6 * c.width) << c.name;
        EXPECT_NEAR(c.height - w.y, y + 0.5, 1e-6 * c.height) << c.name;
        // t is the linear depth, and window depth follows thesis 2.5.2.
        EXPECT_NEAR(cam.linearDepth(p), t, 1e-9 * std::max(1.0, std::abs(t))) << c.name;
        EXPECT_NEAR(cam.windowDepthFromLinear(t), w.z, 1e-9) << c.name;
        const Vec3d own = cam.project(p);
        EXPECT_NEAR(own.x, x + 0.5, 1e-6 * c.width);
        EXPECT_NEAR(own.y, y + 0.5, 1e-6 * c.height);
        EXPECT_NEAR(own.z, w.z, 1e-9);
      }
    }
  }
}

TEST_P(CameraCases, RayBasisIsAffineInThePixel) {
  const Case& c = GetParam();
  const Camera cam = Camera::fromMatrices(c.modelview, c.projection, c.width, c.height);
  const Camera::RayBasis b = cam.rayBasis();
  for (int y : {0, c.height / 2, c.height - 1})
    for (int x : {0, c.width / 3, c.width - 1}) {
      const Ray3d r = cam.ray(x, y);
      const Vec3d o = b.origin0 + double(x) * b.dOriginDx + double(y) * b.dOriginDy;
      const Vec3d d = b.dir0 + double(x) * b.dDirDx + double(y) * b.dDirDy;
      EXPECT_NEAR(glm::length(o - r.origin), 0.0, 1e-9 * (1.0 + glm::length(r.origin)));
      EXPECT_NEAR(glm::length(d - r.dir), 0.0, 1e-9 * (1.0 + glm::length(r.dir)));
    }
}

TEST_P(CameraCases, DepthConversionRoundTripsAndHitsNearAndFar) {
  const Case& c = GetParam();
  const Camera cam = Camera::fromMatrices(c.modelview, c.projection, c.width, c.height);
  EXPECT_NEAR(cam.windowDepthFromLinear(cam.zNear()), 0.0, 1e-12);
  EXPECT_NEAR(cam.windowDepthFromLinear(cam.zFar()), 1.0, 1e-12);
  for (double f = 0.0; f <= 1.0; f += 0.125) {
    const double linear = cam.zNear() + f * (cam.zFar() - cam.zNear());
    const double window = cam.windowDepthFromLinear(linear);
    EXPECT_GE(window, -1e-12);
    EXPECT_LE(window, 1.0 + 1e-12);
    EXPECT_NEAR(cam.linearFromWindowDepth(window), linear, 1e-9 * std::max(1.0, std::abs(linear)));
  }
}

INSTANTIATE_TEST_SUITE_P(Projections, CameraCases, ::testing::ValuesIn(cases()),
                         [](const auto& info) { return std::string(info.param.name); });

TEST(Camera, NearAndFarComeFromTheProjection) {
  const Camera p = Camera::fromMatrices(Mat4d(1.0), glm::perspective(1.0, 1.0, 0.25, 80.0), 8, 8);
  EXPECT_NEAR(p.zNear(), 0.25, 1e-12);
  EXPECT_NEAR(p.zFar(), 80.0, 1e-9);
  EXPECT_EQ(p.projection(), Projection::kPerspective);
  const Camera o = Camera::fromMatrices(Mat4d(1.0), glm::ortho(-1.0, 1.0, -1.0, 1.0, 2.0, 9.0), 8, 8);
  EXPECT_NEAR(o.zNear(), 2.0, 1e-12);
  EXPECT_NEAR(o.zFar(), 9.0, 1e-12);
  EXPECT_EQ(o.projection(), Projection::kParallel);
}

TEST(Camera, PerspectiveDepthMatchesThesisFormula) {
  // b1 = fn / (n - f), b2 = f / (f - n), d = b1 / L + b2 (thesis 2.5.2).
  const double n = 0.7, f = 42.0;
  const Camera cam = Camera::fromMatrices(Mat4d(1.0), glm::perspective(0.9, 1.3, n, f), 13, 10);
  const double b1 = f * n / (n - f), b2 = f / (f - n);
  for (double L : {0.7, 1.0, 3.3, 17.0, 42.0}) EXPECT_NEAR(cam.windowDepthFromLinear(L), b1 / L + b2, 1e-12);
}

TEST(Camera, ParallelRaysShareTheDirection) {
  const Camera cam = Camera::lookAtParallel(Vec3d(0, 0, 10), Vec3d(0), Vec3d(0, 1, 0), 2.0, 1.0, 20.0, 40, 20);
  const Ray3d a = cam.ray(0, 0), b = cam.ray(39, 19);
  EXPECT_NEAR(glm::length(a.dir - b.dir), 0.0, 1e-12);
  EXPECT_NEAR(glm::length(a.dir - Vec3d(0, 0, -1)), 0.0, 1e-12);
  // Half height 2 at 20 pixels: pixel (0, 0)'s centre is at y = 2 - 0.1, x = -4 + 0.1.
  EXPECT_NEAR(a.origin.x, -3.9, 1e-12);
  EXPECT_NEAR(a.origin.y, 1.9, 1e-12);
}

TEST(Camera, RejectsInvalidInputWithClearMessages) {
  const Mat4d proj = glm::perspective(1.0, 1.0, 0.1, 10.0);
  const auto message = [](auto&& f) {
    try {
      f();
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  Mat4d nan(1.0);
  nan[1][2] = std::nan("");
  EXPECT_NE(message([&] { Camera::fromMatrices(nan, proj, 8, 8); }).find("modelview has a non-finite"),
            std::string::npos);
  Mat4d inf = proj;
  inf[0][0] = std::numeric_limits<double>::infinity();
  EXPECT_NE(message([&] { Camera::fromMatrices(Mat4d(1.0), inf, 8, 8); }).find("projection has a non-finite"),
            std::string::npos);
  EXPECT_NE(message([&] { Camera::fromMatrices(Mat4d(0.0), proj, 8, 8); }).find("singular"), std::string::npos);
  Mat4d weird = proj;
  weird[2][3] = -2.0;
  EXPECT_NE(message([&] { Camera::fromMatrices(Mat4d(1.0), weird, 8, 8); }).find("perspective (last row"),
            std::string::npos);
  EXPECT_NE(message([&] { Camera::fromMatrices(Mat4d(1.0), proj, 0, 8); }).find("viewport 0x8"),
            std::string::npos);
  EXPECT_NE(message([&] { Camera::fromMatrices(Mat4d(1.0), proj, 8, 20000); }).find("outside 1..16384"),
            std::string::npos);
  Mat4d badNear = proj;
  badNear[3][2] = 0.5;  // flips the sign of near
  EXPECT_NE(message([&] { Camera::fromMatrices(Mat4d(1.0), badNear, 8, 8); }).find("0 < near < far"),
            std::string::npos);
  EXPECT_NE(message([&] { Camera::lookAt(Vec3d(0), Vec3d(0), Vec3d(0, 1, 0), 45, 1, 2, 8, 8); }).find("not parallel"),
            std::string::npos);
}

}  // namespace
}  // namespace rs
