#include "render/kernels/tet/tet_kernels.h"

#include "accel/accel_cache.h"
#include "accel/tet/tet_accel.h"
#include "util/error.h"

// Baseline code (compiled once): the object's box, its shared structure, and the factory
// that checks the object and hands it to the active ISA's renderer (kernel_isa.h).
namespace rs {

Box3d tetObjectBounds(const TetMesh& mesh, const ObjectDesc& desc) {
  Box3d b = mesh.bounds();
  if (desc.clipBox && !desc.tet.meshClip) b = b.intersect(*desc.clipBox);
  return b;
}

std::shared_ptr<const TetAccel> tetAccelFor(const std::shared_ptr<const TetMesh>& mesh, const std::string& fieldName,
                                            AccelCache& cache) {
  const MeshField& field = mesh->field(fieldName);
  const std::string name = std::string(TetAccel::kName) + " " + mesh->source + " field " + field.name;
  return cache.get<TetAccel>(std::shared_ptr<const void>(mesh), &field, 0, name,
                             [&] { return TetAccel::build(*mesh, field, mesh->bounds().lo); });
}

std::unique_ptr<ObjectRenderer> makeTetRenderer(std::shared_ptr<const TetMesh> mesh, const ObjectDesc& desc,
                                                const std::vector<Light>& lights, AccelCache& cache) {
  if (desc.accel != AccelKind::kAuto)
    throw errorf("accel '", accelName(desc.accel), "' is for grids; tet meshes use their skd-tree (accel auto)");
  if (desc.mip.levels != 0) throw Error("mip_levels is for grids; tet MIP is exact");
  if (desc.timeStep != 0) throw errorf("meshes have one time step; 'time' ", desc.timeStep, " does not exist");
  if (!desc.tet.colorField.empty()) mesh->field(desc.tet.colorField);
  return makeTetRenderer(mesh, desc, lights, tetAccelFor(mesh, desc.field, cache));
}

}  // namespace rs
