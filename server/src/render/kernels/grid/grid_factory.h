// Grid kernels: factory by mode x acceleration x scalar type.
//
// accel "auto" models only what the mode needs (thesis 3.13-3.17):
//   iso, semi-iso-below   -> minmax-opt (memory = the field's)
//   semi-iso-above, mip   -> max-opt (half the field's)
//   objects with labels   -> bitmask
// Explicit choices are checked: max-opt keeps only maxima (semi-iso-above, mip); bit needs
// a boolean field; bitmask needs labels; none is the DDA baseline for every mode.
//
// Defined behaviour on degenerate input (tested by tests/render/hard_cases_grid_test.cpp):
//   - a cell with a NaN or +-Inf corner (float fields) is empty in every mode and kernel:
//     no surface, no MIP candidate, no volume or x-ray sample (GridView::corners, the trees'
//     cell keys, the SIMD sampler); non-finite values are left out of the field's range;
//   - a clip box without interior draws nothing, nor does a ray that only touches the box;
//   - direction components below FLT_MIN are 0 (render/ray_packet.h);
//   - a gradient that cancels to nothing (plateaus, checkerboards) faces the viewer.
// The reference renderer (render/reference/) follows the same rules.
#pragma once

#include <memory>
#include <vector>

#include "data/volume.h"
#include "render/object_renderer.h"
#include "render/kernels/grid/grid_object.h"
#include "render/scene.h"

namespace rs {

class AccelCache;

// Throws rs::Error when the mode/accel combination is not available or the field/step
// is missing. Trees come from (and are built into) cache. labelVolume: the object's
// label_data (loaded, on the same grid; see checkLabelData), or null.
std::unique_ptr<ObjectRenderer> makeGridRenderer(std::shared_ptr<const Volume> volume,
                                                 const ObjectDesc& desc,
                                                 const std::vector<Light>& lights, AccelCache& cache,
                                                 std::shared_ptr<const Volume> labelVolume = nullptr);

// The renderer of pyramid level `level` (accel/pyramid_cache.h; 0: makeGridRenderer) of the
// object, for coarse frames: the level of its field step (average levels, built into and
// shared through cache), drawn with the finest level's window and default transfer
// function (a level's own range and histogram differ) and its sample step in world units
// times 2^level. Objects with labels or label_data have no levels (throws rs::Error).
std::unique_ptr<ObjectRenderer> makeGridLevelRenderer(std::shared_ptr<const Volume> volume, const ObjectDesc& desc,
                                                      const std::vector<Light>& lights, AccelCache& cache,
                                                      int level);

}  // namespace rs
