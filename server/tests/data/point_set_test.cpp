// Point sets (issue 25, part 1): CSV, VTK polydata (and file series) and HDF5 (H5MD and plain
// layouts) read into one layout; particles matched across steps; the level-of-detail order;
// bad files refused with clear messages.
#include <gtest/gtest.h>
#include <hdf5.h>

#include <cmath>
#include <map>
#include <sstream>

#include "data/point_set.h"
#include "test_util.h"

namespace rs {
namespace {

using test::errorOf;
using test::TempDir;
using test::writeFile;

// The particle's index in the set's order whose position in a step is (x, y, z), or -1.
int indexAt(const PointSet& p, int step, float x, float y, float z) {
  const float* q = p.stepPositions(step);
  for (uint32_t i = 0; i < p.count; ++i)
    if (q[3 * i] == x && q[3 * i + 1] == y && q[3 * i + 2] == z) return int(i);
  return -1;
}

TEST(PointSetCsv, ColumnsBecomePositionsScalarsAndVectors) {
  const std::string csv =
      "# a comment line\n"
      "\"Points:0\",\"Points:1\",\"Points:2\",temperature,Velocity:0,Velocity:1,Velocity:2,mass\n"
      "0,0,0,10,1,0,0,2\n"
      "1,0,0,20,0,2,0,\n"
      "0,1,0,30,0,0,3,4\n";
  const PointSet p = readPointCsv(csv, "a.csv", {});
  EXPECT_EQ(p.count, 3u);
  EXPECT_EQ(p.steps, 1);
  ASSERT_EQ(p.attributes.size(), 3u);
  EXPECT_EQ(p.attributes[0].name, "temperature");
  EXPECT_EQ(p.attributes[1].name, "Velocity");
  EXPECT_EQ(p.attributes[1].components, 3);
  EXPECT_EQ(p.attributes[2].name, "mass");
  EXPECT_DOUBLE_EQ(p.attributes[0].lo, 10.0);
  EXPECT_DOUBLE_EQ(p.attributes[0].hi, 30.0);
  EXPECT_DOUBLE_EQ(p.attributes[1].hi, 3.0);  // a vector's range is its length's
  // The permutation moves each particle's attributes with it.
  const int i = indexAt(p, 0, 1, 0, 0);
  ASSERT_GE(i, 0);
  EXPECT_EQ(p.channel("temperature", 0)[size_t(i)], 20.0f);
  EXPECT_EQ(p.channel("Velocity", 0)[size_t(i)], 2.0f);
  EXPECT_EQ(p.channel("Velocity[1]", 0)[size_t(i)], 2.0f);
  EXPECT_EQ(p.channel("Velocity[0]", 0)[size_t(i)], 0.0f);
  EXPECT_TRUE(std::isnan(p.channel("mass", 0)[size_t(i)]));  // an empty cell
  EXPECT_TRUE(p.channel("", 0).empty());
  EXPECT_NE(errorOf([&] { p.channel("pressure", 0); }).find("temperature, Velocity (vector), mass"), std::string::npos);
  EXPECT_NE(errorOf([&] { p.channel("mass[1]", 0); }).find("is a scalar"), std::string::npos);
  EXPECT_EQ(p.bounds().lo, Vec3d(0.0));
  EXPECT_EQ(p.bounds().hi, Vec3d(1.0, 1.0, 0.0));
}

TEST(PointSetCsv, TimeAndIdColumnsMakeMatchedSteps) {
  // Particle 7 is missing from step 2; steps come out sorted by time; semicolons.
  const std::string csv =
      "id;time;x;y;z;speed\n"
      "7;0.5;1;0;0;1\n"
      "3;0.0;0;0;0;5\n"
      "7;0.0;5;0;0;6\n"
      "3;0.5;0;1;0;7\n"
      "3;1.0;0;2;0;8\n";
  const PointSet p = readPointCsv(csv, "t.csv", {});
  EXPECT_EQ(p.count, 2u);
  EXPECT_EQ(p.steps, 3);
  EXPECT_TRUE(p.matchedById);
  EXPECT_EQ(p.times, (std::vector<double>{0.0, 0.5, 1.0}));
  ASSERT_EQ(p.attributes.size(), 1u);
  // id 3: (0,0,0) -> (0,1,0) -> (0,2,0) at one index in every step.
  const int i3 = indexAt(p, 0, 0, 0, 0) == indexAt(p, 1, 0, 1, 0) ? indexAt(p, 1, 0, 1, 0) : -2;
  ASSERT_GE(i3, 0);
  EXPECT_EQ(indexAt(p, 2, 0, 2, 0), i3);
  const int i7 = 1 - i3;
  EXPECT_EQ(p.stepPositions(1)[3 * i7], 1.0f);
  EXPECT_TRUE(std::isnan(p.stepPositions(2)[3 * i7]));  // absent in the last step
  EXPECT_EQ(p.present(2), 1u);
  EXPECT_EQ(p.channel("speed", 1)[size_t(i3)], 7.0f);
}

TEST(PointSetCsv, StepsWithoutIdsMatchByOrderAndPad) {
  const PointSet p = readPointCsv("step,x,y,z\n0,0,0,0\n0,1,1,1\n1,2,2,2\n", "s.csv", {});
  EXPECT_EQ(p.count, 2u);
  EXPECT_EQ(p.steps, 2);
  EXPECT_FALSE(p.matchedById);
  EXPECT_EQ(p.present(1), 1u);
  EXPECT_FALSE(p.notes.empty());
}

TEST(PointSetCsv, NamedPositionColumnsAndTabs) {
  const PointSet p = readPointCsv("a\tb\tc\tx\n1\t2\t3\t9\n", "n.csv", PointSetOptions{"a,b,c"});
  EXPECT_EQ(p.stepPositions(0)[2], 3.0f);
  ASSERT_EQ(p.attributes.size(), 1u);
  EXPECT_EQ(p.attributes[0].name, "x");
}

TEST(PointSetCsv, LevelOrderPrefixesAreUniformSubsamples) {
  // 20 000 particles on a line sorted by x: any first tenth of the set's order spreads over the
  // whole line (mean and quartiles close to the full set's), not the file's first rows.
  std::ostringstream csv;
  csv << "x,y,z\n";
  const int n = 20000;
  for (int i = 0; i < n; ++i) csv << i << ",0,0\n";
  const PointSet p = readPointCsv(csv.str(), "line.csv", {});
  ASSERT_EQ(p.count, uint32_t(n));
  std::vector<float> xs;
  for (int k = 0; k < n / 10; ++k) xs.push_back(p.stepPositions(0)[3 * k]);
  std::sort(xs.begin(), xs.end());
  EXPECT_NEAR(xs[xs.size() / 4], 0.25 * n, 0.03 * n);
  EXPECT_NEAR(xs[xs.size() / 2], 0.50 * n, 0.03 * n);
  EXPECT_NEAR(xs[3 * xs.size() / 4], 0.75 * n, 0.03 * n);
  // Deterministic: the same file gives the same order.
  const PointSet q = readPointCsv(csv.str(), "line.csv", {});
  EXPECT_EQ(p.positions, q.positions);
}

TEST(PointSetCsv, BadFilesAreRefusedClearly) {
  const auto err = [](const std::string& text, PointSetOptions o = {}) { return errorOf([&] { readPointCsv(text, "bad.csv", o); }); };
  EXPECT_NE(err("").find("is empty"), std::string::npos);
  EXPECT_NE(err("x,y,z\n").find("no rows"), std::string::npos);
  EXPECT_NE(err("1,2,3\n4,5,6\n").find("needs a header row"), std::string::npos);
  EXPECT_NE(err("a,b,c\n1,2,3\n").find("no position columns"), std::string::npos);
  EXPECT_NE(err("x,y,z\n1,2,3\n4,5\n").find("line 3: 2 cells, the header has 3"), std::string::npos);
  EXPECT_NE(err("x,y,z\n1,2,abc\n").find("line 2, column 'z': 'abc' is not a number"), std::string::npos);
  EXPECT_NE(err("x,y,z,x\n1,2,3,4\n").find("names column 'x' twice"), std::string::npos);
  EXPECT_NE(err("x,y,z,id\n1,2,3,4\n1,2,3,4\n").find("id 4 appears twice"), std::string::npos);
  EXPECT_NE(err("x,y,z,id\n1,2,3,4.5\n").find("not an integer id"), std::string::npos);
  EXPECT_NE(err("x,y,z\ninf,2,3\n").find("infinite"), std::string::npos);
  EXPECT_NE(err("x,y,z\nnan,2,3\n").find("no particle has a finite position"), std::string::npos);
  EXPECT_NE(err("x,y,z\n1,2,3\n", PointSetOptions{"a,b"}).find("three columns"), std::string::npos);
  EXPECT_NE(err("x,y,z,time\n1,2,3,\n").find("no finite 'time'"), std::string::npos);
  // Over the memory budget: refused, not allocated.
  LoadOptions small;
  small.maxBytes = 64;
  std::string rows = "x,y,z\n";
  for (int i = 0; i < 100; ++i) rows += "1,2,3\n";
  EXPECT_THROW(readPointCsv(rows, "big.csv", {}, small), BudgetError);
}

// VTK XML polydata, ASCII, written by hand (the format's documented layout).
std::string vtpText(const std::vector<std::array<float, 3>>& pts, const std::vector<int>& ids, const std::vector<float>& temp) {
  std::ostringstream s;
  s << "<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"0.1\" byte_order=\"LittleEndian\">\n<PolyData>\n"
    << "<Piece NumberOfPoints=\"" << pts.size() << "\" NumberOfVerts=\"0\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">\n"
    << "<PointData>\n<DataArray type=\"Float32\" Name=\"temp\" format=\"ascii\">";
  for (float t : temp) s << t << ' ';
  s << "</DataArray>\n<DataArray type=\"Float32\" Name=\"vel\" NumberOfComponents=\"3\" format=\"ascii\">";
  for (size_t i = 0; i < pts.size(); ++i) s << "1 0 " << i << ' ';
  s << "</DataArray>\n<DataArray type=\"Int64\" Name=\"id\" format=\"ascii\">";
  for (int i : ids) s << i << ' ';
  s << "</DataArray>\n</PointData>\n<Points>\n<DataArray type=\"Float32\" NumberOfComponents=\"3\" format=\"ascii\">";
  for (const auto& p : pts) s << p[0] << ' ' << p[1] << ' ' << p[2] << ' ';
  s << "</DataArray>\n</Points>\n</Piece>\n</PolyData>\n</VTKFile>\n";
  return s.str();
}

TEST(PointSetVtk, PolydataPointsAndSeries) {
  TempDir dir;
  writeFile(dir.file("p0.vtp"), vtpText({{0, 0, 0}, {1, 0, 0}}, {4, 9}, {1.5f, 2.5f}));
  writeFile(dir.file("p1.vtp"), vtpText({{1, 1, 0}, {0, 1, 0}}, {9, 4}, {3.5f, 4.5f}));
  auto one = openPointSet(dir.file("p0.vtp"), {});
  EXPECT_EQ(one->count, 2u);
  ASSERT_EQ(one->attributes.size(), 2u);  // temp, vel; the id array matches, it is no attribute
  EXPECT_EQ(one->attributes[1].components, 3);
  writeFile(dir.file("p.vtp.series"),
            R"({"file-series-version": "1.0", "files": [{"name": "p1.vtp", "time": 2.0}, {"name": "p0.vtp", "time": 1.0}]})");
  auto s = openPointSet(dir.file("p.vtp.series"), {});
  EXPECT_EQ(s->steps, 2);
  EXPECT_EQ(s->times, (std::vector<double>{1.0, 2.0}));
  EXPECT_TRUE(s->matchedById);
  // id 4: (0,0,0) at time 1, (0,1,0) at time 2, at one index.
  const int i = indexAt(*s, 0, 0, 0, 0);
  ASSERT_GE(i, 0);
  EXPECT_EQ(indexAt(*s, 1, 0, 1, 0), i);
  EXPECT_EQ(s->channel("temp", 1)[size_t(i)], 4.5f);
  // Members must lie beside the series.
  writeFile(dir.file("up.vtp.series"), R"({"files": [{"name": "../p0.vtp", "time": 0}]})");
  EXPECT_NE(errorOf([&] { openPointSet(dir.file("up.vtp.series"), {}); }).find("must lie beside the series"), std::string::npos);
  writeFile(dir.file("typo.vtp.series"), R"({"files": [{"name": "p0.vtp", "tme": 0}]})");
  EXPECT_NE(errorOf([&] { openPointSet(dir.file("typo.vtp.series"), {}); }).find("time"), std::string::npos);
  writeFile(dir.file("broken.vtp"), vtpText({{0, 0, 0}}, {1}, {1.0f}).substr(0, 200));
  EXPECT_NE(errorOf([&] { openPointSet(dir.file("broken.vtp"), {}); }).find("broken.vtp"), std::string::npos);
  // A huge component count: refused before VTK's reader loops on it (found by fuzz_points).
  std::string huge = vtpText({{0, 0, 0}}, {1}, {1.0f});
  huge.replace(huge.find("NumberOfComponents=\"3\""), 22, "NumberOfComponents=\"38888888888888\"");
  writeFile(dir.file("huge.vtp"), huge);
  EXPECT_NE(errorOf([&] { openPointSet(dir.file("huge.vtp"), {}); }).find("is not an integer in 1..1024"), std::string::npos);
  EXPECT_NE(errorOf([&] { openPointSet(dir.file("none.csv"), {}); }).find("cannot open"), std::string::npos);
  EXPECT_NE(errorOf([&] { openPointSet(dir.file("p0.stl"), {}); }).find("not a point set file"), std::string::npos);
}

// HDF5 files written with the HDF5 C library.
void writeDataset(hid_t loc, const std::string& path, const std::vector<hsize_t>& dims, const std::vector<float>& v) {
  const hid_t space = H5Screate_simple(int(dims.size()), dims.data(), nullptr);
  const hid_t lcpl = H5Pcreate(H5P_LINK_CREATE);
  H5Pset_create_intermediate_group(lcpl, 1);
  const hid_t ds = H5Dcreate2(loc, path.c_str(), H5T_IEEE_F64LE, space, lcpl, H5P_DEFAULT, H5P_DEFAULT);
  ASSERT_GE(ds, 0) << path;
  H5Dwrite(ds, H5T_NATIVE_FLOAT, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data());
  H5Dclose(ds);
  H5Pclose(lcpl);
  H5Sclose(space);
}

void writeIntDataset(hid_t loc, const std::string& path, const std::vector<hsize_t>& dims, const std::vector<int32_t>& v) {
  const hid_t space = H5Screate_simple(int(dims.size()), dims.data(), nullptr);
  const hid_t lcpl = H5Pcreate(H5P_LINK_CREATE);
  H5Pset_create_intermediate_group(lcpl, 1);
  const hid_t ds = H5Dcreate2(loc, path.c_str(), H5T_STD_I32BE, space, lcpl, H5P_DEFAULT, H5P_DEFAULT);  // big endian
  H5Dwrite(ds, H5T_NATIVE_INT32, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data());
  H5Dclose(ds);
  H5Pclose(lcpl);
  H5Sclose(space);
}

TEST(PointSetHdf5, H5mdParticleGroups) {
  TempDir dir;
  const std::string path = dir.file("md.h5");
  const hid_t f = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  // 2 steps, 3 particles; ids reversed in the second step.
  writeDataset(f, "/particles/atoms/position/value", {2, 3, 3}, {0, 0, 0, 1, 0, 0, 2, 0, 0, /**/ 2, 1, 0, 1, 1, 0, 0, 1, 0});
  writeDataset(f, "/particles/atoms/position/time", {2}, {0.0f, 0.25f});
  writeDataset(f, "/particles/atoms/velocity/value", {2, 3, 3}, {1, 0, 0, 2, 0, 0, 3, 0, 0, /**/ 0, 3, 0, 0, 2, 0, 0, 1, 0});
  writeDataset(f, "/particles/atoms/charge/value", {2, 3}, {-1, 0, 1, 1, 0, -1});
  writeIntDataset(f, "/particles/atoms/id/value", {2, 3}, {10, 11, 12, 12, 11, 10});
  H5Fclose(f);
  auto p = openPointSet(path, {});
  EXPECT_EQ(p->count, 3u);
  EXPECT_EQ(p->steps, 2);
  EXPECT_EQ(p->times, (std::vector<double>{0.0, 0.25}));
  EXPECT_TRUE(p->matchedById);
  ASSERT_EQ(p->attributes.size(), 2u);  // charge, velocity (name order)
  EXPECT_EQ(p->attributes[0].name, "charge");
  EXPECT_EQ(p->attributes[1].components, 3);
  // id 10 moves (0,0,0) -> (0,1,0); its charge -1 -> -1 (second row reversed).
  const int i = indexAt(*p, 0, 0, 0, 0);
  ASSERT_GE(i, 0);
  EXPECT_EQ(indexAt(*p, 1, 0, 1, 0), i);
  EXPECT_EQ(p->channel("charge", 1)[size_t(i)], -1.0f);
  EXPECT_EQ(p->channel("velocity", 1)[size_t(i)], 1.0f);
}

TEST(PointSetHdf5, PlainDatasetsAndNamedPositions) {
  TempDir dir;
  const std::string path = dir.file("plain.hdf5");
  const hid_t f = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  writeDataset(f, "/sim/coords", {4, 3}, {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1});
  writeDataset(f, "/sim/mass", {4}, {1, 2, 3, 4});
  writeDataset(f, "/sim/stress", {4, 2}, {0, 0, 0, 0, 0, 0, 0, 0});  // fits no particle shape: skipped
  writeDataset(f, "/tracers/xyz", {2, 3}, {5, 5, 5, 6, 6, 6});
  H5Fclose(f);
  auto p = openPointSet(path, {});
  EXPECT_EQ(p->count, 4u);
  ASSERT_EQ(p->attributes.size(), 1u);
  EXPECT_EQ(p->attributes[0].name, "mass");
  EXPECT_DOUBLE_EQ(p->attributes[0].hi, 4.0);
  bool skipped = false;
  for (const std::string& n : p->notes) skipped |= n.find("/sim/stress") != std::string::npos;
  EXPECT_TRUE(skipped);
  auto q = openPointSet(path, PointSetOptions{"/tracers/xyz"});
  EXPECT_EQ(q->count, 2u);
  EXPECT_NE(errorOf([&] { openPointSet(path, PointSetOptions{"/nope"}); }).find("has no dataset '/nope'"), std::string::npos);
  EXPECT_NE(errorOf([&] { openPointSet(path, PointSetOptions{"/sim/mass"}); }).find("expected (N, 3) or (T, N, 3)"),
            std::string::npos);
}

TEST(PointSetHdf5, BrokenFilesAreRefusedClearly) {
  TempDir dir;
  writeFile(dir.file("text.h5"), "this is not HDF5\n");
  EXPECT_NE(errorOf([&] { openPointSet(dir.file("text.h5"), {}); }).find("is not an HDF5 file"), std::string::npos);
  const std::string path = dir.file("ok.h5");
  const hid_t f = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  writeDataset(f, "/positions", {1000, 3}, std::vector<float>(3000, 1.0f));
  H5Fclose(f);
  const std::string bytes = test::readFile(path);
  writeFile(dir.file("cut.h5"), bytes.substr(0, bytes.size() / 2));
  const std::string cut = errorOf([&] { openPointSet(dir.file("cut.h5"), {}); });
  EXPECT_NE(cut.find("cut.h5"), std::string::npos) << cut;
  // The same bytes from memory (the fuzzer's path).
  EXPECT_EQ(readPointHdf5("mem.h5", {}, {}, &bytes).count, 1000u);
  const std::string half = bytes.substr(0, bytes.size() / 2);
  EXPECT_NE(errorOf([&] { readPointHdf5("mem.h5", {}, {}, &half); }), "");
  const hid_t g = H5Fcreate(dir.file("none.h5").c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  writeDataset(g, "/temperature", {3}, {1, 2, 3});
  H5Fclose(g);
  EXPECT_NE(errorOf([&] { openPointSet(dir.file("none.h5"), {}); }).find("no positions dataset"), std::string::npos);
  // Groups linked in a cycle (hard links to the parent): searched once each, refused (found
  // by fuzz_hdf5: the search walked the cycle to its depth limit, exponentially).
  const hid_t c = H5Fcreate(dir.file("cycle.h5").c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  const hid_t g1 = H5Gcreate2(c, "/a", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  for (const char* n : {"/a/b", "/a/c", "/a/d", "/a/e"}) H5Lcreate_hard(c, "/a", c, n, H5P_DEFAULT, H5P_DEFAULT);
  H5Gclose(g1);
  H5Fclose(c);
  EXPECT_NE(errorOf([&] { openPointSet(dir.file("cycle.h5"), {}); }).find("no positions dataset"), std::string::npos);
}

}  // namespace
}  // namespace rs
