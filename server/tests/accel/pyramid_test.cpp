// The volume pyramid (data/pyramid.h, accel/pyramid_cache.h): geometry, both filters
// against brute force, missing values, sharing through the cache, and the memory bound.
#include "accel/pyramid_cache.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "data/source.h"

namespace rs {
namespace {

template <typename T>
std::shared_ptr<Volume> makeVolume(std::array<int64_t, 3> dims, ScalarType type, auto value) {
  auto v = std::make_shared<Volume>();
  v->source = "test";
  v->setRegularGrid(dims, Vec3d(-1.0, 2.0, 0.5), Vec3d(0.5, 0.25, 1.0));
  FieldData f = FieldData::allocate(type, uint64_t(v->pointCount()));
  T* d = static_cast<T*>(f.mutableData());
  for (int64_t k = 0; k < dims[2]; ++k)
    for (int64_t j = 0; j < dims[1]; ++j)
      for (int64_t i = 0; i < dims[0]; ++i) d[(k * dims[1] + j) * dims[0] + i] = T(value(i, j, k));
  v->fields.push_back({"f", type, {f}});
  v->validate();
  return v;
}

TEST(Pyramid, PointsAndPlanesKeepTheBox) {
  EXPECT_EQ(coarserPoints(2), 2);
  EXPECT_EQ(coarserPoints(3), 2);
  EXPECT_EQ(coarserPoints(4), 2);
  EXPECT_EQ(coarserPoints(5), 3);
  EXPECT_EQ(coarserPoints(301), 151);
  EXPECT_EQ(coarserPoints(370), 185);
  auto v = makeVolume<float>({9, 10, 3}, ScalarType::kFloat32, [](int64_t, int64_t, int64_t) { return 1.0; });
  auto c = downsampleVolume(*v, "f", 0, PyramidFilter::kAverage);
  EXPECT_EQ(c->dims, (std::array<int64_t, 3>{5, 5, 2}));
  for (int a = 0; a < 3; ++a) {
    EXPECT_EQ(c->planes[size_t(a)].front(), v->planes[size_t(a)].front());
    EXPECT_EQ(c->planes[size_t(a)].back(), v->planes[size_t(a)].back());
  }
  // An even axis (10 points) ends with a cell of three fine cells: rectilinear, same box.
  EXPECT_EQ(c->planes[1][3], v->planes[1][6]);
  EXPECT_EQ(c->planes[1][4], v->planes[1][9]);
  EXPECT_TRUE(c->regular(0));
  EXPECT_FALSE(c->regular(1));
  EXPECT_EQ(c->fields.at(0).name, "f");
  EXPECT_EQ(c->bounds().lo, v->bounds().lo);
  EXPECT_EQ(c->bounds().hi, v->bounds().hi);
}

TEST(Pyramid, AverageKeepsLinearFieldsInsideAndMaxCoversEveryFineValue) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0.0, 100.0);
  std::vector<double> noise(17 * 12 * 9);
  for (double& x : noise) x = u(rng);
  auto ramp = makeVolume<float>({17, 12, 9}, ScalarType::kFloat32,
                                [](int64_t i, int64_t j, int64_t k) { return 0.5 * double(i) - 2.0 * double(j) + 3.0 * double(k); });
  auto avg = downsampleVolume(*ramp, "f", 0, PyramidFilter::kAverage);
  const auto& ad = avg->fieldStep("f", 0);
  for (int64_t k = 1; k + 1 < avg->dims[2]; ++k)
    for (int64_t j = 1; j + 1 < avg->dims[1]; ++j)
      for (int64_t i = 1; i + 1 < avg->dims[0]; ++i) {
        const int64_t fi = pyramidFineIndex(i, avg->dims[0], 17), fj = pyramidFineIndex(j, avg->dims[1], 12),
                      fk = pyramidFineIndex(k, avg->dims[2], 9);
        if (fi + 1 >= 17 || fj + 1 >= 12 || fk + 1 >= 9) continue;  // next to a border
        EXPECT_NEAR(ad.valueAt(uint64_t((k * avg->dims[1] + j) * avg->dims[0] + i)),
                    0.5 * double(fi) - 2.0 * double(fj) + 3.0 * double(fk), 1e-4);
      }
  auto rough = makeVolume<float>({17, 12, 9}, ScalarType::kFloat32,
                                 [&](int64_t i, int64_t j, int64_t k) { return noise[size_t((k * 12 + j) * 17 + i)]; });
  auto mx = downsampleVolume(*rough, "f", 0, PyramidFilter::kMax);
  const auto& md = mx->fieldStep("f", 0);
  EXPECT_EQ(md.range().max, rough->fieldStep("f", 0).range().max);  // the brightest value survives
  // Every fine value is at most some coarse value within two fine points of it.
  for (int64_t k = 0; k < 9; ++k)
    for (int64_t j = 0; j < 12; ++j)
      for (int64_t i = 0; i < 17; ++i) {
        double best = -1.0;
        for (int64_t c = 0; c < mx->dims[2]; ++c)
          for (int64_t b = 0; b < mx->dims[1]; ++b)
            for (int64_t a = 0; a < mx->dims[0]; ++a) {
              if (std::abs(pyramidFineIndex(a, mx->dims[0], 17) - i) > 1 ||
                  std::abs(pyramidFineIndex(b, mx->dims[1], 12) - j) > 2 ||
                  std::abs(pyramidFineIndex(c, mx->dims[2], 9) - k) > 1)
                continue;
              best = std::max(best, md.valueAt(uint64_t((c * mx->dims[1] + b) * mx->dims[0] + a)));
            }
        EXPECT_GE(best, rough->fieldStep("f", 0).valueAt(uint64_t((k * 12 + j) * 17 + i))) << i << " " << j << " " << k;
      }
}

