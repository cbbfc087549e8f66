#include "data/generators/generators.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "data/source.h"
#include "test_util.h"

namespace rs {
namespace {

double at(const Volume& v, int64_t i, int64_t j, int64_t k, int step = 0) {
  return v.fields[0].steps[size_t(step)].valueAt(uint64_t((k * v.dims[1] + j) * v.dims[0] + i));
}

TEST(Generators, MarschnerLobbMatchesTheFormula) {
  const DataSet d = openData("gen:marschner-lobb:41");
  ASSERT_TRUE(d.volume);
  const Volume& v = *d.volume;
  EXPECT_EQ(v.dims[0], 41);
  EXPECT_EQ(v.fields[0].type, ScalarType::kFloat32);
  // Centre (0, 0, 0): rho_r(0) = cos(2 pi 6) = 1 -> (1 - 0 + 0.25 * 2) / 2.5 = 0.6.
  EXPECT_NEAR(at(v, 20, 20, 20), 0.6, 1e-6);
  // Corner (-1, -1, -1): r = sqrt(2).
  const double r = std::sqrt(2.0), pi = std::numbers::pi;
  const double expect = (1.0 - std::sin(-pi / 2) + 0.25 * (1.0 + std::cos(2 * pi * 6 * std::cos(pi * r / 2)))) / 2.5;
  EXPECT_NEAR(at(v, 0, 0, 0), expect, 1e-6);
  EXPECT_DOUBLE_EQ(v.bounds().lo.x, -1.0);
  EXPECT_DOUBLE_EQ(v.bounds().hi.z, 1.0);
}

TEST(Generators, SphereRampPlateauSheetChecker) {
  const Volume s = *openData("gen:sphere:21").volume;
  EXPECT_NEAR(at(s, 10, 10, 10), 0.0, 1e-7);
  EXPECT_NEAR(at(s, 20, 10, 10), 1.0, 1e-6);
  const Volume ramp = *openData("gen:ramp:9x5x3:dir=y").volume;
  for (int j = 0; j < 5; ++j) EXPECT_NEAR(at(ramp, 3, j, 1), j / 4.0, 1e-7);
  const Volume plateau = *openData("gen:plateau:33").volume;
  // r = 0.375 lies in the shell [0.3, 0.6]: exactly 0.5.
  EXPECT_EQ(at(plateau, 16 + 6, 16, 16), 0.5);
  EXPECT_NEAR(at(plateau, 16 + 4, 16, 16), 0.45, 1e-7);
  const Volume sheet = *openData("gen:sheet:8x8x9:type=uint8").volume;
  EXPECT_EQ(at(sheet, 2, 3, 4), 255.0);
  EXPECT_EQ(at(sheet, 2, 3, 3), 0.0);
  const Volume checker = *openData("gen:checker:4").volume;
  EXPECT_EQ(at(checker, 1, 0, 0), 1.0);
  EXPECT_EQ(at(checker, 1, 1, 0), 0.0);
}

TEST(Generators, IntegerTypesQuantizeTheFullRange) {
  const Volume u16 = *openData("gen:ramp:5:type=uint16").volume;
  EXPECT_EQ(u16.fields[0].type, ScalarType::kUint16);
  EXPECT_EQ(at(u16, 0, 0, 0), 0.0);
  EXPECT_EQ(at(u16, 4, 0, 0), 65535.0);
  const Volume i16 = *openData("gen:ramp:5:type=int16").volume;
  EXPECT_EQ(at(i16, 0, 0, 0), -32768.0);
  EXPECT_EQ(at(i16, 4, 0, 0), 32767.0);
}

TEST(Generators, TimeStepsNonUniformGridScaleAndOrigin) {
  const Volume v = *openData("gen:sphere:9:steps=4,grid=nonuniform,scale=2,origin=1000000").volume;
  EXPECT_EQ(v.timeSteps(), 4);
  EXPECT_NE(at(v, 2, 4, 4, 0), at(v, 2, 4, 4, 1));  // the sphere moves
  EXPECT_FALSE(v.regular(0));
  EXPECT_DOUBLE_EQ(v.bounds().lo.x, 1e6 - 2.0);
  EXPECT_DOUBLE_EQ(v.bounds().hi.x, 1e6 + 2.0);
  for (int a = 0; a < 3; ++a)
    for (size_t i = 1; i < v.planes[a].size(); ++i) EXPECT_GT(v.planes[a][i], v.planes[a][i - 1]);
}

TEST(Generators, TetCubeIsTheThesisScalabilitySet) {
  for (int q = 0; q <= 3; ++q) {
    const TetMesh m = *openData("gen:tetcube:" + std::to_string(q)).mesh;
    const size_t n = size_t(1) << q;
    EXPECT_EQ(m.tets.size(), n * n * n * 5);
    EXPECT_EQ(m.points.size(), (n + 1) * (n + 1) * (n + 1));
    double volume = 0.0;
    for (size_t t = 0; t < m.tets.size(); ++t) {
      EXPECT_GT(m.signedVolume(t), 0.0);
      volume += m.signedVolume(t);
    }
    EXPECT_NEAR(volume, 1.0, 1e-12);
    // Faces match across sub-cubes: only the cube's surface is boundary (2 triangles per square).
    size_t boundary = 0;
    for (size_t t = 0; t < m.tets.size(); ++t)
      for (int f = 0; f < 4; ++f) {
        const int32_t nb = m.neighbors[t][size_t(f)];
        if (nb < 0) {
          ++boundary;
          continue;
        }
        bool back = false;
        for (int g = 0; g < 4; ++g) back |= m.neighbors[size_t(nb)][size_t(g)] == int32_t(t);
        EXPECT_TRUE(back);
      }
    EXPECT_EQ(boundary, 6 * 2 * n * n);
    EXPECT_EQ(m.fields[0].name, "distance");
    EXPECT_NEAR(m.fields[0].values.back(), std::sqrt(3.0), 1e-6);
  }
  EXPECT_EQ(openData("gen:tetcube:6").mesh->tets.size(), 1310720u);
}

TEST(Generators, TetCubeOriginShiftsPointsNotTheField) {
  const TetMesh a = *openData("gen:tetcube:2").mesh;
  const TetMesh b = *openData("gen:tetcube:2:origin=1000000").mesh;
  ASSERT_EQ(a.points.size(), b.points.size());
  for (size_t i = 0; i < a.points.size(); ++i) EXPECT_EQ(b.points[i], a.points[i] + Vec3d(1e6)) << i;
  EXPECT_EQ(a.fields[0].values, b.fields[0].values);
  EXPECT_EQ(a.tets, b.tets);
  EXPECT_NE(test::errorOf([] { openData("gen:tetcube:2:scale=2"); }).find("unknown option 'scale'"),
            std::string::npos);
}

TEST(Generators, BadSpecsGiveClearErrors) {
  EXPECT_NE(test::errorOf([] { openData("gen:torus:8"); }).find("unknown generator 'torus'"), std::string::npos);
  EXPECT_NE(test::errorOf([] { openData("gen:sphere"); }).find("missing size"), std::string::npos);
  EXPECT_NE(test::errorOf([] { openData("gen:sphere:1"); }).find("2..65536"), std::string::npos);
  EXPECT_NE(test::errorOf([] { openData("gen:sphere:8x8"); }).find("NXxNYxNZ"), std::string::npos);
  EXPECT_NE(test::errorOf([] { openData("gen:sphere:8:type=double"); }).find("type 'double'"), std::string::npos);
  EXPECT_NE(test::errorOf([] { openData("gen:sphere:8:colour=red"); }).find("unknown option 'colour'"),
            std::string::npos);
  EXPECT_NE(test::errorOf([] { openData("gen:sphere:8:steps"); }).find("not key=value"), std::string::npos);
  LoadOptions tiny;
  tiny.maxBytes = 1000;
  EXPECT_NE(test::errorOf([&] { openData("gen:sphere:64", tiny); }).find("memory budget"), std::string::npos);
  EXPECT_NE(test::errorOf([&] { openData("gen:tetcube:5", tiny); }).find("memory budget"), std::string::npos);
}

}  // namespace
}  // namespace rs
