// Tracers in vector fields (issue 25): RK4 against analytic flows. Trilinear interpolation is
// exact for fields linear in x, y, z, so the errors measured are the integrator's.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <functional>

#include "data/advection.h"
#include "test_util.h"
#include "util/error.h"

namespace rs {
namespace {

// A grid on [-1, 1]^3 with n points per axis and the vector field f(p) as "v[0..2]" (as VTK
// vector arrays load), one step per entry of fs.
std::shared_ptr<Volume> vectorGrid(int n, const std::vector<std::function<Vec3d(const Vec3d&)>>& fs) {
  auto v = std::make_shared<Volume>();
  v->source = "vector grid";
  const double h = 2.0 / (n - 1);
  v->setRegularGrid({n, n, n}, Vec3d(-1.0), Vec3d(h));
  for (int c = 0; c < 3; ++c) {
    Field f{"v[" + std::to_string(c) + "]", ScalarType::kFloat32, {}};
    for (const auto& fn : fs) {
      FieldData d = FieldData::allocate(ScalarType::kFloat32, uint64_t(n) * n * n);
      auto* x = static_cast<float*>(d.mutableData());
      for (int k = 0; k < n; ++k)
        for (int j = 0; j < n; ++j)
          for (int i = 0; i < n; ++i) x[i + n * (j + n * k)] = float(fn(Vec3d(-1.0) + h * Vec3d(i, j, k))[c]);
      f.steps.push_back(d);
    }
    v->fields.push_back(f);
  }
  v->validate();
  return v;
}

const auto rotation = [](const Vec3d& p) { return Vec3d(-p.y, p.x, 0.0); };

TEST(Advection, RotationFieldKeepsItsCirclesAtTheDefaultStep) {
  const auto field = GridVectorField::make(vectorGrid(33, {rotation}), "v");
  AdvectOptions o;  // step_cells 0.25
  const double dt = advectionStep(field, o);
  // One revolution (period 2 pi) in whole steps: the step is shortened to divide it.
  const int steps = int(std::ceil(2.0 * M_PI / dt));
  o.stepCells *= (2.0 * M_PI / steps) / dt;
  o.steps = steps;
  const std::vector<Vec3d> seeds = {{0.5, 0.0, 0.0}, {0.0, -0.3, 0.2}, {0.7, 0.4, -0.5}, {0.05, 0.02, 0.9}};
  const auto tracks = advect(field, seeds, o);
  double worstDrift = 0.0, worstClose = 0.0;
  for (size_t i = 0; i < seeds.size(); ++i) {
    const Track& t = tracks[i];
    ASSERT_EQ(t.end, Track::End::kSteps) << trackEndName(t.end);
    ASSERT_EQ(t.points.size(), size_t(steps) + 1);
    const double r0 = std::hypot(seeds[i].x, seeds[i].y);
    for (const Vec3d& p : t.points) {
      worstDrift = std::max(worstDrift, std::abs(std::hypot(p.x, p.y) - r0) / r0);
      ASSERT_NEAR(p.z, seeds[i].z, 1e-12);  // no velocity along the axis
    }
    worstClose = std::max(worstClose, glm::length(t.points.back() - seeds[i]) / r0);
  }
  // Issue 25's target: radius drift <= 1e-4 per revolution at the default step.
  EXPECT_LE(worstDrift, 1e-4);
  EXPECT_LE(worstDrift, 1e-8);  // what RK4 gives here (h^4: about 1e-10)
  EXPECT_LE(worstClose, 1e-7);  // back at the seed after one period
  char text[32];
  std::snprintf(text, sizeof text, "%.3g", worstDrift);
  RecordProperty("radius_drift_per_revolution", text);
}

TEST(Advection, Rk4IsFourthOrder) {
  // Halving the step divides the error after a half revolution by about 16.
  const auto field = GridVectorField::make(vectorGrid(17, {rotation}), "v");
  auto errorAt = [&](int steps) {
    AdvectOptions o;
    o.stepCells = (M_PI / steps) * field.maxSpeed() / field.minCell();
    o.steps = steps;
    const auto t = advect(field, {Vec3d(0.8, 0.0, 0.0)}, o);
    return glm::length(t[0].points.back() - Vec3d(-0.8, 0.0, 0.0));
  };
  const double e1 = errorAt(40), e2 = errorAt(80);
  EXPECT_GT(e1 / e2, 12.0) << e1 << " " << e2;
  EXPECT_LT(e1 / e2, 20.0) << e1 << " " << e2;
}

TEST(Advection, UniformFlowIsExactAndTracersStopWhereTheyLeaveTheGrid) {
  const auto field = GridVectorField::make(vectorGrid(9, {[](const Vec3d&) { return Vec3d(1.0, 0.5, 0.0); }}), "v");
  AdvectOptions o;
  o.steps = 10;
  const double dt = advectionStep(field, o);
  EXPECT_NEAR(dt, 0.25 * 0.25 / std::sqrt(1.25), 1e-15);  // cell 0.25, speed sqrt(1.25)
  const auto t = advect(field, {Vec3d(-0.9, -0.5, 0.1), Vec3d(0.7, 0.0, 0.0), Vec3d(2.0, 0.0, 0.0)}, o);
  ASSERT_EQ(t[0].end, Track::End::kSteps);
  for (size_t k = 0; k < t[0].points.size(); ++k)
    EXPECT_NEAR(glm::length(t[0].points[k] - (Vec3d(-0.9, -0.5, 0.1) + double(k) * dt * Vec3d(1.0, 0.5, 0.0))), 0.0,
                1e-12);
  // Near the +x face: the steps that stay inside (RK4 samples up to a step ahead), then it
  // ends as left, at its last point inside.
  EXPECT_EQ(t[1].end, Track::End::kLeft);
  EXPECT_LE(t[1].points.back().x, 1.0);
  EXPECT_EQ(t[1].points.size(), 6u);  // the seed and 5 steps of 0.056 in x: a 6th would sample x > 1
  // A seed outside: one point, left.
  EXPECT_EQ(t[2].end, Track::End::kLeft);
  EXPECT_EQ(t[2].points.size(), 1u);
}

TEST(Advection, TimeVaryingFieldsAreInterpolatedBetweenSteps) {
  // Step 0 moves along +x, step 1 along +y: at field time 0.5 the velocity is their mean.
  const auto field = GridVectorField::make(vectorGrid(5, {[](const Vec3d&) { return Vec3d(1, 0, 0); },
                                                          [](const Vec3d&) { return Vec3d(0, 1, 0); }}),
                                           "v[0],v[1],v[2]");
  EXPECT_EQ(field.timeSteps(), 2);
  Vec3d v;
  ASSERT_EQ(field.sample(Vec3d(0.0), 0.5, v), GridVectorField::Sample::kOk);
  EXPECT_NEAR(glm::length(v - Vec3d(0.5, 0.5, 0.0)), 0.0, 1e-15);
  ASSERT_EQ(field.sample(Vec3d(0.0), 7.0, v), GridVectorField::Sample::kOk);  // clamped to the last step
  EXPECT_NEAR(glm::length(v - Vec3d(0.0, 1.0, 0.0)), 0.0, 1e-15);
  // Advected from t = 0 with one field step per unit time, for one unit: the path integral of
  // (1 - t, t, 0) is (0.5, 0.5, 0) (RK4 is exact for velocities linear in t).
  AdvectOptions o;
  o.stepCells = 0.1 * field.maxSpeed() / field.minCell();  // dt = 0.1
  o.steps = 10;
  const auto t = advect(field, {Vec3d(-0.5, -0.5, 0.0)}, o);
  EXPECT_NEAR(glm::length(t[0].points.back() - Vec3d(0.0, 0.0, 0.0)), 0.0, 1e-12);
}

TEST(Advection, GradedGridsAreSampledExactlyForLinearFields) {
  // Planes graded quadratically (binary search per axis) and a regular grid (index by
  // scaling) give the same trilinear values: a linear field's, to float storage.
  auto graded = std::make_shared<Volume>();
  graded->source = "graded";
  const int n = 12;
  graded->dims = {n, n, n};
  for (int a = 0; a < 3; ++a)
    for (int i = 0; i < n; ++i) graded->planes[size_t(a)].push_back(-1.0 + 2.0 * double(i * i) / double((n - 1) * (n - 1)));
  const auto lin = [](const Vec3d& p) { return Vec3d(p.x + 2.0 * p.y, 0.5 * p.z - p.x, 0.25); };
  for (int c = 0; c < 3; ++c) {
    Field f{"v[" + std::to_string(c) + "]", ScalarType::kFloat32, {FieldData::allocate(ScalarType::kFloat32, uint64_t(n) * n * n)}};
    auto* x = static_cast<float*>(f.steps[0].mutableData());
    for (int k = 0; k < n; ++k)
      for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i)
          x[i + n * (j + n * k)] = float(lin(Vec3d(graded->planes[0][size_t(i)], graded->planes[1][size_t(j)], graded->planes[2][size_t(k)]))[c]);
    graded->fields.push_back(f);
  }
  graded->validate();
  ASSERT_FALSE(graded->regular(0));
  const auto gf = GridVectorField::make(graded, "v");
  const auto rf = GridVectorField::make(vectorGrid(9, {lin}), "v");
  for (const Vec3d& p : {Vec3d(0.1, -0.7, 0.33), Vec3d(-0.99, 0.99, 0.0), Vec3d(0.5, 0.5, -0.25), Vec3d(1.0, 1.0, 1.0)}) {
    Vec3d a, b;
    ASSERT_EQ(gf.sample(p, 0.0, a), GridVectorField::Sample::kOk);
    ASSERT_EQ(rf.sample(p, 0.0, b), GridVectorField::Sample::kOk);
    EXPECT_NEAR(glm::length(a - lin(p)), 0.0, 1e-6);
    EXPECT_NEAR(glm::length(b - lin(p)), 0.0, 1e-6);
  }
}

TEST(Advection, BadInputIsAClearError) {
  auto grid = vectorGrid(5, {rotation});
  try {
    GridVectorField::make(grid, "velocity");
    ADD_FAILURE();
  } catch (const Error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("'velocity[0]'"), std::string::npos) << m;
    EXPECT_NE(m.find("'v[0]'"), std::string::npos) << m;  // the fields that exist
  }
  EXPECT_THROW(GridVectorField::make(grid, "v[0],v[1]"), Error);
  EXPECT_THROW(GridVectorField::make(grid, "v[0],,v[2]"), Error);
  const auto field = GridVectorField::make(grid, "v");
  AdvectOptions o;
  o.stepCells = 0.0;
  EXPECT_THROW(advect(field, {Vec3d(0.0)}, o), Error);
  o = AdvectOptions{};
  o.steps = -1;
  EXPECT_THROW(advect(field, {Vec3d(0.0)}, o), Error);
  // A NaN in the field stops the tracers that reach it; a NaN seed is not finite.
  auto holed = vectorGrid(5, {rotation});
  static_cast<float*>(holed->fields[0].steps[0].mutableData())[2 + 5 * (2 + 5 * 2)] = std::nanf("");
  const auto hf = GridVectorField::make(holed, "v");
  const auto t = advect(hf, {Vec3d(0.1, 0.1, 0.0), Vec3d(std::nan(""), 0.0, 0.0)}, AdvectOptions{});
  EXPECT_EQ(t[0].end, Track::End::kNotFinite);
  EXPECT_EQ(t[1].end, Track::End::kNotFinite);
  // A still field: tracers stay.
  const auto still = GridVectorField::make(vectorGrid(3, {[](const Vec3d&) { return Vec3d(0.0); }}), "v");
  EXPECT_EQ(advect(still, {Vec3d(0.0)}, AdvectOptions{})[0].end, Track::End::kStill);
}

