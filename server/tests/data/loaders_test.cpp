// Loaders: VTK formats, NIfTI, raw + JSON sidecar; good files and bad ones (corrupt,
// truncated, lying about their size, over budget) that must give clear errors.
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>

#include "data/mapped_file.h"
#include "data/source.h"
#include "test_util.h"

namespace rs {
namespace {

const char* kCh2better = "/usr/share/mricron/templates/ch2better.nii.gz";

double at(const Volume& v, int64_t i, int64_t j, int64_t k) {
  return v.fields[0].steps[0].valueAt(uint64_t((k * v.dims[1] + j) * v.dims[0] + i));
}

std::string legacyStructuredPoints(int nx, int ny, int nz, const std::string& type) {
  std::string s = "# vtk DataFile Version 3.0\ntest volume\nASCII\nDATASET STRUCTURED_POINTS\n";
  s += "DIMENSIONS " + std::to_string(nx) + " " + std::to_string(ny) + " " + std::to_string(nz) + "\n";
  s += "ORIGIN 1 2 3\nSPACING 0.5 1 2\nPOINT_DATA " + std::to_string(nx * ny * nz) + "\n";
  s += "SCALARS density " + type + " 1\nLOOKUP_TABLE default\n";
  for (int i = 0; i < nx * ny * nz; ++i) s += std::to_string(i % 200) + " ";
  return s + "\n";
}

TEST(Loaders, LegacyStructuredPoints) {
  test::TempDir dir;
  test::writeFile(dir.file("a.vtk"), legacyStructuredPoints(3, 4, 2, "unsigned_char"));
  const Volume v = *openData(dir.file("a.vtk")).volume;
  EXPECT_EQ(v.dims, (std::array<int64_t, 3>{3, 4, 2}));
  EXPECT_EQ(v.fields[0].name, "density");
  EXPECT_EQ(v.fields[0].type, ScalarType::kUint8);
  EXPECT_EQ(v.bounds().lo, Vec3d(1, 2, 3));
  EXPECT_EQ(v.bounds().hi, Vec3d(2, 5, 5));
  EXPECT_EQ(at(v, 2, 1, 1), 17.0);  // index 2 + 3 * (1 + 4 * 1)
}

TEST(Loaders, LegacyTypesKeptOrConverted) {
  test::TempDir dir;
  test::writeFile(dir.file("s.vtk"), legacyStructuredPoints(2, 2, 2, "short"));
  EXPECT_EQ(openData(dir.file("s.vtk")).volume->fields[0].type, ScalarType::kInt16);
  test::writeFile(dir.file("d.vtk"), legacyStructuredPoints(2, 2, 2, "double"));
  const Volume d = *openData(dir.file("d.vtk")).volume;
  EXPECT_EQ(d.fields[0].type, ScalarType::kFloat32);
  ASSERT_FALSE(d.notes.empty());
  EXPECT_NE(d.notes[0].find("converted to float32"), std::string::npos);
}

TEST(Loaders, LegacyRectilinearGrid) {
  test::TempDir dir;
  test::writeFile(dir.file("r.vtk"),
                  "# vtk DataFile Version 3.0\nr\nASCII\nDATASET RECTILINEAR_GRID\nDIMENSIONS 3 2 2\n"
                  "X_COORDINATES 3 float\n0 0.5 2\nY_COORDINATES 2 float\n0 1\nZ_COORDINATES 2 float\n0 3\n"
                  "POINT_DATA 12\nSCALARS t float 1\nLOOKUP_TABLE default\n0 1 2 3 4 5 6 7 8 9 10 11\n");
  const Volume v = *openData(dir.file("r.vtk")).volume;
  EXPECT_EQ(v.planes[0], (std::vector<double>{0, 0.5, 2}));
  EXPECT_FALSE(v.regular(0));
  EXPECT_EQ(v.planes[2], (std::vector<double>{0, 3}));
  EXPECT_EQ(at(v, 1, 1, 1), 10.0);
}

const char* kLegacyTets =
    "# vtk DataFile Version 3.0\ntets\nASCII\nDATASET UNSTRUCTURED_GRID\nPOINTS 5 float\n"
    "0 0 0 1 0 0 0 1 0 0 0 1 1 1 1\nCELLS 3 14\n4 0 1 2 3\n4 1 2 3 4\n3 0 1 2\nCELL_TYPES 3\n10\n10\n5\n"
    "POINT_DATA 5\nSCALARS temp float 1\nLOOKUP_TABLE default\n0 1 2 3 4\n";

TEST(Loaders, LegacyUnstructuredTets) {
  test::TempDir dir;
  test::writeFile(dir.file("t.vtk"), kLegacyTets);
  const TetMesh m = *openData(dir.file("t.vtk")).mesh;
  EXPECT_EQ(m.tets.size(), 2u);
  EXPECT_EQ(m.points.size(), 5u);
  EXPECT_EQ(m.fields[0].name, "temp");
  EXPECT_EQ(m.fields[0].values[4], 4.0f);
  // The two tets share face (1, 2, 3): tet 0's face opposite vertex 0, tet 1's opposite 4.
  EXPECT_EQ(m.neighbors[0][0], 1);
  EXPECT_EQ(m.neighbors[1][3], 0);
  ASSERT_FALSE(m.notes.empty());
  EXPECT_NE(m.notes[0].find("1 0D/1D/2D cells ignored"), std::string::npos);
}

TEST(Loaders, HexahedraAreRefused) {
  test::TempDir dir;
  test::writeFile(dir.file("h.vtk"),
                  "# vtk DataFile Version 3.0\nh\nASCII\nDATASET UNSTRUCTURED_GRID\nPOINTS 8 float\n"
                  "0 0 0 1 0 0 1 1 0 0 1 0 0 0 1 1 0 1 1 1 1 0 1 1\nCELLS 1 9\n8 0 1 2 3 4 5 6 7\n"
                  "CELL_TYPES 1\n12\n");
  const std::string e = test::errorOf([&] { openData(dir.file("h.vtk")); });
  EXPECT_NE(e.find("only tetrahedral meshes"), std::string::npos) << e;
  EXPECT_NE(e.find("vtkHexahedron"), std::string::npos) << e;
}

TEST(Loaders, XmlImageRectilinearAndUnstructured) {
  test::TempDir dir;
  test::writeFile(dir.file("a.vti"),
                  "<?xml version=\"1.0\"?>\n<VTKFile type=\"ImageData\" version=\"0.1\" byte_order=\"LittleEndian\">\n"
                  "<ImageData WholeExtent=\"0 2 0 1 0 1\" Origin=\"0 0 0\" Spacing=\"1 2 3\">\n"
                  "<Piece Extent=\"0 2 0 1 0 1\"><PointData Scalars=\"v\">\n"
                  "<DataArray type=\"UInt16\" Name=\"v\" format=\"ascii\">0 1 2 3 4 5 6 7 8 9 10 1000</DataArray>\n"
                  "</PointData></Piece></ImageData></VTKFile>\n");
  const Volume vi = *openData(dir.file("a.vti")).volume;
  EXPECT_EQ(vi.dims, (std::array<int64_t, 3>{3, 2, 2}));
  EXPECT_EQ(vi.fields[0].type, ScalarType::kUint16);
  EXPECT_EQ(vi.bounds().hi, Vec3d(2, 2, 3));
  EXPECT_EQ(at(vi, 2, 1, 1), 1000.0);

  test::writeFile(dir.file("a.vtr"),
                  "<?xml version=\"1.0\"?>\n<VTKFile type=\"RectilinearGrid\" version=\"0.1\" byte_order=\"LittleEndian\">\n"
                  "<RectilinearGrid WholeExtent=\"0 2 0 1 0 1\"><Piece Extent=\"0 2 0 1 0 1\">\n"
                  "<PointData><DataArray type=\"Float32\" Name=\"f\" format=\"ascii\">0 1 2 3 4 5 6 7 8 9 10 11</DataArray></PointData>\n"
                  "<Coordinates><DataArray type=\"Float64\" format=\"ascii\">0 0.25 1</DataArray>\n"
                  "<DataArray type=\"Float64\" format=\"ascii\">0 2</DataArray>\n"
                  "<DataArray type=\"Float64\" format=\"ascii\">-1 1</DataArray></Coordinates>\n"
                  "</Piece></RectilinearGrid></VTKFile>\n");
  const Volume vr = *openData(dir.file("a.vtr")).volume;
  EXPECT_EQ(vr.planes[0], (std::vector<double>{0, 0.25, 1}));
  EXPECT_EQ(vr.planes[2], (std::vector<double>{-1, 1}));
  EXPECT_EQ(vr.fields[0].type, ScalarType::kFloat32);

  test::writeFile(dir.file("a.vtu"),
                  "<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"0.1\" byte_order=\"LittleEndian\">\n"
                  "<UnstructuredGrid><Piece NumberOfPoints=\"5\" NumberOfCells=\"2\">\n"
                  "<PointData><DataArray type=\"Float32\" Name=\"p\" format=\"ascii\">0 1 2 3 4</DataArray>\n"
                  "<DataArray type=\"Float32\" Name=\"vel\" NumberOfComponents=\"3\" format=\"ascii\">"
                  "0 0 0 1 1 1 2 2 2 3 3 3 4 4 4</DataArray></PointData>\n"
                  "<Points><DataArray type=\"Float32\" NumberOfComponents=\"3\" format=\"ascii\">"
                  "0 0 0 1 0 0 0 1 0 0 0 1 1 1 1</DataArray></Points>\n"
                  "<Cells><DataArray type=\"Int32\" Name=\"connectivity\" format=\"ascii\">0 1 2 3 1 2 3 4</DataArray>\n"
                  "<DataArray type=\"Int32\" Name=\"offsets\" format=\"ascii\">4 8</DataArray>\n"
                  "<DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">10 10</DataArray></Cells>\n"
                  "</Piece></UnstructuredGrid></VTKFile>\n");
  const TetMesh m = *openData(dir.file("a.vtu")).mesh;
  EXPECT_EQ(m.tets.size(), 2u);
  ASSERT_EQ(m.fields.size(), 4u);  // p and the three components of vel
  EXPECT_EQ(m.fields[2].name, "vel[1]");
  EXPECT_EQ(m.fields[2].values[3], 3.0f);
}

// A minimal NIfTI-1 single file: 348-byte header, 4 bytes of extension flags, data.
std::string nifti(int nx, int ny, int nz, int nt, int16_t datatype, int16_t bitpix, float spacing,
                  uint8_t units, const std::string& data) {
  std::string h(352, '\0');
  const auto put = [&](size_t off, auto v) { std::memcpy(&h[off], &v, sizeof v); };
  put(0, int32_t(348));
  const int16_t dim[8] = {int16_t(nt > 1 ? 4 : 3), int16_t(nx), int16_t(ny), int16_t(nz), int16_t(nt), 1, 1, 1};
  std::memcpy(&h[40], dim, sizeof dim);
  put(70, datatype);
  put(72, bitpix);
  const float pixdim[8] = {1.0f, spacing, spacing, spacing * 2, 1.0f, 0, 0, 0};
  std::memcpy(&h[76], pixdim, sizeof pixdim);
  put(108, 352.0f);   // vox_offset
  put(112, 1.0f);     // scl_slope
  h[123] = char(units);
  std::memcpy(&h[344], "n+1\0", 4);
  return h + data;
}

TEST(Loaders, NiftiSpacingUnitsTypesAndTime) {
  test::TempDir dir;
  std::string data(2 * 3 * 4 * 2 * 2, '\0');
  for (size_t i = 0; i < data.size() / 2; ++i) {
    const uint16_t v = uint16_t(i * 7);
    std::memcpy(&data[i * 2], &v, 2);
  }
  test::writeFile(dir.file("a.nii"), nifti(2, 3, 4, 2, 512, 16, 0.25f, 3, data));
  const Volume v = *openData(dir.file("a.nii")).volume;
  EXPECT_EQ(v.dims, (std::array<int64_t, 3>{2, 3, 4}));
  EXPECT_EQ(v.fields[0].type, ScalarType::kUint16);
  EXPECT_EQ(v.unit, "um");
  EXPECT_NEAR(v.planes[0][1], 0.25, 1e-7);
  EXPECT_NEAR(v.planes[2][1], 0.5, 1e-7);
  EXPECT_EQ(v.timeSteps(), 2);
  EXPECT_EQ(v.fields[0].steps[1].valueAt(0), 24.0 * 7);  // first voxel of step 1
}

TEST(Loaders, Ch2betterFromMricronData) {
  if (!std::filesystem::exists(kCh2better)) GTEST_SKIP() << "mricron-data is not installed";
  const Volume v = *openData(kCh2better).volume;
  EXPECT_EQ(v.dims, (std::array<int64_t, 3>{301, 370, 316}));
  EXPECT_EQ(v.fields[0].type, ScalarType::kUint8);
  EXPECT_NEAR(v.planes[0][1] - v.planes[0][0], 0.5, 1e-6);
  EXPECT_EQ(v.unit, "mm");
  EXPECT_EQ(v.fields[0].steps[0].range().max, 130.0);
}

TEST(Loaders, RawSidecarIsMemoryMapped) {
  test::TempDir dir;
  std::string raw(4 * 3 * 2 * 2, '\0');
  for (size_t i = 0; i < raw.size() / 2; ++i) {
    const int16_t v = int16_t(int(i) - 5);
    std::memcpy(&raw[i * 2], &v, 2);
  }
  test::writeFile(dir.file("v.raw"), raw);
  test::writeFile(dir.file("v.raw.json"),
                  R"({"dims": [4, 3, 2], "type": "int16", "spacing": [1, 2, 3], "origin": [10, 0, 0],
                      "unit": "mm", "field": "ct"})");
  const Volume v = *openData(dir.file("v.raw")).volume;  // sidecar found next to the raw file
  EXPECT_TRUE(v.fields[0].steps[0].mapped());
  EXPECT_EQ(v.memory().mappedBytes, raw.size());
  EXPECT_EQ(v.fields[0].name, "ct");
  EXPECT_EQ(at(v, 0, 0, 0), -5.0);
  EXPECT_EQ(at(v, 3, 2, 1), 18.0);
  EXPECT_EQ(v.bounds().lo.x, 10.0);
  EXPECT_EQ(v.bounds().hi.z, 3.0);
}

TEST(Loaders, RawBigEndianPlanesTimeStepsAndFields) {
  test::TempDir dir;
  std::string be;
  for (int i = 0; i < 8 * 2; ++i) {
    be.push_back(char(0));
    be.push_back(char(i));  // big-endian uint16 value i
  }
  test::writeFile(dir.file("be.raw"), be);
  test::writeFile(dir.file("f.raw"), std::string(8 * 4, '\0'));
  test::writeFile(dir.file("multi.json"),
                  R"({"dims": [2, 2, 2], "planes": {"z": [0, 10]},
                      "fields": [{"name": "a", "type": "uint16", "file": "be.raw", "endian": "big", "time_steps": 2},
                                 {"name": "b", "type": "float32", "file": "f.raw"}]})");
  const Volume v = *openData(dir.file("multi.json")).volume;
  EXPECT_EQ(v.fields.size(), 2u);
  EXPECT_EQ(v.timeSteps(), 2);
  EXPECT_EQ(v.fields[0].steps[1].valueAt(3), 11.0);
  EXPECT_FALSE(v.fields[0].steps[0].mapped());  // swapped copy
  EXPECT_TRUE(v.fields[1].steps[0].mapped());
  EXPECT_EQ(v.planes[2][1], 10.0);
}

