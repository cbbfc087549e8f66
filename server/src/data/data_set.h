// What a data source yields: a grid volume, a tetrahedral mesh or a triangle surface, shared
// read-only.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "data/tet_mesh.h"
#include "data/tri_mesh.h"
#include "data/volume.h"

namespace rs {

class BrickedVolume;  // data/bricked_volume.h

struct DataSet {
  std::shared_ptr<const Volume> volume;  // exactly one of the three is set
  std::shared_ptr<const TetMesh> mesh;
  std::shared_ptr<const TriMesh> surface;
  // Out-of-core grids: the bricks (read into a cache under a budget); `volume` is then
  // their top level, for what needs a whole grid (slices, picks, histograms).
  std::shared_ptr<const BrickedVolume> bricked;

  bool isVolume() const { return volume != nullptr; }
  bool isMesh() const { return mesh != nullptr; }
  bool isSurface() const { return surface != nullptr; }
  const std::string& source() const {
    return volume ? volume->source : mesh ? mesh->source : surface->source;
  }
  MemoryReport memory() const {
    return volume ? volume->memory() : mesh ? mesh->memory() : surface->memory();
  }
};

struct LoadOptions {
  // Largest number of bytes one data set may occupy in memory (owned + mapped). Files
  // or generators that would exceed it are refused before anything is allocated.
  uint64_t maxBytes = 0;  // 0: three quarters of physical memory
  uint64_t budget() const;
  // Bytes of bricks an out-of-core volume keeps resident (data/bricked_volume.h); 0: half
  // the budget.
  uint64_t brickCacheBytes = 0;
};

}  // namespace rs