TEST(Advection, SeedsAtTheLargestSpeedsAndOnPlanes) {
  // Rotation: the speed is the distance from the z axis, largest at the grid's four vertical
  // edges (|x| = |y| = 1).
  const auto field = GridVectorField::make(vectorGrid(9, {rotation}), "v");
  const auto top = seedsAtLargest(field, "speed", 36, 0);
  ASSERT_EQ(top.size(), 36u);  // 4 edges x 9 points
  for (const Vec3d& p : top) EXPECT_NEAR(std::hypot(p.x, p.y), std::sqrt(2.0), 1e-12);
  EXPECT_EQ(seedsAtLargest(field, "", 1000, 0).size(), 729u);  // no more than the grid has
  EXPECT_NE(test::errorOf([&] { seedsAtLargest(field, "pressure", 3, 0); }).find("pressure"), std::string::npos);
  // By another field: v[0] = -y is largest at y = -1.
  for (const Vec3d& p : seedsAtLargest(field, "v[0]", 9, 0)) EXPECT_EQ(p.y, -1.0);

  const Box3d box{Vec3d(-1.0), Vec3d(1.0)};
  const auto flat = seedsOnPlane(box, Vec3d(0.0, 0.0, 0.25), Vec3d(0.0, 0.0, 2.0), 100);
  ASSERT_EQ(flat.size(), 100u);
  double lo = 1, hi = -1;
  for (const Vec3d& p : flat) {
    EXPECT_NEAR(p.z, 0.25, 1e-12);
    lo = std::min(lo, p.x), hi = std::max(hi, p.x);
  }
  EXPECT_LT(lo, -0.8);  // spread over the plane's part in the box
  EXPECT_GT(hi, 0.8);
  const auto oblique = seedsOnPlane(box, Vec3d(0.0), Vec3d(1.0, 1.0, 1.0), 50);
  ASSERT_EQ(oblique.size(), 50u);
  for (const Vec3d& p : oblique) {
    EXPECT_NEAR(p.x + p.y + p.z, 0.0, 1e-9);
    for (int a = 0; a < 3; ++a) EXPECT_LE(std::abs(p[a]), 1.0 + 1e-9);
  }
  EXPECT_TRUE(seedsOnPlane(box, Vec3d(0.0, 0.0, 3.0), Vec3d(0.0, 0.0, 1.0), 10).empty());  // misses the box
  EXPECT_THROW(seedsOnPlane(box, Vec3d(0.0), Vec3d(0.0), 10), Error);
}

}  // namespace
}  // namespace rs
