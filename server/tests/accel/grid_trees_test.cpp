// The implicit kd-trees against brute force: every node's range bounds its cells (and is
// exact / one bit from exact where the thesis says), every cell is one leaf, the stored
// slots are used once each, and memory is what the thesis says.
#include "accel/grid/grid_trees.h"

#include <gtest/gtest.h>

#include <set>

#include "data/source.h"
#include "test_util.h"

namespace rs {
namespace {

template <typename T>
struct Exact {  // exact key range of every cell, by brute force
  using Key = typename KeyTraits<T>::Key;
  std::array<int32_t, 3> cells;
  std::vector<Key> lo, hi;
  std::vector<bool> empty;
  Exact(const Volume& v, const FieldData& f) : cells(cellDims(v)) {
    const T* d = f.as<T>();
    const int64_t nx = v.dims[0], ny = v.dims[1];
    for (int32_t k = 0; k < cells[2]; ++k)
      for (int32_t j = 0; j < cells[1]; ++j)
        for (int32_t i = 0; i < cells[0]; ++i) {
          Key a = std::numeric_limits<Key>::max(), b = 0;
          bool bad = false;
          for (int c = 0; c < 8; ++c) {
            const T x = d[((k + ((c >> 2) & 1)) * ny + j + ((c >> 1) & 1)) * nx + i + (c & 1)];
            if constexpr (std::is_floating_point_v<T>) bad |= !std::isfinite(x);
            a = std::min(a, KeyTraits<T>::key(x));
            b = std::max(b, KeyTraits<T>::key(x));
          }
          lo.push_back(a);
          hi.push_back(b);
          empty.push_back(bad);
        }
  }
  // Range over the real cells of a box; false when it holds none (or only empty ones).
  bool range(const IBox& box, Key& a, Key& b) const {
    a = std::numeric_limits<Key>::max();
    b = 0;
    bool any = false;
    for (int32_t k = box.lo[2]; k < std::min(box.hi[2], cells[2]); ++k)
      for (int32_t j = box.lo[1]; j < std::min(box.hi[1], cells[1]); ++j)
        for (int32_t i = box.lo[0]; i < std::min(box.hi[0], cells[0]); ++i) {
          const size_t c = size_t((int64_t(k) * cells[1] + j) * cells[0] + i);
          if (empty[c]) continue;
          any = true;
          a = std::min(a, lo[c]);
          b = std::max(b, hi[c]);
        }
    return any;
  }
};

// Visits every node depth first; f(node, depth) for each.
template <typename Tree, typename F>
void forEachNode(const Tree& tree, const typename Tree::Node& n, F&& f) {
  f(n);
  if (tree.isLeaf(n)) return;
  const int axis = longestAxis(n.box);
  typename Tree::Node l, r;
  tree.children(n, axis, tree.split(n, axis), l, r);
  forEachNode(tree, l, f);
  forEachNode(tree, r, f);
}

template <typename T, typename Tree>
void checkKeyTree(const std::string& spec, bool hasMin, int bitsLost) {
  SCOPED_TRACE(spec + " " + Tree::kName);
  const DataSet d = openData(spec);
  const Volume& v = *d.volume;
  const FieldData& f = v.fields[0].steps[0];
  const Tree tree(v, f);
  const Exact<T> exact(v, f);
  size_t leaves = 0;
  std::set<std::array<int32_t, 3>> seen;
  std::set<int64_t> positions;
  forEachNode(tree, tree.rootNode(), [&](const typename Tree::Node& n) {
    if (tree.isLeaf(n)) {
      if (tree.realCell(n)) {
        ++leaves;
        EXPECT_TRUE(seen.insert({n.box.lo[0], n.box.lo[1], n.box.lo[2]}).second) << "cell visited twice";
      }
      return;
    }
    // Nodes that store slots (opt trees: volume > 2; complete: every inner node) own them.
    const int64_t storing = std::string(Tree::kName).find("opt") != std::string::npos ? 2 : 1;
    if (n.box.volume() > storing) EXPECT_TRUE(positions.insert(n.pos).second) << "two nodes share a position";
    typename KeyTraits<T>::Key a, b;
    if (!exact.range(n.box, a, b)) return;  // only padding / empty cells: any range is fine
    EXPECT_GE(uint64_t(n.hi), uint64_t(b)) << "max not conservative";
    EXPECT_LE(uint64_t(n.hi), uint64_t(b) + uint64_t(bitsLost)) << "max too loose";
    if (hasMin) {
      if constexpr (requires { n.lo; }) {
        EXPECT_LE(uint64_t(n.lo), uint64_t(a)) << "min not conservative";
        EXPECT_GE(uint64_t(n.lo) + uint64_t(bitsLost), uint64_t(a)) << "min too loose";
      }
    }
  });
  const auto cells = cellDims(v);
  EXPECT_EQ(leaves, size_t(cells[0]) * cells[1] * cells[2]);
}

TEST(GridTrees, MinMaxIsExact) {
  checkKeyTree<uint8_t, MinMaxTree<uint8_t>>("gen:marschner-lobb:13x9x7:type=uint8", true, 0);
  checkKeyTree<float, MinMaxTree<float>>("gen:sphere:6x11x5", true, 0);
}

TEST(GridTrees, OptimizedMinMaxLosesOneBit) {
  // Odd and even dims (padding), 2-point axes, all types.
  for (const char* spec : {"gen:marschner-lobb:13x9x7:type=uint8", "gen:marschner-lobb:12x10x2:type=uint8",
                           "gen:ramp:3x17x4:type=uint8"})
    checkKeyTree<uint8_t, MinMaxOptTree<uint8_t>>(spec, true, 1);
  checkKeyTree<uint16_t, MinMaxOptTree<uint16_t>>("gen:sphere:9x8x6:type=uint16", true, 1);
  checkKeyTree<int16_t, MinMaxOptTree<int16_t>>("gen:sphere:7x7x10:type=int16", true, 1);
  checkKeyTree<float, MinMaxOptTree<float>>("gen:marschner-lobb:10x7x9", true, 1);
}

TEST(GridTrees, OptimizedMaxLosesOneBit) {
  for (const char* spec : {"gen:marschner-lobb:13x9x7:type=uint8", "gen:sphere:2x5x33:type=uint8"})
    checkKeyTree<uint8_t, MaxOptTree<uint8_t>>(spec, false, 1);
  checkKeyTree<float, MaxOptTree<float>>("gen:plateau:11x6x9", false, 1);
  checkKeyTree<int16_t, MaxOptTree<int16_t>>("gen:ramp:5x6x7:type=int16", false, 1);
}

TEST(GridTrees, MemoryIsWhatTheThesisSays) {
  const DataSet d = openData("gen:marschner-lobb:41x37x29:type=uint16");
  const Volume& v = *d.volume;
  const FieldData& f = v.fields[0].steps[0];
  const double field = double(f.bytes());
  EXPECT_NEAR(MinMaxTree<uint16_t>(v, f).bytes() / field, 2.0, 0.2);
  EXPECT_LE(MinMaxOptTree<uint16_t>(v, f).bytes() / field, 1.0 + 1e-9);
  EXPECT_LE(MaxOptTree<uint16_t>(v, f).bytes() / field, 0.5 + 1e-9);
  const DataSet m = openData("gen:mask:40");
  // The bit tree: 1 bit per point for the field, 1 bit per node.
  const BitTree bits(*m.volume, m.volume->fields[0].steps[0], BitQuery::kSurface);
  EXPECT_LE(bits.bytes(), 2 * (40 * 40 * 40 / 8) + 64);
}

TEST(GridTrees, NonFiniteCellsAreEmpty) {
  test::TempDir dir;
  std::vector<float> v(5 * 5 * 5, 1.0f);
  v[62] = std::nanf("");  // the middle point: all 8 cells around it become empty
  test::writeFile(dir.file("n.raw"), std::string(reinterpret_cast<const char*>(v.data()), v.size() * 4));
  test::writeFile(dir.file("n.raw.json"), R"({"dims": [5, 5, 5], "type": "float32"})");
  const DataSet d = openData(dir.file("n.raw"));
  checkKeyTree<float, MinMaxOptTree<float>>(dir.file("n.raw"), true, 1);
  const MaxOptTree<float> tree(*d.volume, d.volume->fields[0].steps[0]);
  EXPECT_LE(uint64_t(tree.rootNode().hi), uint64_t(KeyTraits<float>::key(1.0f)) + 1);
}

TEST(GridTrees, BitTreeNodesAreTheOrOfTheirCells) {
  const DataSet d = openData("gen:mask:11x13x9");
  const Volume& v = *d.volume;
  for (BitQuery q : {BitQuery::kSurface, BitQuery::kAnyOne, BitQuery::kAnyZero}) {
    const BitTree tree(v, v.fields[0].steps[0], q);
    const auto cellBit = [&](int32_t i, int32_t j, int32_t k) {
      int ones = 0;
      for (int c = 0; c < 8; ++c) ones += tree.point(i + (c & 1), j + ((c >> 1) & 1), k + ((c >> 2) & 1));
      return q == BitQuery::kSurface ? ones > 0 && ones < 8 : q == BitQuery::kAnyOne ? ones > 0 : ones < 8;
    };
    forEachNode(tree, tree.rootNode(), [&](const BitTree::Node& n) {
      if (tree.isLeaf(n)) return;
      bool any = false;
      for (int32_t k = n.box.lo[2]; k < n.box.hi[2]; ++k)
        for (int32_t j = n.box.lo[1]; j < n.box.hi[1]; ++j)
          for (int32_t i = n.box.lo[0]; i < n.box.hi[0]; ++i) any |= cellBit(i, j, k);
      EXPECT_EQ(n.on, any);
    });
  }
  EXPECT_NE(test::errorOf([&] {
              const DataSet s = openData("gen:sphere:8");
              BitTree(*s.volume, s.volume->fields[0].steps[0], BitQuery::kSurface);
            }).find("needs a boolean field"),
            std::string::npos);
}

TEST(GridTrees, BitmaskNodesHoldTheirLabelsAndHashBeyond64) {
  for (const char* spec : {"gen:labels:15x12x10", "gen:labels:17x15x11:count=100"}) {
    const DataSet d = openData(spec);
    const Volume& v = *d.volume;
    const BitmaskTree<uint8_t> tree(v, v.fields[0].steps[0]);
    EXPECT_EQ(tree.maskBits(), std::string(spec).find("count=100") != std::string::npos ? 32 : 16);
    const uint8_t* data = v.fields[0].steps[0].as<uint8_t>();
    forEachNode(tree, tree.rootNode(), [&](const BitmaskTree<uint8_t>::Node& n) {
      if (tree.isLeaf(n)) return;
      uint64_t expect = 0;
      for (int32_t k = n.box.lo[2]; k <= n.box.hi[2]; ++k)
        for (int32_t j = n.box.lo[1]; j <= n.box.hi[1]; ++j)
          for (int32_t i = n.box.lo[0]; i <= n.box.hi[0]; ++i)
            expect |= tree.bitOf(data[(k * v.dims[1] + j) * v.dims[0] + i]);
      EXPECT_EQ(n.mask, expect);
    });
    const LabelSelection s = tree.select({3, 4});
    EXPECT_EQ(s.mask, tree.bitOf(3) | tree.bitOf(4));
    EXPECT_EQ(s.selected[3], 1);
    EXPECT_EQ(s.selected[5], 0);
  }
}

TEST(GridTrees, KeysPreserveOrder) {
  const float values[] = {-std::numeric_limits<float>::infinity(), -1e30f, -2.5f, -0.0f, 0.0f, 1e-30f, 3.0f, 1e30f,
                          std::numeric_limits<float>::infinity()};
  for (size_t i = 1; i < std::size(values); ++i)
    EXPECT_LE(KeyTraits<float>::key(values[i - 1]), KeyTraits<float>::key(values[i])) << values[i];
  for (float x : values) EXPECT_EQ(KeyTraits<float>::value(KeyTraits<float>::key(x)), double(x));
  EXPECT_LT(KeyTraits<int16_t>::key(-5), KeyTraits<int16_t>::key(3));
  EXPECT_EQ(KeyTraits<int16_t>::value(KeyTraits<int16_t>::key(-32768)), -32768.0);
  EXPECT_EQ(keyCeil<uint8_t>(50.5), 51u);
  EXPECT_EQ(keyFloor<uint8_t>(50.5), 50);
  EXPECT_EQ(keyFloor<uint8_t>(-1.0), -1);
  EXPECT_EQ(keyCeil<uint8_t>(300.0), 256u);
}

}  // namespace
}  // namespace rs

