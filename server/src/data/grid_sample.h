// A grid field's value at a world point, in double: trilinear in the cell that holds the point
// (the kernels' reconstruction, evaluated exactly), or the nearest grid point's (labels are not
// interpolated). For picks, slices and their reference. Thread-safe, allocation-free.
#pragma once

#include "data/volume.h"

namespace rs {

// NaN outside the grid or where a used corner is not finite. Points on a plane between two
// cells take either cell's value (the same there).
double sampleTrilinear(const Volume& grid, const FieldData& field, const Vec3d& p);
// The value at the grid point nearest p (p outside: the nearest point of the border); ties
// go to the lower point.
double sampleNearest(const Volume& grid, const FieldData& field, const Vec3d& p);

}  // namespace rs
