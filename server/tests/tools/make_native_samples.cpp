// Writes the samples of tests/data/make_format_samples.py that need the C++ libraries' own
// writers: NRRD (.nrrd raw and gzip, .nhdr + detached data) and MetaImage (.mha compressed,
// .mhd + .raw) through ITK, with a rotated direction and an origin; OpenVDB (.vdb) through
// OpenVDB. The same field as the Python samples, value(x, y, z) = x + 10 y + 100 z on
// 7 x 6 x 5 points; what a reader must find goes into OUT/manifest.json (merged).
//
//   make_native_samples OUT
#include <itkImage.h>
#include <itkImageFileWriter.h>
#include <itkMetaImageIO.h>
#include <itkNrrdImageIO.h>
#include <openvdb/openvdb.h>

#include <cstdio>
#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

namespace {

constexpr int kNx = 7, kNy = 6, kNz = 5;
using nlohmann::json;

template <typename T, unsigned N>
void writeItk(const std::string& path, itk::ImageIOBase* io, bool compress, int steps, const double spacing[3],
              const double origin[3], const double dir[3][3]) {
  using Image = itk::Image<T, N>;
  auto img = Image::New();
  typename Image::SizeType size;
  size[0] = kNx;
  size[1] = kNy;
  size[2] = kNz;
  if constexpr (N == 4) size[3] = unsigned(steps);
  typename Image::RegionType region;
  region.SetSize(size);
  img->SetRegions(region);
  img->Allocate();
  typename Image::SpacingType sp;
  typename Image::PointType o;
  typename Image::DirectionType d;
  d.SetIdentity();
  sp.Fill(1.0);
  o.Fill(0.0);
  for (int a = 0; a < 3; ++a) {
    sp[a] = spacing[a];
    o[a] = origin[a];
    for (int b = 0; b < 3; ++b) d[a][b] = dir[a][b];
  }
  img->SetSpacing(sp);
  img->SetOrigin(o);
  img->SetDirection(d);
  T* p = img->GetBufferPointer();
  for (int t = 0; t < (N == 4 ? steps : 1); ++t)
    for (int z = 0; z < kNz; ++z)
      for (int y = 0; y < kNy; ++y)
        for (int x = 0; x < kNx; ++x) *p++ = T(x + 10 * y + 100 * z + t);
  auto writer = itk::ImageFileWriter<Image>::New();
  writer->SetFileName(path);
  writer->SetImageIO(io);
  writer->SetInput(img);
  writer->SetUseCompression(compress);
  writer->Update();
}

// RAS placement of an ITK (LPS) origin and direction: the reader negates x and y.
json rasTransform(const double origin[3], const double dir[3][3]) {
  json rows = json::array();
  for (int r = 0; r < 3; ++r) {
    const double f = r < 2 ? -1.0 : 1.0;
    rows.push_back({f * dir[r][0], f * dir[r][1], f * dir[r][2], f * origin[r]});
  }
  rows.push_back({0, 0, 0, 1});
  return rows;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: make_native_samples OUT\n");
    return 2;
  }
  const std::filesystem::path out(argv[1]);
  std::filesystem::create_directories(out);
  json manifest;
  const auto mpath = out / "manifest.json";
  if (std::filesystem::exists(mpath)) std::ifstream(mpath) >> manifest;

  // A rotation by 90 degrees about z (LPS), with an origin.
  const double rot[3][3] = {{0, -1, 0}, {1, 0, 0}, {0, 0, 1}};
  const double ident[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  const double sp[3] = {0.5, 0.75, 1.25}, origin[3] = {-10.0, 20.0, 5.0};
  try {
    writeItk<uint16_t, 3>((out / "rotated.nrrd").string(), itk::NrrdImageIO::New(), false, 1, sp, origin, rot);
    manifest["rotated.nrrd"] = {{"dims", {kNx, kNy, kNz}}, {"spacing", {sp[0], sp[1], sp[2]}}, {"unit", "mm"}, {"space", "RAS"},
                                {"world_from_grid", rasTransform(origin, rot)}, {"fields", {{"intensity", {"uint16", 1.0}}}}};
    writeItk<int16_t, 4>((out / "steps.nrrd").string(), itk::NrrdImageIO::New(), true, 3, sp, origin, ident);
    manifest["steps.nrrd"] = {{"dims", {kNx, kNy, kNz}}, {"steps", 3}, {"step_offset", 1}, {"spacing", {sp[0], sp[1], sp[2]}},
                              {"world_from_grid", rasTransform(origin, ident)}, {"fields", {{"intensity", {"int16", 1.0}}}}};
    writeItk<float, 3>((out / "detached.nhdr").string(), itk::NrrdImageIO::New(), false, 1, sp, origin, ident);
    manifest["detached.nhdr"] = {{"dims", {kNx, kNy, kNz}}, {"world_from_grid", rasTransform(origin, ident)},
                                 {"fields", {{"intensity", {"float32", 1.0}}}}};
    writeItk<uint8_t, 3>((out / "compressed.mha").string(), itk::MetaImageIO::New(), true, 1, sp, origin, rot);
    manifest["compressed.mha"] = {{"dims", {kNx, kNy, kNz}}, {"world_from_grid", rasTransform(origin, rot)},
                                  {"fields", {{"intensity", {"uint8", 1.0}}}}};
    writeItk<double, 3>((out / "header.mhd").string(), itk::MetaImageIO::New(), false, 1, sp, origin, ident);
    manifest["header.mhd"] = {{"dims", {kNx, kNy, kNz}}, {"world_from_grid", rasTransform(origin, ident)},
                              {"fields", {{"intensity", {"float32", 1.0}}}}};
  } catch (const itk::ExceptionObject& e) {
    std::fprintf(stderr, "make_native_samples: ITK: %s\n", e.GetDescription());
    return 1;
  }

  // OpenVDB: a float grid active on the 7 x 6 x 5 box at index (0, 0, 0) with the field, voxel
  // size 0.5, translated; a level-set sphere beside it with another transform (skipped).
  openvdb::initialize();
  auto density = openvdb::FloatGrid::create(0.0f);
  density->setName("density");
  density->setTransform(openvdb::math::Transform::createLinearTransform(0.5));
  density->transform().postTranslate(openvdb::Vec3d(1.0, 2.0, 3.0));
  auto acc = density->getAccessor();
  for (int z = 0; z < kNz; ++z)
    for (int y = 0; y < kNy; ++y)
      for (int x = 0; x < kNx; ++x) acc.setValue(openvdb::Coord(x, y, z), float(x + 10 * y + 100 * z));
  auto sphere = openvdb::FloatGrid::create(3.0f);
  sphere->setName("sphere");
  sphere->setTransform(openvdb::math::Transform::createLinearTransform(0.25));
  sphere->tree().setValue(openvdb::Coord(1, 1, 1), -1.0f);
  openvdb::GridPtrVec grids{density, sphere};
  openvdb::io::File((out / "sparse.vdb").string()).write(grids);
  // The dense box is the active box padded by one voxel of background: index -1 .. 7 in x.
  manifest["sparse.vdb"] = {{"dims", {kNx + 2, kNy + 2, kNz + 2}}, {"spacing", {0.5, 0.5, 0.5}}, {"origin", {0.5, 1.5, 2.5}},
                            {"pad", 1}, {"fields", {{"density", {"float32", 1.0}}}}};
  std::ofstream(mpath) << manifest.dump(1) << "\n";
  return 0;
}