namespace rs {
namespace {

// The subtree programs (TreeBuildOptions::programCells) write exactly the bytes of the
// recursion down to single cells, for every tree, type and cut-off, on grids with odd and
// even sides, 2-point axes (padding in the even trees) and non-finite values.
template <typename Tree>
void expectSameBytes(const std::string& spec) {
  SCOPED_TRACE(spec + " " + Tree::kName);
  const DataSet d = openData(spec);
  const Volume& v = *d.volume;
  const FieldData& f = v.fields[0].steps[0];
  const Tree recursive(v, f, TreeBuildOptions{0});
  for (int64_t cutoff : {1, 2, 8, 64, 512, 4096}) {
    const Tree programmed(v, f, TreeBuildOptions{cutoff});
    ASSERT_EQ(recursive.bytes(), programmed.bytes());
    EXPECT_EQ(std::memcmp(recursive.keys(), programmed.keys(), size_t(recursive.bytes())), 0) << "cut-off " << cutoff;
  }
}

// Grids larger than one key region (256 K cells for 8-bit keys, 128 K for 16-bit, 64 K for
// 32-bit), so that regions start inside the grid and end at its faces.
TEST(GridTrees, RegionsAgreeWithBruteForce) {
  const char* u8 = "gen:marschner-lobb:90x80x70:type=uint8";
  checkKeyTree<uint8_t, MinMaxTree<uint8_t>>(u8, true, 0);
  checkKeyTree<uint8_t, MinMaxOptTree<uint8_t>>(u8, true, 1);
  checkKeyTree<uint8_t, MaxOptTree<uint8_t>>(u8, false, 1);
  // Regions that start inside the grid along y and along z (the first split's axis).
  checkKeyTree<uint8_t, MinMaxTree<uint8_t>>("gen:marschner-lobb:40x200x40:type=uint8", true, 0);
  checkKeyTree<uint8_t, MinMaxOptTree<uint8_t>>("gen:marschner-lobb:40x40x200:type=uint8", true, 1);
  checkKeyTree<uint16_t, MinMaxOptTree<uint16_t>>("gen:sphere:61x55x50:type=uint16", true, 1);
  checkKeyTree<float, MinMaxTree<float>>("gen:sphere:51x45x41", true, 0);
  checkKeyTree<float, MaxOptTree<float>>("gen:sphere:51x45x41", false, 1);
}

TEST(GridTrees, ProgramsBuildTheSameTrees) {
  for (const char* spec : {"gen:marschner-lobb:37x41x29:type=uint8", "gen:marschner-lobb:12x10x2:type=uint8",
                           "gen:sphere:2x5x33:type=uint8", "gen:ramp:64x64x64:type=uint8", "gen:ramp:2x2x2:type=uint8"}) {
    expectSameBytes<MinMaxTree<uint8_t>>(spec);
    expectSameBytes<MinMaxOptTree<uint8_t>>(spec);
    expectSameBytes<MaxOptTree<uint8_t>>(spec);
  }
  expectSameBytes<MinMaxTree<uint16_t>>("gen:sphere:31x18x23:type=uint16");
  expectSameBytes<MinMaxOptTree<int16_t>>("gen:sphere:17x27x10:type=int16");
  expectSameBytes<MaxOptTree<int16_t>>("gen:ramp:25x6x37:type=int16");
  test::TempDir dir;
  std::vector<float> values(19 * 23 * 17);
  uint32_t h = 12345;
  for (size_t i = 0; i < values.size(); ++i) {
    h = h * 1664525u + 1013904223u;
    values[i] = (h >> 8) % 97 == 0 ? std::nanf("") : (h >> 8) % 101 == 0 ? -INFINITY : float(h >> 16) - 30000.0f;
  }
  test::writeFile(dir.file("n.raw"), std::string(reinterpret_cast<const char*>(values.data()), values.size() * 4));
  test::writeFile(dir.file("n.raw.json"), R"({"dims": [19, 23, 17], "type": "float32"})");
  for (const std::string spec : {std::string("gen:marschner-lobb:30x27x19"), std::string("gen:plateau:11x46x9"), dir.file("n.raw")}) {
    expectSameBytes<MinMaxTree<float>>(spec);
    expectSameBytes<MinMaxOptTree<float>>(spec);
    expectSameBytes<MaxOptTree<float>>(spec);
  }
}

}  // namespace
}  // namespace rs
