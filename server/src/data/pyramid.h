// One level of a volume's multi-resolution pyramid: half the points per axis, the same
// bounds. Levels are built from the level below (data/pyramid.cpp) and shared through the
// AccelCache (accel/pyramid_cache.h), so every session uses the same copies.
//
// Points: coarse point j of an axis with n fine points sits on fine point 2j, the last one
// on fine point n - 1, so m = ceil(n / 2) points keep both end planes (an even n gives a
// last cell of three fine cells: the grid stays rectilinear and covers the same box).
// Values:
//  - kAverage: the separable [1/4 1/2 1/4] filter around the fine point (weights
//    renormalized at the borders): a low-pass for iso surfaces and volume rendering;
//  - kMax: the largest fine value within one fine point of it on every axis: every fine
//    value is covered by some coarse point, so the MIP of the coarse level is never darker
//    than the maxima it stands for (bright features do not vanish).
// Integer types are rounded; NaN counts as missing (kAverage ignores it, kMax skips it).
#pragma once

#include <memory>
#include <string>

#include "data/volume.h"

namespace rs {

enum class PyramidFilter { kAverage, kMax };
const char* pyramidFilterName(PyramidFilter f);

// Points per axis of the next coarser level of an axis with n points (n >= 2).
inline int64_t coarserPoints(int64_t n) { return n <= 2 ? n : (n + 1) / 2; }
// The fine point under coarse point j of m on an axis of n fine points.
inline int64_t pyramidFineIndex(int64_t j, int64_t m, int64_t n) { return j + 1 == m ? n - 1 : 2 * j; }

// The grid of the next coarser level (dims, planes, unit, placement; no fields).
std::shared_ptr<Volume> coarserGrid(const Volume& volume, PyramidFilter filter);

// The next coarser level of one field step of `volume`: a volume with that field only
// (same name, same scalar type, one time step). Throws rs::Error for a bad field / step.
std::shared_ptr<Volume> downsampleVolume(const Volume& volume, const std::string& field, int step,
                                         PyramidFilter filter);

}  // namespace rs
