// What a grid object is, apart from how it is drawn: the tree "auto" resolves to, its box,
// its value window, its default transfer function and the check of its label_data.
// Baseline code (compiled once; grid_factory.cpp, the kernels' factory, is compiled per ISA).
#pragma once

#include <utility>
#include <vector>

#include "data/volume.h"
#include "render/scene.h"
#include "render/shading/transfer_function.h"

namespace rs {

// label_data must lie on the object's grid (same dims and planes) and hold an integer
// field; throws rs::Error saying what differs. Returns the label field (its step: the
// object's time step if it has that many, else step 0).
const FieldData& checkLabelData(const Volume& volume, const Volume& labels, const ObjectDesc& desc);

// The accel "auto" resolves to for this object: the bitmask tree for label fields, else
// the mode's tree (RenderModeInfo::gridTree).
AccelKind resolveGridAccel(const ObjectDesc& desc);

// Rough bytes the object's trees will take (thesis 3.11-3.13), for a memory budget checked
// before they are built.
uint64_t gridTreeBytesEstimate(const Volume& volume, const ObjectDesc& desc);

// The world box a grid object can draw: the grid's bounds cut by the clip box.
Box3d gridObjectBounds(const Volume& volume, const ObjectDesc& desc);

// [lo, hi] of the MIP / colour window: the object's window, else the field's range.
void valueWindow(const ValueRange& range, const ObjectDesc& desc, double& lo, double& hi);

// Grids in volume mode without transfer-function points: a default derived from the
// field's histogram. Opacity 0 up to the Otsu threshold of a 256-bin histogram over the
// window (what separates background from content), then rising linearly to 0.5 at the
// window's top, coloured by the object's colour map (unit_distance as given, default a
// 32nd of the box diagonal). One pass over the field; the fast path caches it per field.
TransferFunction defaultGridTransferFunction(const FieldData& field, const ObjectDesc& desc);
// The same from a histogram (value, how many points hold it): out-of-core volumes, whose
// level 0 is not in memory (data/bricked_volume.h).
TransferFunction defaultGridTransferFunction(const ValueRange& range,
                                             const std::vector<std::pair<double, uint64_t>>& histogram,
                                             const ObjectDesc& desc);
// Otsu's threshold (the value maximizing the between-class variance) of field over
// [lo, hi], 256 bins; non-finite values are ignored.
double otsuThreshold(const FieldData& field, double lo, double hi);

}  // namespace rs
