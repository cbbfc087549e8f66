// The tet mesh part of the reference renderer (reference_tets.cpp).
#pragma once

#include <memory>
#include <vector>

#include "data/tet_mesh.h"
#include "render/reference/reference_renderer.h"

namespace rs {

std::unique_ptr<ReferenceObject> makeReferenceTets(std::shared_ptr<const TetMesh> mesh, const ObjectDesc& desc,
                                                   const std::vector<Light>& lights);

}  // namespace rs
