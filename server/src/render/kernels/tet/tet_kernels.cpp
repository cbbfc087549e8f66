#include "render/kernels/tet/tet_kernels.h"

#include "render/kernels/kernel_isa.h"
#include "render/kernels/tet/tet_first_hit.h"
#include "render/kernels/tet/tet_march.h"
#include "render/kernels/tet/tet_renderer.h"
#include "render/kernels/tet/tet_shading.h"
#include "util/error.h"

namespace rs {
namespace {
using tet::TetRenderer;

// The factory of this ISA's compilation (kernel_isa.h); makeTetRenderer dispatches to it.
std::unique_ptr<ObjectRenderer> tetRenderer(std::shared_ptr<const TetMesh> mesh, const ObjectDesc& desc,
                                            const std::vector<Light>& lights, std::shared_ptr<const TetAccel> accel) {
  requireModeFor(desc.mode, DataKind::kTetMesh);
  if (!desc.tet.colorField.empty()) mesh->field(desc.tet.colorField);  // names the fields if missing
  switch (desc.packet) {
    case 1: return std::make_unique<TetRenderer<1>>(mesh, desc, lights, std::move(accel));
    case 4: return std::make_unique<TetRenderer<4>>(mesh, desc, lights, std::move(accel));
    case 8: return std::make_unique<TetRenderer<8>>(mesh, desc, lights, std::move(accel));
  }
  throw errorf("packet ", desc.packet, " is not one of 1, 4 (2x2), 8 (4x2)");
}

}  // namespace

}  // namespace rs

extern "C" const rs::kernels::TetEntries RS_KERNEL_ENTRY(rs_tet_kernels_) = {&rs::tetRenderer};
