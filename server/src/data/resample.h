// Upsampling a grid field (for size-scaling benchmarks, as the thesis upsampled its CT
// head to 1024^3 and 2048^3).
#pragma once

#include <memory>
#include <string>

#include "data/volume.h"

namespace rs {

// A new volume with dims * factor points per axis over the same bounds, holding one field
// (the given step of `field`), trilinearly interpolated and kept in its scalar type
// (integers rounded). Planes of non-uniform axes are interpolated too.
std::shared_ptr<Volume> upsample(const Volume& volume, const std::string& field, int step, int factor,
                                 uint64_t maxBytes);

}  // namespace rs
