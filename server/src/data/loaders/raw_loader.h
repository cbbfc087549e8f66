// Raw volumes described by a JSON sidecar; the data is memory-mapped, not copied.
//
// Sidecar keys (unknown keys are an error, to catch typos):
//   "file"        raw file, relative to the sidecar (default: sidecar name minus ".json")
//   "dims"        [nx, ny, nz] grid points, required
//   "type"        uint8 | uint16 | int16 | float32, required
//   "spacing"     [dx, dy, dz] (default 1), "origin" [x, y, z] (default 0), "unit" ("mm")
//   "planes"      {"x": [...], "y": [...], "z": [...]} non-uniform coordinates (overrides
//                 spacing/origin on the axes given)
//   "offset"      bytes to skip at the start (default 0)
//   "endian"      little (default) | big (big-endian data is copied and swapped)
//   "time_steps"  consecutive volumes in the file (default 1)
//   "field"       field name (default "value")
//   "world_from_grid"  4 rows of 4 numbers: the grid's rigid placement in the world (as
//                 `info` reports it; the last row 0 0 0 1), "space" ("RAS" or "")
//   "trees"       a folder of stored key trees (accel/tree_store.h), beside the sidecar or below:
//                 trees found there are mapped instead of built, trees built are stored there
//   "bricks"      an out-of-core volume (data/bricked_volume.h): {"folder", "brick", "levels",
//                 "type", "field"}; the data is read brick by brick, *bricked is set and the
//                 volume returned is its top level (bricked must then be non-null)
//   "fields"      instead of the single-field keys: a list of {"name", "type", "file",
//                 "offset", "endian", "time_steps"} sharing the grid keys
#pragma once

#include <string>

#include "data/data_set.h"

namespace rs {

// sidecarPath: the .json file. Throws rs::Error naming the file and the problem.
Volume loadRawVolume(const std::string& sidecarPath, const LoadOptions& options,
                     std::shared_ptr<const BrickedVolume>* bricked = nullptr);

}  // namespace rs
