// Runtime CPU dispatch of the render kernels: one binary, two instruction sets.
//
// The kernel sources (grid/grid_factory.cpp, grid/grid_dda_kernels.cpp, tet/tet_kernels.cpp) are compiled
// twice: at the build's baseline (x86-64-v3: AVX2, FMA, 8 float lanes) and at x86-64-v4
// (AVX-512 F/BW/CD/DQ/VL: 16 float lanes, 32 vector registers, mask registers). Per-target
// clones of whole translation units rather than Highway's per-op dispatch: the kernels are
// written once on GCC vector extensions (math/simd/packet.h) and templated on the lane
// count, so compiling them for a second target is the whole port. The AVX-512 objects are
// linked into one relocatable object whose symbols are all made local except its entry
// tables (server/CMakeLists.txt): an inline function or template instantiated in both
// copies cannot be merged by the linker into one that runs AVX-512 code on an AVX2-only CPU.
//
// The factories in grid/grid_factory.h and tet/tet_kernels.h call the active ISA's entries. Trees
// and tet structures are built by baseline code for both (the builds are bound by memory,
// and the caches share them between the paths).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "data/tet_mesh.h"
#include "data/volume.h"
#include "render/object_renderer.h"
#include "render/scene.h"

namespace rs {

class AccelCache;
class TetAccel;

enum class Isa { kAvx2, kAvx512 };

// "avx2" | "avx512" (the bench JSON's "isa", /healthz, logs).
const char* isaName(Isa isa);
// Compiled into this binary (RAYSTREAM_AVX512=ON for avx512).
bool isaCompiled(Isa isa);
// Compiled into this binary, and the CPU and OS run it (AVX-512 F, BW, CD, DQ, VL with the
// ZMM and mask state enabled by the OS).
bool isaSupported(Isa isa);
// The widest supported ISA.
Isa bestIsa();
// The path the factories use: RAYSTREAM_ISA ("avx2", "avx512" or "auto", read once), else
// bestIsa(). Throws rs::Error for another value, or for "avx512" where it is not supported.
Isa activeIsa();
// Switches the path for renderers made from now on (tests, bench); throws rs::Error if
// isa is not supported. Renderers already made keep theirs.
void setActiveIsa(Isa isa);
// "avx2" -> kAvx2 ...; throws rs::Error naming the choices.
Isa parseIsa(const std::string& name);

namespace kernels {

// One ISA's kernel factories (grid/grid_factory.cpp and tet/tet_kernels.cpp compiled for it).
struct GridEntries {
  std::unique_ptr<ObjectRenderer> (*renderer)(std::shared_ptr<const Volume> volume, const ObjectDesc& desc,
                                              const std::vector<Light>& lights, AccelCache& cache,
                                              std::shared_ptr<const Volume> labelVolume);
  std::unique_ptr<ObjectRenderer> (*levelRenderer)(std::shared_ptr<const Volume> volume, const ObjectDesc& desc,
                                                   const std::vector<Light>& lights, AccelCache& cache, int level);
};
struct TetEntries {
  std::unique_ptr<ObjectRenderer> (*renderer)(std::shared_ptr<const TetMesh> mesh, const ObjectDesc& desc,
                                              const std::vector<Light>& lights,
                                              std::shared_ptr<const TetAccel> accel);
};

const GridEntries& gridEntries(Isa isa);
const TetEntries& tetEntries(Isa isa);

}  // namespace kernels
}  // namespace rs

// The entry tables, one per compiled ISA (C names: the AVX-512 object keeps only these
// global). RS_KERNEL_ISA_SUFFIX is avx2 or avx512 in the kernel sources' compilations.
#define RS_KERNEL_CAT2(a, b) a##b
#define RS_KERNEL_CAT(a, b) RS_KERNEL_CAT2(a, b)
#ifndef RS_KERNEL_ISA_SUFFIX
#define RS_KERNEL_ISA_SUFFIX avx2
#endif
#define RS_KERNEL_ENTRY(name) RS_KERNEL_CAT(name, RS_KERNEL_ISA_SUFFIX)

extern "C" {
extern const rs::kernels::GridEntries rs_grid_kernels_avx2;
extern const rs::kernels::TetEntries rs_tet_kernels_avx2;
#if RS_HAVE_AVX512_KERNELS
extern const rs::kernels::GridEntries rs_grid_kernels_avx512;
extern const rs::kernels::TetEntries rs_tet_kernels_avx512;
#endif
}