TEST(Pyramid, IntegersRoundAndNanIsMissing) {
  auto v = makeVolume<uint8_t>({5, 5, 5}, ScalarType::kUint8, [](int64_t i, int64_t, int64_t) { return i == 2 ? 255 : 0; });
  auto c = downsampleVolume(*v, "f", 0, PyramidFilter::kAverage);
  // Interior coarse point on fine x = 2: 1/2 * 255 across x, constant across y and z.
  EXPECT_EQ(c->fieldStep("f", 0).valueAt(uint64_t((1 * 3 + 1) * 3 + 1)), 128.0);
  EXPECT_EQ(c->fieldStep("f", 0).type(), ScalarType::kUint8);
  const double nan = std::nan("");
  auto f = makeVolume<float>({5, 5, 5}, ScalarType::kFloat32,
                             [&](int64_t i, int64_t j, int64_t k) { return i == 2 && j == 2 && k == 2 ? nan : 4.0; });
  for (PyramidFilter filter : {PyramidFilter::kAverage, PyramidFilter::kMax}) {
    auto cf = downsampleVolume(*f, "f", 0, filter);
    const auto& d = cf->fieldStep("f", 0);
    for (uint64_t i = 0; i < d.count(); ++i) EXPECT_EQ(d.valueAt(i), 4.0) << pyramidFilterName(filter);
  }
}

TEST(Pyramid, LevelsAreSharedAndWithinASeventhOfTheFinest) {
  AccelCache cache;
  std::shared_ptr<const Volume> v = openData("gen:marschner-lobb:64").volume;
  const int levels = pyramidLevels(*v);
  EXPECT_GE(levels, 2);
  uint64_t points = 0;
  std::shared_ptr<const Volume> below = v;
  for (int l = 1; l <= levels; ++l) {
    auto level = pyramidVolume(cache, v, "", 0, PyramidFilter::kAverage, l);
    EXPECT_EQ(level, pyramidVolume(cache, v, "", 0, PyramidFilter::kAverage, l)) << "built once";
    EXPECT_NE(level, pyramidVolume(cache, v, "", 0, PyramidFilter::kMax, l)) << "filters apart";
    for (int a = 0; a < 3; ++a) EXPECT_EQ(level->dims[size_t(a)], coarserPoints(below->dims[size_t(a)]));
    points += uint64_t(level->pointCount());
    below = level;
  }
  EXPECT_LE(double(points) * 7.0, double(v->pointCount()));
  EXPECT_EQ(pyramidVolume(cache, v, "", 0, PyramidFilter::kAverage, 0), v);
  EXPECT_EQ(cache.entries().size(), size_t(2 * levels));
}

}  // namespace
}  // namespace rs
