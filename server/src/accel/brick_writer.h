// Writes the out-of-core layout of data/bricked_volume.h: `raystream convert IN OUT.json
// --bricked`. Level 0 streams through in slabs of one brick row (plus the ghost points),
// so a volume larger than RAM converts in a slab's memory plus level 1 (1/8 of it): each
// slab's bricks get their trees and are compressed in parallel (the trees are built while
// the data is read: no pass after it), and the slab is filtered into level 1 (the
// pyramid's [1/4 1/2 1/4] average, data/pyramid.h) on the way. Coarser levels come from
// level 1 in memory the same way.
#pragma once

#include <cstdint>
#include <functional>
#include <string>

#include "data/bricked_volume.h"

namespace rs {

struct BrickWriteOptions {
  int brick = 256;    // cells per brick and axis (even)
  int zstdLevel = 1;  // fast: decompression, not the ratio, is what reading needs
};

struct BrickWriteReport {
  int levels = 0;
  int64_t bricks = 0;
  uint64_t points = 0;      // level 0
  uint64_t diskBytes = 0;   // all level files
  uint64_t rawBytes = 0;    // points and trees before compression
  double seconds = 0.0, sourceSeconds = 0.0, brickSeconds = 0.0, downsampleSeconds = 0.0;
};

// Fills level-0 points z0..z1 (inclusive, every x and y, x fastest) into dst.
using SlabSource = std::function<void(int64_t z0, int64_t z1, void* dst)>;

// Writes sidecar (NAME.json) and its folder NAME.bricks/ for a grid of `grid`'s planes and
// placement (its fields are not used) holding one field of `type`. Throws rs::Error.
BrickWriteReport writeBrickedVolume(const Volume& grid, ScalarType type, const std::string& field,
                                    const SlabSource& source, const std::string& sidecar,
                                    const BrickWriteOptions& options = {});

}  // namespace rs
