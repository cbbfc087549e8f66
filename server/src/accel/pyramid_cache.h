// The multi-resolution pyramid of a grid field step, built lazily and shared by all
// sessions through the AccelCache (the finest volume owns its levels: they go when it
// goes). Level 0 is the volume itself; level L is built from level L - 1
// (data/pyramid.h), once, by the first session that asks. Each level gets its own trees
// the usual way (its volume is a Volume like any other), so a level costs about 1/8 of the
// level below plus its trees: all levels together stay within 1/7 of the finest (its data
// and, as each level's trees are the same kinds, its trees).
#pragma once

#include <memory>
#include <string>

#include "accel/accel_cache.h"
#include "data/pyramid.h"

namespace rs {

inline constexpr int kMaxPyramidLevel = 4;

// The volume of `level` (0..kMaxPyramidLevel) of field `field`, step `step`; level 0
// returns `volume`. A level is only built while every axis still shrinks (at least 3
// points); asking past that returns the coarsest level that exists, so check
// pyramidLevels() first.
std::shared_ptr<const Volume> pyramidVolume(AccelCache& cache, const std::shared_ptr<const Volume>& volume,
                                            const std::string& field, int step, PyramidFilter filter, int level);

// How many levels above 0 the volume has: levels are added while every level keeps at
// least 8 points along its longest axis and all levels together hold at most 1/7 of the
// finest level's points (odd point counts round up, so a volume may get one level less
// than the 1/8 + 1/64 + ... series suggests).
int pyramidLevels(const Volume& volume);

}  // namespace rs
