// Drawing an out-of-core volume (data/bricked_volume.h) from the bricks that are resident.
//
// Per frame (prepareFrame, before the tiles) the renderer picks a cut through the bricks'
// octree: from the top level down, a brick is replaced by the bricks of the next finer
// level inside it while its cells look larger than `pixelError` frame pixels from the
// camera (at the brick's nearest depth; 0: down to level 0 everywhere), and bricks outside
// the view, or that cannot hold the surface (iso and semi iso: from the level-0 ranges
// under them), are left out. A brick of the cut that is not resident is asked for (coarse
// levels first, near before far) and its region is drawn from the finest resident level
// above it, cut to that region: the frame never waits for I/O, and says how many bricks it
// lacked (lastFrame()), so a session renders again when they arrive.
//
// Each brick of the cut is drawn by the grid kernels of its own volume (its points with one
// ghost layer, its stored trees) clipped to its region; per pixel the bricks' fragments are
// merged as one volume's would be: the nearest opaque hit (bricks sorted near to far, each
// stopping at the hits in front of it, occluded bricks skipped per tile), the largest MIP
// value, or volume rendering and x-ray composited front to back ("over", by fragment depth:
// the regions are disjoint boxes, so depth order is visibility order). The differences to
// one grid are the sample positions of volume modes (restarted at each brick face) and
// float rounding; the tests bound them.
#pragma once

#include <memory>
#include <vector>

#include "data/bricked_volume.h"
#include "render/frame.h"
#include "render/object_renderer.h"
#include "render/scene.h"

namespace rs {

struct BrickFrameStats {
  int instances = 0;       // regions drawn
  int missing = 0;         // bricks the cut wanted that were not resident (drawn coarser)
  int finestLevel = -1, coarsestLevel = -1;  // over the regions drawn
  uint64_t generation = 0;  // of the cache when the cut was made
};

class BrickedRenderer : public ObjectRenderer {
 public:
  virtual BrickFrameStats lastFrame() const = 0;
  virtual const BrickedVolume& bricks() const = 0;
};

// Modes: iso, semi-iso-below, semi-iso-above, mip, volume, x-ray (without labels). Throws
// rs::Error for others.
std::unique_ptr<BrickedRenderer> makeBrickedRenderer(std::shared_ptr<const BrickedVolume> bricks, const ObjectDesc& desc,
                                                     const std::vector<Light>& lights, double pixelError);

// A frame with every brick it wants (scripts, regression images, benchmarks): renders, and
// while a bricked object lacked bricks, waits for the loader and renders again, up to
// timeoutS seconds, or until no read is on its way (bricks that do not fit in the cache are
// never read: missingBricks() then says how many regions stayed coarser). `rounds` (if
// given) counts the frames rendered.
struct RenderOptions;
Frame renderFrameWithBricks(const std::vector<const ObjectRenderer*>& objects, const Camera& camera,
                            const RenderOptions& options, double timeoutS = 600.0, int* rounds = nullptr);
// Bricks still missing in the objects' last frames (0 without bricked objects).
int missingBricks(const std::vector<const ObjectRenderer*>& objects);

}  // namespace rs
