// Writes a volume as a raw file and the JSON sidecar that loadRawVolume reads back
// (data/loaders/raw_loader.h): every field's steps one after another in their stored types,
// little-endian, with the grid's planes (or spacing and origin), unit, world placement and
// space. The export of `raystream convert IN OUT.json`.
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "data/volume.h"

namespace rs {

// sidecar: "DIR/NAME.json"; the data goes to "DIR/NAME.raw"; with `trees`, the sidecar names
// the folder "NAME.trees" for stored trees (accel/tree_store.h). Throws rs::Error naming the
// file. Returns the bytes written.
// The sidecar's grid keys of a volume: dims, spacing and origin (or planes), unit,
// world_from_grid, space.
nlohmann::json gridSidecarKeys(const Volume& volume);

uint64_t writeRawVolume(const Volume& volume, const std::string& sidecar, bool trees = false);

}  // namespace rs
