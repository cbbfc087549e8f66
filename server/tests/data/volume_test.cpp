#include "data/volume.h"

#include <gtest/gtest.h>

#include "test_util.h"

namespace rs {
namespace {

Volume smallVolume() {
  Volume v;
  v.source = "test";
  v.setRegularGrid({3, 4, 5}, Vec3d(1, 2, 3), Vec3d(0.5, 1, 2));
  FieldData d = FieldData::allocate(ScalarType::kUint16, uint64_t(v.pointCount()));
  auto* p = static_cast<uint16_t*>(d.mutableData());
  for (int64_t i = 0; i < v.pointCount(); ++i) p[i] = uint16_t(i * 100);
  v.fields.push_back({"density", ScalarType::kUint16, {d}});
  return v;
}

TEST(Volume, RegularGridGeometry) {
  const Volume v = smallVolume();
  v.validate();
  EXPECT_EQ(v.pointCount(), 60);
  EXPECT_EQ(v.cellCount(), 2 * 3 * 4);
  const Box3d b = v.bounds();
  EXPECT_EQ(b.lo, Vec3d(1, 2, 3));
  EXPECT_EQ(b.hi, Vec3d(2, 5, 11));
  EXPECT_TRUE(v.regular(0) && v.regular(1) && v.regular(2));
  EXPECT_DOUBLE_EQ(v.minCellSize(), 0.5);
  EXPECT_EQ(v.timeSteps(), 1);
}

TEST(Volume, NonUniformAxisIsNotRegular) {
  Volume v = smallVolume();
  v.planes[2] = {0.0, 0.1, 0.5, 2.0, 10.0};
  v.validate();
  EXPECT_FALSE(v.regular(2));
  EXPECT_TRUE(v.regular(0));
  EXPECT_DOUBLE_EQ(v.minCellSize(), 0.1);
}

TEST(Volume, FieldRangeAndLookup) {
  const Volume v = smallVolume();
  const ValueRange& r = v.field("density").steps[0].range();
  EXPECT_EQ(r.min, 0.0);
  EXPECT_EQ(r.max, 5900.0);
  EXPECT_EQ(&v.field(""), &v.fields[0]);
  const std::string e = test::errorOf([&] { v.field("temperature"); });
  EXPECT_NE(e.find("no field 'temperature'"), std::string::npos) << e;
  EXPECT_NE(e.find("'density'"), std::string::npos) << e;
  EXPECT_NE(test::errorOf([&] { v.fieldStep("density", 3); }).find("time steps 0..0"), std::string::npos);
}

TEST(Volume, ValidateNamesTheProblem) {
  Volume v = smallVolume();
  v.dims[0] = 1;
  v.planes[0] = {0.0};
  EXPECT_NE(test::errorOf([&] { v.validate(); }).find("at least 2"), std::string::npos);
  v = smallVolume();
  v.planes[1] = {0.0, 1.0, 1.0, 2.0};
  EXPECT_NE(test::errorOf([&] { v.validate(); }).find("increase strictly"), std::string::npos);
  v = smallVolume();
  v.fields[0].steps[0] = FieldData::allocate(ScalarType::kUint16, 10);
  EXPECT_NE(test::errorOf([&] { v.validate(); }).find("10 values for 60"), std::string::npos);
}

TEST(Volume, MemoryReportCountsOwnedBytes) {
  const Volume v = smallVolume();
  const MemoryReport m = v.memory();
  EXPECT_EQ(m.mappedBytes, 0u);
  EXPECT_EQ(m.ownedBytes, 60u * 2u + (3u + 4u + 5u) * 8u);
}

TEST(FieldData, FloatRangeSkipsNonFinite) {
  FieldData d = FieldData::allocate(ScalarType::kFloat32, 5);
  float* p = static_cast<float*>(d.mutableData());
  p[0] = 1.0f;
  p[1] = std::nanf("");
  p[2] = -3.0f;
  p[3] = std::numeric_limits<float>::infinity();
  p[4] = 2.0f;
  const ValueRange& r = d.range();
  EXPECT_EQ(r.min, -3.0);
  EXPECT_EQ(r.max, 2.0);
  EXPECT_EQ(r.nonFinite, 2u);
}

}  // namespace
}  // namespace rs