TEST(Loaders, LargeSparseRawOpensWithoutReading) {
  // 4 GiB of holes: mapping it must not touch the data (no disk blocks are even used).
  test::TempDir dir;
  const std::string raw = dir.file("big.raw");
  {
    FILE* f = std::fopen(raw.c_str(), "wb");
    ASSERT_NE(f, nullptr);
    ASSERT_EQ(ftruncate(fileno(f), off_t(1600) * 1600 * 1600), 0);
    std::fclose(f);
  }
  test::writeFile(raw + ".json", R"({"dims": [1600, 1600, 1600], "type": "uint8"})");
  LoadOptions options;
  options.maxBytes = uint64_t(8) << 30;
  const Volume v = *openData(raw, options).volume;
  EXPECT_EQ(v.pointCount(), int64_t(1600) * 1600 * 1600);
  EXPECT_TRUE(v.fields[0].steps[0].mapped());
  EXPECT_EQ(v.memory().ownedBytes, 1600u * 3u * 8u);  // only the plane coordinates
}

struct BadFile {
  const char* name;
  std::string content;
  const char* expect;  // substring of the error
};

TEST(Loaders, BadFilesGiveClearErrorsNamingTheFile) {
  test::TempDir dir;
  const std::string goodVtk = legacyStructuredPoints(4, 4, 4, "float");
  std::vector<BadFile> cases = {
      {"garbage.vti", "this is not xml at all \x01\x02", "garbage.vti"},
      {"truncated.vti", "<?xml version=\"1.0\"?>\n<VTKFile type=\"ImageData\" version=\"0.1\">\n<ImageData WholeExtent=\"0 9 0 9",
       "truncated.vti"},
      {"empty.vtu", "", "empty.vtu"},
      {"notvtk.vtk", "hello\nworld\n", "not a legacy VTK file"},
      {"lying.vtk",
       "# vtk DataFile Version 3.0\nx\nASCII\nDATASET STRUCTURED_POINTS\nDIMENSIONS 100000 100000 100000\n"
       "ORIGIN 0 0 0\nSPACING 1 1 1\nPOINT_DATA 1\nSCALARS s float 1\nLOOKUP_TABLE default\n0\n",
       "truncated or wrong header"},
      {"lying_points.vtk",
       "# vtk DataFile Version 3.0\nx\nASCII\nDATASET UNSTRUCTURED_GRID\nPOINTS 900000000 float\n0 0 0\n",
       "POINTS claims 900000000"},
      {"truncated.vtk", goodVtk.substr(0, goodVtk.size() / 2), "truncated.vtk"},
      {"polydata.vtk", "# vtk DataFile Version 3.0\nx\nASCII\nDATASET POLYDATA\nPOINTS 0 float\n", "has no points"},
      {"short.nii", nifti(8, 8, 8, 1, 2, 8, 1.0f, 2, std::string(100, '\0')), "truncated"},
      {"bad.nii", std::string(400, 'x'), "bad.nii"},
      {"bad.json", "{\"dims\": [2, 2], \"type\": \"uint8\"}", "'dims' must be an array of 3"},
      {"badtype.json", "{\"dims\": [2, 2, 2], \"type\": \"complex\"}", "is not one of uint8"},
      {"typo.json", "{\"dims\": [2, 2, 2], \"type\": \"uint8\", \"spaceing\": [1, 1, 1]}", "unknown key 'spaceing'"},
      {"nojson.json", "{ not json", "invalid JSON"},
      {"overflow.json", "{\"dims\": [2, 2, 2e999], \"type\": \"uint8\"}", "number overflow"},  // fuzz_raw
      {"deep.json", std::string(100, '[') + std::string(100, ']'), "nested deeper than 64"},
      {"short.json", "{\"dims\": [10, 10, 10], \"type\": \"float32\", \"file\": \"short.raw\"}", "truncated"},
      {"data.xyz", "123", "unknown file type"},
  };
  test::writeFile(dir.file("short.raw"), std::string(100, '\0'));
  for (const BadFile& c : cases) {
    test::writeFile(dir.file(c.name), c.content);
    const std::string e = test::errorOf([&] { openData(dir.file(c.name)); });
    EXPECT_NE(e.find(c.expect), std::string::npos) << c.name << ": " << e;
    EXPECT_FALSE(e.empty()) << c.name;
  }
  EXPECT_NE(test::errorOf([&] { openData(dir.file("missing.nii")); }).find("does not exist"), std::string::npos);
  std::filesystem::create_directories(dir.file("folder.vti"));
  EXPECT_NE(test::errorOf([&] { openData(dir.file("folder.vti")); }).find("is neither a Zarr store"), std::string::npos);
}

