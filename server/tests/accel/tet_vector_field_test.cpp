// Tracers in a tet mesh's vector field (issue 25): P1 interpolation reproduces linear fields,
// so on a rotation field only RK4's error remains, as on grids (data/advection_test.cpp).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "accel/tet/tet_vector_field.h"
#include "data/generators/generators.h"
#include "test_util.h"

namespace rs {
namespace {

// The thesis' tet cube (unit cube, 5 tets per sub-cube) with v = (-(y - 0.5), x - 0.5, 0): a
// rotation about the vertical axis through the cube's centre.
std::shared_ptr<TetMesh> rotatingCube() {
  auto mesh = std::make_shared<TetMesh>(*generate("gen:tetcube:3", {}).mesh);
  for (int c = 0; c < 3; ++c) {
    MeshField f{"v[" + std::to_string(c) + "]", {}};
    for (const Vec3d& p : mesh->points) f.values.push_back(float(c == 0 ? -(p.y - 0.5) : c == 1 ? p.x - 0.5 : 0.0));
    mesh->fields.push_back(f);
  }
  return mesh;
}

TEST(TetVectorField, RotationKeepsItsCircles) {
  const auto field = TetVectorField::make(rotatingCube(), "v");
  EXPECT_NEAR(field->maxSpeed(), std::sqrt(0.5), 1e-6);  // at the vertical edges
  AdvectOptions o;
  const double dt = advectionStep(*field, o);
  const int steps = int(std::ceil(2.0 * M_PI / dt));
  o.stepCells *= (2.0 * M_PI / steps) / dt;  // one revolution in whole steps
  o.steps = steps;
  const std::vector<Vec3d> seeds = {{0.8, 0.5, 0.3}, {0.5, 0.1, 0.9}, {0.3, 0.6, 0.5}};
  const auto tracks = advect(*field, seeds, o);
  for (size_t i = 0; i < seeds.size(); ++i) {
    ASSERT_EQ(tracks[i].end, Track::End::kSteps) << trackEndName(tracks[i].end);
    const double r0 = std::hypot(seeds[i].x - 0.5, seeds[i].y - 0.5);
    double drift = 0.0;
    for (const Vec3d& p : tracks[i].points) {
      drift = std::max(drift, std::abs(std::hypot(p.x - 0.5, p.y - 0.5) - r0) / r0);
      ASSERT_NEAR(p.z, seeds[i].z, 1e-6);
    }
    // The cube's points are multiples of 1/8: the float32 values are exact, as on the grid.
    std::printf("tet mesh rotation, seed %zu: radius drift %.3g per revolution (%d steps)\n", i, drift, steps);
    EXPECT_LT(drift, 1e-8);
    EXPECT_LT(glm::length(tracks[i].points.back() - seeds[i]) / r0, 1e-4);
  }
  // Seeds outside the mesh leave at once; the fastest vertices lie on the vertical edges.
  EXPECT_EQ(advect(*field, {Vec3d(2.0)}, o)[0].end, Track::End::kLeft);
  for (const Vec3d& p : field->largest("speed", 4, 0)) EXPECT_NEAR(std::hypot(p.x - 0.5, p.y - 0.5), std::sqrt(0.5), 1e-9);
  EXPECT_NE(test::errorOf([&] { TetVectorField::make(rotatingCube(), "w"); }).find("'w[0]'"), std::string::npos);
}

}  // namespace
}  // namespace rs
