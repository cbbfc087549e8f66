// The triangle-surface part of the reference renderer (reference_surface.cpp): exact ray /
// triangle intersection in double over a BVH of its own (median splits), independent of
// Embree's.
#pragma once

#include <memory>
#include <vector>

#include "data/tet_mesh.h"
#include "data/tri_mesh.h"
#include "data/volume.h"
#include "render/reference/reference_renderer.h"

namespace rs {

std::unique_ptr<ReferenceObject> makeReferenceSurface(std::shared_ptr<const TriMesh> mesh, const ObjectDesc& desc,
                                                      const std::vector<Light>& lights,
                                                      std::shared_ptr<const Volume> colorVolume = nullptr,
                                                      std::shared_ptr<const TetMesh> colorMesh = nullptr);

}  // namespace rs
