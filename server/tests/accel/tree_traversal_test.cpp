// Traversals yield exactly the cells a ray passes, front to back (single rays and packets),
// and the max-first order visits the same cells when everything is important.
#include "accel/grid/tree_traversal.h"

#include <gtest/gtest.h>

#include <random>

#include "accel/grid/grid_trees.h"
#include "data/source.h"
#include "render/kernels/grid/grid_dda.h"
#include "render/kernels/grid/grid_view.h"

namespace rs {
namespace {

struct GridSetup {
  DataSet data;
  LocalPlanes planes;
  const float* p[3];
  int64_t n[3];
  Vec3f lo, hi;
  explicit GridSetup(const char* spec) : data(openData(spec)) {
    planes = LocalPlanes(*data.volume, data.volume->bounds().lo);
    for (int a = 0; a < 3; ++a) {
      p[a] = planes.p[a].data();
      n[a] = data.volume->dims[size_t(a)];
    }
    lo = Vec3f(0.0f);
    hi = Vec3f(data.volume->bounds().size());
  }
};

std::vector<std::array<int64_t, 3>> ddaCells(const GridSetup& s, const Vec3f& o, const Vec3f& d, float t0, float t1) {
  std::vector<std::array<int64_t, 3>> out;
  GridDda dda(s.p, s.n, o, d, t0, t1);
  CellSpan c;
  while (dda.next(c))
    if (c.tExit - c.tEnter > 1e-5f) out.push_back({c.i, c.j, c.k});
  return out;
}

template <typename Tree>
void checkTree(const char* spec) {
  SCOPED_TRACE(spec);
  GridSetup s(spec);
  const Tree tree(*s.data.volume, s.data.volume->fields[0].steps[0]);
  KeyQuery all{0, std::numeric_limits<uint64_t>::max()};
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  const Vec3f c = 0.5f * s.hi;
  for (int i = 0; i < 200; ++i) {
    const Vec3f o = c + Vec3f(u(rng), u(rng), u(rng)) * 6.0f;
    const Vec3f d = c + Vec3f(u(rng), u(rng), u(rng)) * 0.5f * s.hi - o;
    double t0 = 0.0, t1 = 1e9;
    if (!clipRayToBox(Vec3d(o), Vec3d(d), Box3d{Vec3d(s.lo), Vec3d(s.hi)}, t0, t1)) continue;
    const auto expect = ddaCells(s, o, d, float(t0), float(t1));
    std::vector<std::array<int64_t, 3>> got, maxFirst;
    float last = -1.0f;
    traverseFrontToBack(tree, s.p, o, d, float(t0), float(t1), all, [&](const LeafSpan& l) {
      EXPECT_GE(l.tEnter, last - 1e-4f) << "not front to back";
      last = l.tEnter;
      if (l.tExit - l.tEnter > 1e-5f) got.push_back({l.i, l.j, l.k});
      return false;
    });
    EXPECT_EQ(got, expect);
    traverseMaxFirst(tree, s.p, o, d, float(t0), float(t1), all, [](const auto& n) { return n.hi; },
                     [&](const LeafSpan& l) {
                       if (l.tExit - l.tEnter > 1e-5f) maxFirst.push_back({l.i, l.j, l.k});
                       return false;
                     });
    std::sort(maxFirst.begin(), maxFirst.end());
    auto sorted = expect;
    std::sort(sorted.begin(), sorted.end());
    EXPECT_EQ(maxFirst, sorted);
  }
}

TEST(TreeTraversal, VisitsTheCellsOfTheDdaInOrder) {
  checkTree<MinMaxTree<uint8_t>>("gen:marschner-lobb:13x9x7:type=uint8");
  checkTree<MinMaxOptTree<uint8_t>>("gen:marschner-lobb:12x11x6:type=uint8");
  checkTree<MaxOptTree<float>>("gen:sphere:9x14x5:grid=nonuniform");
}

TEST(TreeTraversal, PacketLanesSeeWhatSingleRaysSee) {
  GridSetup s("gen:marschner-lobb:17x13x11:type=uint8");
  const MinMaxOptTree<uint8_t> tree(*s.data.volume, s.data.volume->fields[0].steps[0]);
  KeyQuery all{0, std::numeric_limits<uint64_t>::max()};
  constexpr int W = 8;
  using F = simd::Float<W>;
  const Vec3f eye = Vec3f(-5.0f, -4.0f, -3.0f);
  for (int tile = 0; tile < 20; ++tile) {
    F o[3], d[3];
    Vec3f os[W], ds[W];
    F n(0.0f), f(1e9f);
    simd::Mask<W> active(true);
    for (int lane = 0; lane < W; ++lane) {
      ds[lane] = 0.5f * s.hi + Vec3f(0.05f * float(lane % 4) + 0.1f * float(tile % 5), 0.07f * float(lane / 4),
                                     0.13f * float(tile / 5)) - eye;
      os[lane] = eye;
      for (int a = 0; a < 3; ++a) {
        o[a].set(lane, eye[a]);
        d[a].set(lane, ds[lane][a]);
      }
      double t0 = 0.0, t1 = 1e9;
      if (!clipRayToBox(Vec3d(eye), Vec3d(ds[lane]), Box3d{Vec3d(s.lo), Vec3d(s.hi)}, t0, t1)) active.set(lane, false);
      n.set(lane, float(t0));
      f.set(lane, float(t1));
    }
    ASSERT_TRUE(packetTraversable<W>(d, active));
    std::vector<std::array<int64_t, 3>> got[W];
    traversePacket<W>(tree, s.p, o, d, n, f, active, all, [&](const LeafSpan& l, const F& nn, const F& ff, auto lanes) {
      for (int lane = 0; lane < W; ++lane)
        if (lanes[lane] && ff[lane] - nn[lane] > 1e-5f) got[lane].push_back({l.i, l.j, l.k});
      return simd::Mask<W>(false);
    });
    for (int lane = 0; lane < W; ++lane) {
      if (!active[lane]) continue;
      EXPECT_EQ(got[lane], ddaCells(s, os[lane], ds[lane], n[lane], f[lane])) << "lane " << lane;
    }
  }
}

TEST(TreeTraversal, UnimportantSubtreesAreSkipped) {
  GridSetup s("gen:sphere:33:type=uint8");
  const MinMaxOptTree<uint8_t> tree(*s.data.volume, s.data.volume->fields[0].steps[0]);
  // Iso at a value no cell holds: nothing is visited.
  KeyQuery none{300, 299};
  int visits = 0;
  traverseFrontToBack(tree, s.p, Vec3f(-1, 1, 1), Vec3f(1, 0.1f, 0.05f), 0.0f, 10.0f, none, [&](const LeafSpan&) {
    ++visits;
    return false;
  });
  EXPECT_EQ(visits, 0);
}

}  // namespace
}  // namespace rs
