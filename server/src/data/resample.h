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

// The grid upsample() gives (dims, planes, unit, placement; no fields).
std::shared_ptr<Volume> upsampledGrid(const Volume& volume, int factor);
// Planes z0..z1 (inclusive) of what upsample() gives, into out (x fastest): big volumes
// written slab by slab without holding them.
void upsampleSlab(const Volume& volume, const std::string& field, int step, int factor, int64_t z0, int64_t z1,
                  void* out);

}  // namespace rs