// Inputs the fuzzers found (tests/fuzz/corpus/*/regress-*): each crashed VTK or the loader
// before its check existed; now each is a clear error.
TEST(Loaders, FuzzFindingsAreClearErrors) {
  test::TempDir dir;
  std::string unknownType = nifti(4, 3, 2, 1, 2, 8, 1.0f, 2, std::string(24, '\1'));
  const int16_t weird = 0x1002;
  std::memcpy(&unknownType[70], &weird, 2);
  std::string pair = nifti(4, 3, 2, 1, 2, 8, 1.0f, 2, std::string(24, '\1'));
  std::memcpy(&pair[344], "ni1\0", 4);
  std::string analyze = pair;
  std::memcpy(&analyze[344], "\0\0\0\0", 4);
  std::string bitpix = nifti(4, 3, 2, 1, 16, 8, 1.0f, 2, std::string(96, '\1'));
  std::string dims = nifti(4, 3, 2, 1, 2, 8, 1.0f, 2, std::string(24, '\1'));
  const int16_t negative = -3;
  std::memcpy(&dims[42], &negative, 2);
  const std::string tetHead =
      "# vtk DataFile Version 3.0\nt\nASCII\nDATASET UNSTRUCTURED_GRID\nPOINTS 5 float\n"
      "0 0 0 1 0 0 0 1 0 0 0 1 1 1 1\n";
  std::vector<BadFile> cases = {
      {"type.nii", unknownType, "datatype 4098 is not supported"},
      {"pair.nii", pair, ".hdr/.img pair"},
      {"analyze.nii", analyze, "no NIfTI magic"},
      {"bitpix.nii", bitpix, "bitpix 8 does not match datatype 16"},
      {"dims.nii", dims, "dim[1] = -3"},
      {"cells_size.vtk", tetHead + "CELLS 3 4\n4 1 2 3 4\n3 0 1 2\nCELL_TYPES 3\n10\n10\n5\n",
       "does not fit the CELLS size 4"},
      {"cells_prefix.vtk", tetHead + "CELLSX 1 5\n4 0 1 2 3\nCELL_TYPES 1\n10\n", "unknown keyword 'CELLSX'"},
      {"cells_ids.vtk", tetHead + "CELLS 1 5\n4 0 1 2 9\nCELL_TYPES 1\n10\n", "point id 9 of 5 points"},
      {"cell_types.vtk", tetHead + "CELLS 1 5\n4 0 1 2 3\nCELL_TYPES 2\n10\n10\n", "CELL_TYPES lists 2 types for 1"},
      {"format_prefix.vtk",
       "# vtk DataFile Version 3.0\nt\nASCII&\nDATASET UNSTRUCTURED_GRID\nCELLS 4 0\n4 0 1 2 3\n"
       "POINTS 4 float\n0 0 0 1 0 0 0 1 0 0 0 1\nCELL_TYPES 1\n10\n",
       "CELLS before POINTS"},
      {"format_bad.vtk", "# vtk DataFile Version 3.0\nt\nASCXII\nDATASET UNSTRUCTURED_GRID\n", "must say ASCII or BINARY"},
      {"cells_garbage.vtk", tetHead + "41at\nCELLS 1 5\n4 0 1 2 3\nCELL_TYPES 1\n10\n", "unknown keyword '41at'"},
      {"cells_field_first.vtk", tetHead + "FIELD f 1\na 1 1 float\n0\nCELLS 1 5\n4 0 1 2 3\nCELL_TYPES 1\n10\n",
       "FIELD data before the cells"},
      {"cells_first.vtk",
       "# vtk DataFile Version 3.0\nt\nASCII\nDATASET UNSTRUCTURED_GRID\nCELLS 4 0\n4 0 1 2 3\n"
       "POINTS 4 float\n0 0 0 1 0 0 0 1 0 0 0 1\nCELL_TYPES 1\n10\n",
       "CELLS before POINTS"},
      {"cells_twice.vtk", tetHead + "CELLS 1 5\n4 0 1 2 3\nCELLS 1 5\n4 0 1 2 3\nCELL_TYPES 1\n10\n",
       "a second CELLS section"},
      {"types_first.vtk", tetHead + "CELL_TYPES 1\n10\nCELLS 1 5\n4 0 1 2 3\n", "CELL_TYPES before CELLS"},
      {"rect_prefix.vtk",
       "# vtk DataFile Version 3.0\nr\nASCII\nDATASET RECTILINEAR_GRID\nDIMENSIONS 3 2 2\n"
       "X_COORDINATES 3 float\n0 0.5 2\nfieldY_COORDINATES 2 float\n0 1\nZ_COORDINATES 2 float\n0 3\n"
       "POINT_DATA 12\nSCALARS t float 1\nLOOKUP_TABLE default\n0 1 2 3 4 5 6 7 8 9 10 11\n",
       "Y_COORDINATES expected, found 'fieldY_COORDINATES'"},
      {"rect_count.vtk",
       "# vtk DataFile Version 3.0\nr\nASCII\nDATASET RECTILINEAR_GRID\nDIMENSIONS 3 2 2\n"
       "X_COORDINATES 2 float\n0 0.5\nY_COORDINATES 2 float\n0 1\nZ_COORDINATES 2 float\n0 3\n",
       "X_COORDINATES must list 3 values"},
      {"short_points.vtk",
       "# vtk DataFile Version 3.0\nt\nASCII\nDATASET UNSTRUCTURED_GRID\nPOINTS 6 float\n"
       "0 0 0 1 0 0 0 1 0 0 0 1 1 1 1\nCELLS 4 0\n4 0 1 2 3\nCELL_TYPES 1\n10\n",
       "POINTS has fewer than 3 x 6 coordinates"},
      {"three.vtu",
       "<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"0.1\" byte_order=\"LittleEndian\">\n"
       "<UnstructuredGrid><Piece NumberOfPoints=\"4\" NumberOfCells=\"1\">\n"
       "<Points><DataArray type=\"Float32\" NumberOfComponents=\"3\" format=\"ascii\">"
       "0 0 0 1 0 0 0 1 0 0 0 1</DataArray></Points>\n"
       "<Cells><DataArray type=\"Int32\" Name=\"connectivity\" format=\"ascii\">0 1 2</DataArray>\n"
       "<DataArray type=\"Int32\" Name=\"offsets\" format=\"ascii\">3</DataArray>\n"
       "<DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">10</DataArray></Cells>\n"
       "</Piece></UnstructuredGrid></VTKFile>\n",
       "tetrahedron with 3 points"},
      {"inverted.vtr",
       "<?xml version=\"1.0\"?>\n<VTKFile type=\"RectilinearGrid\" version=\"0.1\" byte_order=\"LittleEndian\">\n"
       "<RectilinearGrid WholeExtent=\"5 2 0 1 0 1\"><Piece Extent=\"0 2 0 1 0 1\">\n"
       "<PointData><DataArray type=\"Float32\" Name=\"f\" format=\"ascii\">0 1 2 3 4 5 6 7 8 9 10 11</DataArray></PointData>\n"
       "<Coordinates><DataArray type=\"Float64\" format=\"ascii\">0 0.25 1</DataArray>\n"
       "<DataArray type=\"Float64\" format=\"ascii\">0 2</DataArray>\n"
       "<DataArray type=\"Float64\" format=\"ascii\">-1 1</DataArray></Coordinates>\n"
       "</Piece></RectilinearGrid></VTKFile>\n",
       "inverted.vtr"},
  };
  for (const BadFile& c : cases) {
    test::writeFile(dir.file(c.name), c.content);
    const std::string e = test::errorOf([&] { openData(dir.file(c.name)); });
    EXPECT_NE(e.find(c.expect), std::string::npos) << c.name << ": " << e;
  }
  // The walk accepts the well-formed legacy mesh (and 5.x offsets / connectivity).
  test::writeFile(dir.file("ok.vtk"), kLegacyTets);
  EXPECT_EQ(openData(dir.file("ok.vtk")).mesh->tets.size(), 2u);
  test::writeFile(dir.file("ok5.vtk"),
                  "# vtk DataFile Version 5.1\nt\nASCII\nDATASET UNSTRUCTURED_GRID\nPOINTS 5 float\n"
                  "0 0 0 1 0 0 0 1 0 0 0 1 1 1 1\nCELLS 3 8\nOFFSETS vtktypeint64\n0 4 8\n"
                  "CONNECTIVITY vtktypeint64\n0 1 2 3 1 2 3 4\nCELL_TYPES 2\n10\n10\n");
  EXPECT_EQ(openData(dir.file("ok5.vtk")).mesh->tets.size(), 2u);
}

TEST(Loaders, TruncatedGzipNifti) {
  if (!std::filesystem::exists(kCh2better)) GTEST_SKIP() << "mricron-data is not installed";
  test::TempDir dir;
  const std::string bytes = test::readFile(kCh2better);
  test::writeFile(dir.file("cut.nii.gz"), bytes.substr(0, bytes.size() / 3));
  const std::string e = test::errorOf([&] { openData(dir.file("cut.nii.gz")); });
  EXPECT_NE(e.find("cut.nii.gz"), std::string::npos) << e;
}

TEST(Loaders, OverBudgetIsRefusedBeforeReading) {
  if (!std::filesystem::exists(kCh2better)) GTEST_SKIP() << "mricron-data is not installed";
  LoadOptions tiny;
  tiny.maxBytes = 1 << 20;
  const std::string e = test::errorOf([&] { openData(kCh2better, tiny); });
  EXPECT_NE(e.find("over the memory budget"), std::string::npos) << e;
}

}  // namespace
}  // namespace rs
