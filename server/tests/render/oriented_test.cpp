// World coordinates (issue 20): NIfTI sform / qform (flipped and oblique headers, qfac -1) place
// a grid in its physical frame. Files are written here byte by byte; the expected positions
// come from the NIfTI-1 formulas on the voxel indices, independent of VTK's reader. A bright
// block must land where the header says, in the loader, the frame renderer, the reference
// and picks.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "data/source.h"
#include "render/render_test_util.h"

namespace rs {
namespace {

constexpr int kNx = 20, kNy = 16, kNz = 12;
// The block: voxels i 3..6, j 4..7, k 5..8 (value 200; the rest 10).
bool inBlock(int i, int j, int k) { return i >= 3 && i <= 6 && j >= 4 && j <= 7 && k >= 5 && k <= 8; }

struct Header {
  float pixdim[4] = {1, 1, 1, 1};  // qfac, dx, dy, dz
  short qformCode = 0, sformCode = 0;
  float quat[3] = {0, 0, 0}, qoffset[3] = {0, 0, 0};
  float srow[3][4] = {{1, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, 0}};
};

std::string writeNifti(const std::string& name, const Header& h) {
  std::vector<char> b(352, 0);
  const auto put = [&](size_t at, const auto& v) { std::memcpy(b.data() + at, &v, sizeof v); };
  put(0, int32_t(348));
  const int16_t dim[8] = {3, kNx, kNy, kNz, 1, 1, 1, 1};
  std::memcpy(b.data() + 40, dim, sizeof dim);
  put(70, int16_t(2));  // uint8
  put(72, int16_t(8));
  const float pix[8] = {h.pixdim[0], h.pixdim[1], h.pixdim[2], h.pixdim[3], 1, 0, 0, 0};
  std::memcpy(b.data() + 76, pix, sizeof pix);
  put(108, 352.0f);
  b[123] = 2;  // mm
  put(252, h.qformCode);
  put(254, h.sformCode);
  std::memcpy(b.data() + 256, h.quat, sizeof h.quat);
  std::memcpy(b.data() + 268, h.qoffset, sizeof h.qoffset);
  std::memcpy(b.data() + 280, h.srow, sizeof h.srow);
  std::memcpy(b.data() + 344, "n+1\0", 4);
  for (int k = 0; k < kNz; ++k)
    for (int j = 0; j < kNy; ++j)
      for (int i = 0; i < kNx; ++i) b.push_back(char(inBlock(i, j, k) ? 200 : 10));
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "raystream-oriented-test";
  std::filesystem::create_directories(dir);
  const std::string path = (dir / name).string();
  std::ofstream(path, std::ios::binary).write(b.data(), std::streamsize(b.size()));
  return path;
}

// NIfTI-1: the world position of voxel (i, j, k) by the header's sform (method 3) or qform (2).
Vec3d niftiWorld(const Header& h, double i, double j, double k) {
  if (h.sformCode > 0) {
    Vec3d w;
    for (int r = 0; r < 3; ++r) w[r] = h.srow[r][0] * i + h.srow[r][1] * j + h.srow[r][2] * k + h.srow[r][3];
    return w;
  }
  const double b = h.quat[0], c = h.quat[1], d = h.quat[2];
  const double a = std::sqrt(std::max(0.0, 1.0 - b * b - c * c - d * d));
  const double R[3][3] = {{a * a + b * b - c * c - d * d, 2 * (b * c - a * d), 2 * (b * d + a * c)},
                          {2 * (b * c + a * d), a * a + c * c - b * b - d * d, 2 * (c * d - a * b)},
                          {2 * (b * d - a * c), 2 * (c * d + a * b), a * a + d * d - c * c - b * b}};
  const double qfac = h.pixdim[0] < 0 ? -1.0 : 1.0;
  const Vec3d p(i * h.pixdim[1], j * h.pixdim[2], qfac * k * h.pixdim[3]);
  Vec3d w;
  for (int r = 0; r < 3; ++r) w[r] = R[r][0] * p.x + R[r][1] * p.y + R[r][2] * p.z + h.qoffset[r];
  return w;
}

// The block's centre in the loaded grid (its bright points' mean), placed in the world.
Vec3d loadedBlockCentre(const Volume& v) {
  const FieldData& f = v.fieldStep("", 0);
  Vec3d sum(0.0);
  int n = 0;
  for (int64_t k = 0; k < v.dims[2]; ++k)
    for (int64_t j = 0; j < v.dims[1]; ++j)
      for (int64_t i = 0; i < v.dims[0]; ++i)
        if (f.valueAt(uint64_t(i + v.dims[0] * (j + v.dims[1] * k))) > 100) {
          sum += Vec3d(v.planes[0][size_t(i)], v.planes[1][size_t(j)], v.planes[2][size_t(k)]);
          ++n;
        }
  const Vec3d g = sum / double(n);
  return v.worldFromGrid ? Vec3d(*v.worldFromGrid * Vec4d(g, 1.0)) : g;
}

struct Case {
  const char* name;
  Header h;
};

std::vector<Case> cases() {
  std::vector<Case> out;
  Header flip;  // sform: x flipped (LAS-like), anisotropic voxels, an offset
  flip.pixdim[1] = 2, flip.pixdim[2] = 2, flip.pixdim[3] = 2.5;
  flip.sformCode = 1;
  float s1[3][4] = {{-2, 0, 0, 30}, {0, 2, 0, -10}, {0, 0, 2.5f, 5}};
  std::memcpy(flip.srow, s1, sizeof s1);
  out.push_back({"sform-flipped", flip});
  Header oblique;  // qform: 30 degrees about z, then 10 about x, and an offset
  oblique.pixdim[1] = 1.5f, oblique.pixdim[2] = 1.5f, oblique.pixdim[3] = 2;
  oblique.qformCode = 1;
  const double hz = 15.0 * M_PI / 180.0, hx = 5.0 * M_PI / 180.0;  // half angles
  // q = qz * qx (w, x, y, z)
  const double w = std::cos(hz) * std::cos(hx), x = std::cos(hz) * std::sin(hx), y = std::sin(hz) * std::sin(hx),
               z = std::sin(hz) * std::cos(hx);
  oblique.quat[0] = float(x), oblique.quat[1] = float(y), oblique.quat[2] = float(z);
  (void)w;
  oblique.qoffset[0] = -12, oblique.qoffset[1] = 7, oblique.qoffset[2] = 40;
  out.push_back({"qform-oblique", oblique});
  Header qfac;  // qform, identity rotation, qfac -1: k runs down
  qfac.pixdim[0] = -1, qfac.pixdim[3] = 3;
  qfac.qformCode = 1;
  qfac.qoffset[2] = 50;
  out.push_back({"qfac-minus-one", qfac});
  return out;
}

TEST(Oriented, TheLoaderPlacesTheGridWhereTheHeaderSays) {
  for (const Case& c : cases()) {
    const DataSet d = openData(writeNifti(std::string(c.name) + ".nii", c.h));
    ASSERT_TRUE(d.volume->worldFromGrid) << c.name;
    EXPECT_EQ(d.volume->space, "RAS");
    const Vec3d want = niftiWorld(c.h, 4.5, 5.5, 6.5);
    const Vec3d got = loadedBlockCentre(*d.volume);
    EXPECT_LT(glm::length(got - want), 1e-4) << c.name << ": (" << got.x << ", " << got.y << ", " << got.z << ") vs ("
                                             << want.x << ", " << want.y << ", " << want.z << ")";
    // The grid's corners in the world are the header's corner voxels.
    const Box3d wb = d.volume->worldBounds();
    for (int corner = 0; corner < 8; ++corner) {
      const Vec3d v = niftiWorld(c.h, (corner & 1) ? kNx - 1 : 0, (corner & 2) ? kNy - 1 : 0, (corner & 4) ? kNz - 1 : 0);
      for (int a = 0; a < 3; ++a) EXPECT_TRUE(v[a] >= wb.lo[a] - 1e-6 && v[a] <= wb.hi[a] + 1e-6) << c.name;
    }
    // gridPoint inverts the placement.
    const Vec3d back = d.volume->gridPoint(Vec3d(*d.volume->worldFromGrid * Vec4d(1.25, 2.5, 3.75, 1.0)));
    EXPECT_LT(glm::length(back - Vec3d(1.25, 2.5, 3.75)), 1e-9);
  }
  // Without a qform or sform the grid stays in its voxel frame.
  const DataSet plain = openData(writeNifti("plain.nii", Header{}));
  EXPECT_FALSE(plain.volume->worldFromGrid);
}

TEST(Oriented, FramesAndReferenceAgreeAndSeeTheBlockWhereItIs) {
  for (const Case& c : cases()) {
    const std::string path = writeNifti(std::string(c.name) + ".nii", c.h);
    SceneDesc desc;
    ObjectDesc o = test::object(path, RenderMode::kIso, 100.0);
    o.accel = AccelKind::kAuto;
    desc.objects = {o};
    // Look at the block's centre from outside along a tilted direction.
    const Vec3d centre = niftiWorld(c.h, 4.5, 5.5, 6.5);
    const Vec3d eye = centre + Vec3d(40, -30, 60);
    const Camera cam = Camera::lookAt(eye, centre, Vec3d(0, 0, 1), 30, 1, 500, 64, 64);
    const test::Rendered r = test::renderBoth(desc, cam);
    size_t hits = 0;
    for (size_t i = 0; i < r.fast.pixelCount(); ++i) hits += r.fast.hit(i);
    EXPECT_GT(hits, 100u) << c.name;  // the block is in view where the header puts it
    EXPECT_LE(r.error.hitMismatchFrac, 0.01) << c.name;
    EXPECT_LE(r.error.depthErrP99, 1e-3) << c.name;
    EXPECT_GE(r.error.psnrDb, 40.0) << c.name;
    // The centre pixel looks at the block: its depth lies between the block's near and far faces.
    const size_t mid = 32 * 64 + 32;
    ASSERT_TRUE(r.reference.hit(mid)) << c.name;
    const double dCentre = cam.linearDepth(centre);
    EXPECT_LT(r.reference.depth[mid], dCentre) << c.name;
    EXPECT_GT(r.reference.depth[mid], dCentre - 8.0) << c.name;  // within the block's half size
  }
}

}  // namespace
}  // namespace rs
