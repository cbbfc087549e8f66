// Runtime CPU dispatch (see kernel_isa.h) and the public kernel factories, which call the
// active ISA's entries. Compiled once, at the baseline.
#include "render/kernels/kernel_isa.h"
#include "render/transformed_renderer.h"

#include <atomic>
#include <cstdlib>

#include "render/kernels/grid/grid_factory.h"
#include "render/kernels/tet/tet_kernels.h"
#include "util/error.h"

#ifndef RS_HAVE_AVX512_KERNELS
#define RS_HAVE_AVX512_KERNELS 0
#endif

namespace rs {
namespace {

[[maybe_unused]] bool cpuHasAvx512() {
  // libgcc's CPU model checks the CPUID bits and, with XGETBV, that the OS saves the
  // opmask and ZMM state; x86-64-v4 is F, BW, CD, DQ and VL.
  __builtin_cpu_init();
  return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
         __builtin_cpu_supports("avx512cd") && __builtin_cpu_supports("avx512dq") &&
         __builtin_cpu_supports("avx512vl");
}

// setActiveIsa's choice, or -1: the environment's.
std::atomic<int> gActive{-1};

// RAYSTREAM_ISA, read once: the ISA, or the error to report.
struct EnvChoice {
  Isa isa = Isa::kAvx2;
  std::string error;
};

}  // namespace

const char* isaName(Isa isa) { return isa == Isa::kAvx512 ? "avx512" : "avx2"; }

bool isaCompiled(Isa isa) { return isa == Isa::kAvx2 || RS_HAVE_AVX512_KERNELS; }

bool isaSupported(Isa isa) {
  if (isa == Isa::kAvx2) return true;  // the baseline: the binary does not start without it
#if RS_HAVE_AVX512_KERNELS && RS_AVX512_KERNELS_ANY_CPU
  return true;  // the "avx512" kernels were compiled for a baseline CPU (server/CMakeLists.txt)
#elif RS_HAVE_AVX512_KERNELS
  static const bool has = cpuHasAvx512();
  return has;
#else
  return false;
#endif
}

Isa bestIsa() { return isaSupported(Isa::kAvx512) ? Isa::kAvx512 : Isa::kAvx2; }

Isa parseIsa(const std::string& name) {
  if (name == "avx2") return Isa::kAvx2;
  if (name == "avx512") return Isa::kAvx512;
  if (name == "auto") return bestIsa();
  throw errorf("RAYSTREAM_ISA '", name, "' is not one of avx2, avx512, auto");
}

namespace {

EnvChoice readEnv() {
  EnvChoice c;
  const char* env = std::getenv("RAYSTREAM_ISA");
  try {
    c.isa = parseIsa(env && *env ? env : "auto");
  } catch (const Error& e) {
    c.error = e.what();
    return c;
  }
  if (!isaSupported(c.isa))
    c.error = RS_HAVE_AVX512_KERNELS
                  ? "RAYSTREAM_ISA=avx512, but this CPU (or its OS) lacks AVX-512 F/BW/CD/DQ/VL"
                  : "RAYSTREAM_ISA=avx512, but this binary was built without the AVX-512 kernels (RAYSTREAM_AVX512=OFF)";
  return c;
}

}  // namespace

Isa activeIsa() {
  const int chosen = gActive.load(std::memory_order_relaxed);
  if (chosen >= 0) return Isa(chosen);
  static const EnvChoice env = readEnv();
  if (!env.error.empty()) throw Error(env.error);
  return env.isa;
}

void setActiveIsa(Isa isa) {
  if (!isaSupported(isa)) throw errorf("ISA ", isaName(isa), " is not available on this CPU or in this build");
  gActive.store(int(isa), std::memory_order_relaxed);
}

namespace kernels {

const GridEntries& gridEntries(Isa isa) {
#if RS_HAVE_AVX512_KERNELS
  if (isa == Isa::kAvx512) return rs_grid_kernels_avx512;
#endif
  return rs_grid_kernels_avx2;
}

const TetEntries& tetEntries(Isa isa) {
#if RS_HAVE_AVX512_KERNELS
  if (isa == Isa::kAvx512) return rs_tet_kernels_avx512;
#endif
  return rs_tet_kernels_avx2;
}

}  // namespace kernels

// Grids in a physical frame are traced in their grid frame (render/transformed_renderer.h).
std::unique_ptr<ObjectRenderer> makeGridRenderer(std::shared_ptr<const Volume> volume, const ObjectDesc& desc,
                                                 const std::vector<Light>& lights, AccelCache& cache,
                                                 std::shared_ptr<const Volume> labelVolume) {
  if (volume->worldFromGrid) {
    const Mat4d t = *volume->worldFromGrid;
    return std::make_unique<TransformedRenderer>(
        kernels::gridEntries(activeIsa()).renderer(std::move(volume), desc, lightsInFrame(lights, t), cache,
                                                   std::move(labelVolume)), t);
  }
  return kernels::gridEntries(activeIsa()).renderer(std::move(volume), desc, lights, cache, std::move(labelVolume));
}

std::unique_ptr<ObjectRenderer> makeGridLevelRenderer(std::shared_ptr<const Volume> volume, const ObjectDesc& desc,
                                                      const std::vector<Light>& lights, AccelCache& cache,
                                                      int level) {
  if (volume->worldFromGrid) {
    const Mat4d t = *volume->worldFromGrid;
    return std::make_unique<TransformedRenderer>(
        kernels::gridEntries(activeIsa()).levelRenderer(std::move(volume), desc, lightsInFrame(lights, t), cache, level), t);
  }
  return kernels::gridEntries(activeIsa()).levelRenderer(std::move(volume), desc, lights, cache, level);
}

std::unique_ptr<ObjectRenderer> makeTetRenderer(std::shared_ptr<const TetMesh> mesh, const ObjectDesc& desc,
                                                const std::vector<Light>& lights,
                                                std::shared_ptr<const TetAccel> accel) {
  return kernels::tetEntries(activeIsa()).renderer(std::move(mesh), desc, lights, std::move(accel));
}

}  // namespace rs
