// Histograms, label values and preview grids of fields (data/summary.h).
#include "data/summary.h"

#include <gtest/gtest.h>

#include <numeric>

namespace rs {
namespace {

template <typename T>
Volume volumeOf(const std::array<int64_t, 3>& dims, ScalarType type, const std::function<T(int64_t, int64_t, int64_t)>& f) {
  Volume v;
  v.source = "test";
  v.setRegularGrid(dims, Vec3d(0), Vec3d(1));
  FieldData d = FieldData::allocate(type, uint64_t(v.pointCount()));
  auto* p = static_cast<T*>(d.mutableData());
  for (int64_t z = 0; z < dims[2]; ++z)
    for (int64_t y = 0; y < dims[1]; ++y)
      for (int64_t x = 0; x < dims[0]; ++x) p[(z * dims[1] + y) * dims[0] + x] = f(x, y, z);
  v.fields.push_back({"f", type, {d}});
  return v;
}

TEST(Summary, HistogramCountsEveryValueOnce) {
  const Volume v = volumeOf<uint8_t>({16, 16, 16}, ScalarType::kUint8, [](int64_t x, int64_t y, int64_t) {
    return uint8_t((x * 16 + y) % 256);
  });
  const FieldSummary s = summarizeGridField(v, v.fields[0].steps[0], 0);
  EXPECT_EQ(s.range.min, 0);
  EXPECT_EQ(s.range.max, 255);
  EXPECT_EQ(std::accumulate(s.histogram.begin(), s.histogram.end(), uint64_t(0)), uint64_t(16 * 16 * 16));
  for (int b = 0; b < kHistogramBins; ++b) EXPECT_EQ(s.histogram[size_t(b)], 16u) << b;  // each value 16 times
  EXPECT_TRUE(s.hasLabels);
  EXPECT_EQ(s.labels.size(), 256u);
  EXPECT_TRUE(s.preview.empty());
}

TEST(Summary, LabelsOfSignedFieldsAndTooManyValues) {
  const Volume few = volumeOf<int16_t>({8, 8, 8}, ScalarType::kInt16, [](int64_t x, int64_t, int64_t z) {
    return int16_t(x % 3 == 0 ? -5 : 100 * z);
  });
  const FieldSummary a = summarizeGridField(few, few.fields[0].steps[0], 0);
  ASSERT_TRUE(a.hasLabels);
  EXPECT_EQ(a.labels, (std::vector<int32_t>{-5, 0, 100, 200, 300, 400, 500, 600, 700}));
  const Volume many = volumeOf<uint16_t>({64, 32, 2}, ScalarType::kUint16, [](int64_t x, int64_t y, int64_t) {
    return uint16_t(x + 64 * y);
  });
  EXPECT_FALSE(summarizeGridField(many, many.fields[0].steps[0], 0).hasLabels);  // 2048 values
  const Volume floats = volumeOf<float>({4, 4, 4}, ScalarType::kFloat32, [](int64_t x, int64_t, int64_t) {
    return x == 1 ? std::numeric_limits<float>::quiet_NaN() : float(x);
  });
  const FieldSummary f = summarizeGridField(floats, floats.fields[0].steps[0], 0);
  EXPECT_FALSE(f.hasLabels);
  EXPECT_EQ(std::accumulate(f.histogram.begin(), f.histogram.end(), uint64_t(0)), uint64_t(48));  // NaN skipped
  EXPECT_EQ(f.histogram[0], 16u);
  EXPECT_EQ(f.histogram[255], 16u);  // the maximum goes into the last bin
}

TEST(Summary, PreviewIsTheBlockMeanOverTheRange) {
  // 10 x 6 x 3 points with previewMax 4: blocks of 3 x 2 x 1, preview 4 x 3 x 3.
  const Volume v = volumeOf<float>({10, 6, 3}, ScalarType::kFloat32, [](int64_t x, int64_t, int64_t) {
    return float(x);
  });
  const FieldSummary s = summarizeGridField(v, v.fields[0].steps[0], 4);
  EXPECT_EQ(s.previewDims, (std::array<int, 3>{4, 3, 3}));
  ASSERT_EQ(s.preview.size(), 36u);
  // x blocks {0,1,2}, {3,4,5}, {6,7,8}, {9}: means 1, 4, 7, 9 of the range 0..9.
  const int expect[4] = {int(std::lround(255.0 / 9)), int(std::lround(4 * 255.0 / 9)), int(std::lround(7 * 255.0 / 9)), 255};
  for (int z = 0; z < 3; ++z)
    for (int y = 0; y < 3; ++y)
      for (int x = 0; x < 4; ++x) EXPECT_EQ(s.preview[size_t((z * 3 + y) * 4 + x)], expect[x]) << x << y << z;
}

TEST(Summary, MeshValues) {
  const FieldSummary s = summarizeValues({1.0f, 2.0f, std::numeric_limits<float>::infinity(), 3.0f});
  EXPECT_EQ(s.range.min, 1);
  EXPECT_EQ(s.range.max, 3);
  EXPECT_EQ(s.range.nonFinite, 1u);
  EXPECT_EQ(std::accumulate(s.histogram.begin(), s.histogram.end(), uint64_t(0)), 3u);
}

}  // namespace
}  // namespace rs
