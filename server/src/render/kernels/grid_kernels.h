// Grid kernels: factory by mode x acceleration x scalar type.
#pragma once

#include <memory>
#include <vector>

#include "data/volume.h"
#include "render/object_renderer.h"
#include "render/scene.h"

namespace rs {

// Throws rs::Error when the mode is not available for grids or the field/step is missing.
std::unique_ptr<ObjectRenderer> makeGridRenderer(std::shared_ptr<const Volume> volume,
                                                 const ObjectDesc& desc,
                                                 const std::vector<Light>& lights);

// The world box a grid object can draw: the grid's bounds cut by the clip box.
Box3d gridObjectBounds(const Volume& volume, const ObjectDesc& desc);

// [lo, hi] of the MIP / colour window: the object's window, else the field's range.
void valueWindow(const ValueRange& range, const ObjectDesc& desc, double& lo, double& hi);

}  // namespace rs
