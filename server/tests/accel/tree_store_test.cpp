// Stored key trees (accel/tree_store.h): a tree mapped from its file equals the tree built,
// key for key; files that do not match (other data, another kind, damaged, truncated) are
// never used; a tree folder that cannot be written only costs the storing.
#include "accel/tree_store.h"

#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>

#include "accel/pyramid_cache.h"
#include "data/source.h"
#include "test_util.h"

namespace rs {
namespace {

template <typename Tree>
void expectSame(const Tree& a, const Tree& b) {
  const auto x = a.stored(), y = b.stored();
  EXPECT_EQ(x.cells, y.cells);
  EXPECT_EQ(x.padded, y.padded);
  ASSERT_EQ(x.count, y.count);
  EXPECT_EQ(std::memcmp(x.keys, y.keys, x.count * sizeof(*x.keys)), 0);
}

template <typename Tree>
void roundTrip(const std::string& spec) {
  test::TempDir dir;
  DataSet d = openData(spec);
  auto v = std::const_pointer_cast<Volume>(d.volume);
  v->treeDir = dir.file("trees");
  const FieldData& f = v->fields.front().steps.front();
  bool loaded = true;
  const Tree built = storedOrBuiltTree<Tree>(*v, f, &loaded);
  EXPECT_FALSE(loaded);
  const std::string path = treeFilePath(v->treeDir, Tree::kName, f.type(), fieldFingerprint(f));
  ASSERT_TRUE(std::filesystem::exists(path)) << path;
  const Tree mapped = storedOrBuiltTree<Tree>(*v, f, &loaded);
  EXPECT_TRUE(loaded);
  expectSame(built, mapped);
  expectSame(built, Tree(*v, f));
}

TEST(TreeStore, MappedTreesEqualBuiltOnesForEveryKindAndType) {
  roundTrip<MinMaxOptTree<uint8_t>>("gen:marschner-lobb:41");
  roundTrip<MaxOptTree<uint8_t>>("gen:marschner-lobb:41");
  roundTrip<MinMaxTree<uint8_t>>("gen:marschner-lobb:41");
  roundTrip<MinMaxOptTree<uint16_t>>("gen:sphere:33:type=uint16");
  roundTrip<MaxOptTree<int16_t>>("gen:sphere:33:type=int16");
  roundTrip<MinMaxOptTree<float>>("gen:marschner-lobb:30:type=float32");
}

TEST(TreeStore, FilesThatDoNotMatchAreNeverUsed) {
  test::TempDir dir;
  DataSet d = openData("gen:marschner-lobb:41");
  auto v = std::const_pointer_cast<Volume>(d.volume);
  v->treeDir = dir.file("trees");
  const FieldData& f = v->fields.front().steps.front();
  using Tree = MinMaxOptTree<uint8_t>;
  (void)storedOrBuiltTree<Tree>(*v, f);
  const uint64_t fp = fieldFingerprint(f);
  const std::string path = treeFilePath(v->treeDir, Tree::kName, f.type(), fp);
  const std::string good = test::readFile(path);
  std::string why;
  EXPECT_TRUE(loadTreeFile(path, Tree::kName, 1, fp, cellDims(*v), &why)) << why;
  EXPECT_FALSE(loadTreeFile(path, Tree::kName, 1, fp + 1, cellDims(*v), &why));
  EXPECT_EQ(why, "built for other data");
  EXPECT_FALSE(loadTreeFile(path, "max-opt", 1, fp, cellDims(*v), &why));
  EXPECT_EQ(why, "another kind of tree");
  EXPECT_FALSE(loadTreeFile(path, Tree::kName, 2, fp, cellDims(*v), &why));
  EXPECT_FALSE(loadTreeFile(path, Tree::kName, 1, fp, {40, 40, 39}, &why));
  EXPECT_EQ(why, "built for another grid");
  test::writeFile(path, good.substr(0, good.size() - 1));
  EXPECT_FALSE(loadTreeFile(path, Tree::kName, 1, fp, cellDims(*v), &why));
  EXPECT_NE(why.find("truncated"), std::string::npos) << why;
  test::writeFile(path, good.substr(0, 100));
  EXPECT_FALSE(loadTreeFile(path, Tree::kName, 1, fp, cellDims(*v), &why));
  std::string other = good;
  other[0] = 'X';
  test::writeFile(path, other);
  EXPECT_FALSE(loadTreeFile(path, Tree::kName, 1, fp, cellDims(*v), &why));
  // A damaged file is built again and replaced.
  bool loaded = true;
  const Tree t = storedOrBuiltTree<Tree>(*v, f, &loaded);
  EXPECT_FALSE(loaded);
  EXPECT_EQ(test::readFile(path), good);
  expectSame(t, Tree(*v, f));
}

TEST(TreeStore, AChangedFieldGetsItsOwnFile) {
  DataSet a = openData("gen:marschner-lobb:41");
  DataSet b = openData("gen:sphere:41");
  EXPECT_NE(fieldFingerprint(a.volume->fields.front().steps.front()), fieldFingerprint(b.volume->fields.front().steps.front()));
  // One voxel differs inside a large field: the windows see it only when they cover it, so
  // the fingerprint of a field smaller than the windows hashes every byte.
  FieldData c = FieldData::allocate(ScalarType::kUint8, 1000);
  const uint64_t before = fieldFingerprint(c);
  static_cast<uint8_t*>(c.mutableData())[500] = 1;
  EXPECT_NE(before, fieldFingerprint(c));
}

TEST(TreeStore, PyramidLevelsAreStoredBesideTheTreesAndMappedAgain) {
  test::TempDir dir;
  DataSet d = openData("gen:marschner-lobb:64");
  auto v = std::const_pointer_cast<Volume>(d.volume);
  v->treeDir = dir.file("trees");
  ASSERT_GE(pyramidLevels(*v), 2);
  for (PyramidFilter filter : {PyramidFilter::kAverage, PyramidFilter::kMax}) {
    AccelCache first, second;  // two processes: nothing shared but the folder
    const auto built = pyramidVolume(first, v, "", 0, filter, 2);
    const auto mapped = pyramidVolume(second, v, "", 0, filter, 2);
    ASSERT_TRUE(mapped->fields.front().steps.front().mapped());
    EXPECT_FALSE(built->fields.front().steps.front().mapped());
    EXPECT_EQ(mapped->dims, built->dims);
    EXPECT_EQ(mapped->planes, built->planes);
    EXPECT_EQ(mapped->fields.front().name, built->fields.front().name);
    const FieldData& a = built->fields.front().steps.front();
    const FieldData& b = mapped->fields.front().steps.front();
    ASSERT_EQ(a.bytes(), b.bytes());
    EXPECT_EQ(std::memcmp(a.data(), b.data(), a.bytes()), 0);
    // The same bytes as a level built from the level below without any store.
    const auto one = downsampleVolume(*v, "", 0, filter);
    const auto two = downsampleVolume(*one, "", 0, filter);
    EXPECT_EQ(std::memcmp(two->fields.front().steps.front().data(), b.data(), b.bytes()), 0);
    // Levels keep the folder, so their own trees are stored too.
    EXPECT_EQ(mapped->treeDir, v->treeDir);
  }
}

TEST(TreeStore, AFolderThatCannotBeWrittenOnlyCostsTheStoring) {
  test::TempDir dir;
  DataSet d = openData("gen:marschner-lobb:41");
  auto v = std::const_pointer_cast<Volume>(d.volume);
  test::writeFile(dir.file("file"), "x");
  v->treeDir = dir.file("file") + "/trees";  // below a regular file: cannot be created
  bool loaded = true;
  const auto t = storedOrBuiltTree<MaxOptTree<uint8_t>>(*v, v->fields.front().steps.front(), &loaded);
  EXPECT_FALSE(loaded);
  EXPECT_GT(t.bytes(), 0u);
}

}  // namespace
}  // namespace rs
