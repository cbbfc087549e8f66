// Sparse volumes from OpenVDB files (.vdb), through Debian's libopenvdb: every scalar grid
// (float, double, int32) with the first grid's transform becomes a field over the union of
// their active voxels' boxes, padded by one voxel of background so that surfaces close; values
// outside active voxels are the grids' backgrounds (level sets: the band width, with the
// surface at 0). The grid is placed by the grids' index-to-world transform. The only file that
// includes OpenVDB.
#pragma once

#include <string>

#include "data/data_set.h"

namespace rs {

// Throws rs::Error naming the file and the problem; the dense box is checked against the
// budget before it is allocated.
Volume loadVdb(const std::string& path, const LoadOptions& options);

std::string openvdbVersion();

}  // namespace rs
