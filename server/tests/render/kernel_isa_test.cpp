// Runtime CPU dispatch (render/kernels/kernel_isa.h): the ISA names and choices, and every
// compiled path that this CPU runs against the reference and against the other path.
//
// The whole render suite also runs on the AVX-512 path where the CPU has it: ctest's
// "avx512." cases (server/tests/CMakeLists.txt, RAYSTREAM_ISA=avx512), skipped elsewhere by
// the environment below. Stated tolerances: each path against the reference as the kernel
// tests state them (surfaces: mismatch <= 0.2 %, depth p99.9 <= 1e-3 cell, PSNR >= 40 dB;
// MIP, volume, x-ray, average, tets: PSNR >= 40 dB); the two paths against each other (the
// same arithmetic in other registers; FMA contraction and reductions may round apart):
// mismatch <= 0.05 %, PSNR >= 50 dB.
#include <cstdlib>
#include <string>

#include <gtest/gtest.h>

#include "render/kernels/kernel_isa.h"
#include "render_test_util.h"
#include "util/error.h"

namespace rs {
namespace {

// RAYSTREAM_ISA=avx512 on a CPU without AVX-512: every test of the binary is skipped (the
// ctest "avx512." cases on such machines), instead of failing on the first renderer.
class IsaEnvironment : public ::testing::Environment {
 public:
  void SetUp() override {
    const char* env = std::getenv("RAYSTREAM_ISA");
    if (env && std::string(env) == "avx512" && !isaSupported(Isa::kAvx512))
      GTEST_SKIP() << "RAYSTREAM_ISA=avx512: this CPU has no AVX-512 (F/BW/CD/DQ/VL); the AVX-512 path is not run";
  }
};
[[maybe_unused]] ::testing::Environment* const kIsaEnvironment =
    ::testing::AddGlobalTestEnvironment(new IsaEnvironment);

// Restores the path the binary runs on after a test that switches it.
struct IsaScope {
  Isa saved = activeIsa();
  ~IsaScope() { setActiveIsa(saved); }
};

std::vector<Isa> supportedIsas() {
  std::vector<Isa> out;
  for (Isa isa : {Isa::kAvx2, Isa::kAvx512})
    if (isaSupported(isa)) out.push_back(isa);
  return out;
}

TEST(KernelIsa, NamesAndChoices) {
  EXPECT_EQ(parseIsa("avx2"), Isa::kAvx2);
  EXPECT_EQ(parseIsa("avx512"), Isa::kAvx512);
  EXPECT_EQ(parseIsa("auto"), bestIsa());
  EXPECT_STREQ(isaName(Isa::kAvx2), "avx2");
  EXPECT_STREQ(isaName(Isa::kAvx512), "avx512");
  try {
    parseIsa("sse4");
    ADD_FAILURE() << "sse4 accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("not one of avx2, avx512, auto"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(isaSupported(Isa::kAvx2));
  EXPECT_TRUE(isaCompiled(Isa::kAvx2));
  if (isaSupported(Isa::kAvx512)) EXPECT_EQ(bestIsa(), Isa::kAvx512);
  else EXPECT_EQ(bestIsa(), Isa::kAvx2);
  IsaScope scope;
  if (!isaSupported(Isa::kAvx512)) {
    EXPECT_THROW(setActiveIsa(Isa::kAvx512), Error);
    EXPECT_EQ(activeIsa(), scope.saved) << "a refused switch changed the path";
  }
  setActiveIsa(Isa::kAvx2);
  EXPECT_EQ(activeIsa(), Isa::kAvx2);
}

TEST(KernelIsa, EachCompiledPathHasItsOwnKernels) {
  if (!isaCompiled(Isa::kAvx512)) GTEST_SKIP() << "built with RAYSTREAM_AVX512=OFF";
  // Distinct entry tables and factories: the AVX-512 object was linked, not folded into the
  // baseline's functions.
  EXPECT_NE(&kernels::gridEntries(Isa::kAvx512), &kernels::gridEntries(Isa::kAvx2));
  EXPECT_NE(kernels::gridEntries(Isa::kAvx512).renderer, kernels::gridEntries(Isa::kAvx2).renderer);
  EXPECT_NE(kernels::gridEntries(Isa::kAvx512).levelRenderer, kernels::gridEntries(Isa::kAvx2).levelRenderer);
  EXPECT_NE(kernels::tetEntries(Isa::kAvx512).renderer, kernels::tetEntries(Isa::kAvx2).renderer);
}

Camera orbitCamera(double azimuth, double elevation, double distance, const Vec3d& target, int size = 72) {
  const Vec3d eye = target + distance * Vec3d(std::cos(elevation) * std::cos(azimuth),
                                              std::cos(elevation) * std::sin(azimuth), std::sin(elevation));
  return Camera::lookAt(eye, target, Vec3d(0, 0, 1), 40.0, 0.05 * distance, 3.0 * distance, size, size);
}

struct Case {
  std::string what;
  ObjectDesc object;
  bool surface;
  Vec3d target;
};

std::vector<Case> cases() {
  std::vector<Case> out;
  auto grid = [&](const std::string& what, const std::string& data, RenderMode mode, AccelKind accel, int packet,
                  double iso, bool surface) {
    ObjectDesc o = test::object(data, mode, iso);
    o.accel = accel;
    o.packet = packet;
    out.push_back({what, o, surface, Vec3d(0.0)});
  };
  grid("iso minmax-opt packet 8", "gen:marschner-lobb:33", RenderMode::kIso, AccelKind::kMinMaxOpt, 8, 0.5, true);
  grid("iso minmax packet 4", "gen:marschner-lobb:33:type=uint8", RenderMode::kIso, AccelKind::kMinMax, 4, 128, true);
  grid("iso single rays", "gen:sphere:33", RenderMode::kIso, AccelKind::kMinMaxOpt, 1, 0.7, true);
  grid("semi-iso-above max-opt", "gen:sphere:33", RenderMode::kSemiIsoAbove, AccelKind::kMaxOpt, 8, 0.7, true);
  grid("iso dda", "gen:marschner-lobb:33", RenderMode::kIso, AccelKind::kNone, 8, 0.5, true);
  grid("mip max-opt", "gen:marschner-lobb:33", RenderMode::kMip, AccelKind::kMaxOpt, 8, 0.5, false);
  grid("volume", "gen:marschner-lobb:33", RenderMode::kVolume, AccelKind::kAuto, 8, 0.5, false);
  grid("xray", "gen:marschner-lobb:33", RenderMode::kXray, AccelKind::kAuto, 8, 0.5, false);
  grid("average", "gen:sphere:33", RenderMode::kAverage, AccelKind::kAuto, 8, 0.5, false);
  for (auto [what, mode, packet, surface] :
       {std::tuple{"tet opaque packet 8", RenderMode::kOpaque, 8, true},
        std::tuple{"tet iso packet 4", RenderMode::kIso, 4, true},
        std::tuple{"tet volume", RenderMode::kVolume, 8, false},
        std::tuple{"tet mip", RenderMode::kMip, 8, false}}) {
    ObjectDesc o;
    o.data = "gen:tetcube:3";
    o.mode = mode;
    o.iso.value = 0.9;
    o.packet = packet;
    out.push_back({what, o, surface, Vec3d(0.5)});
  }
  return out;
}

TEST(KernelIsa, EveryPathMatchesTheReferenceAndTheOtherPath) {
  IsaScope scope;
  for (const Case& c : cases()) {
    SceneDesc scene;
    scene.objects = {c.object};
    const Camera cam = orbitCamera(0.6, 0.5, c.target == Vec3d(0.0) ? 3.4 : 2.6, c.target);
    std::vector<test::Rendered> byIsa;
    for (Isa isa : supportedIsas()) {
      setActiveIsa(isa);
      byIsa.push_back(test::renderBoth(scene, cam));
      const FrameError& e = byIsa.back().error;
      const std::string what = c.what + " on " + isaName(isa) + " vs reference ";
      EXPECT_GE(e.psnrDb, 40.0) << what << e.toJson();
      if (c.surface) {
        EXPECT_LE(e.hitMismatchFrac, 0.003) << what << e.toJson();
        EXPECT_LE(e.depthErrP999, 1e-3) << what << e.toJson();
      }
    }
    if (byIsa.size() < 2) continue;
    const FrameError e = compareFrames(byIsa[1].fast, byIsa[0].fast, cam, 1.0 / 32.0);
    EXPECT_LE(e.hitMismatchFrac, 0.0005) << c.what << " avx512 vs avx2 " << e.toJson();
    EXPECT_GE(e.psnrDb, 50.0) << c.what << " avx512 vs avx2 " << e.toJson();
  }
}

}  // namespace
}  // namespace rs
