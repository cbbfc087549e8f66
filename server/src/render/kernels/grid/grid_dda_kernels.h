// The unaccelerated grid kernels (accel "none").
#pragma once

#include <memory>
#include <vector>

#include "data/volume.h"
#include "render/object_renderer.h"
#include "render/scene.h"

namespace rs {

// iso, semi-iso-above, semi-iso-below, mip.
std::unique_ptr<ObjectRenderer> makeGridDdaRenderer(std::shared_ptr<const Volume> volume, const FieldData& field,
                                                    const ObjectDesc& desc, const std::vector<Light>& lights);

}  // namespace rs
