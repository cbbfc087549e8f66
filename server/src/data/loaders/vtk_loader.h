// Files read through VTK: .vti, .vtr, .vtu, .vtp, legacy .vtk (structured points, rectilinear
// grid, unstructured grid, polydata), NIfTI (.nii, .nii.gz) and triangle surfaces (.stl,
// .obj; .ply is read without VTK). The only files that include VTK.
#pragma once

#include <string>

#include "data/data_set.h"

namespace rs {

// Throws rs::Error naming the file and the problem; never lets VTK print or crash on
// corrupt, truncated or oversized input (sizes are checked before data is allocated).
DataSet loadVtkFile(const std::string& path, const LoadOptions& options);

// NIfTI-1/2. Uses the voxel spacing (pixdim) and its unit. Orientation: the grid keeps
// the voxel index axes (i, j, k) with voxel (0, 0, 0) at the origin; the qform/sform
// rotation and offset are NOT applied but reported in notes (VTK reverses the slice
// order when qfac = -1 so that i, j, k stay right-handed). 4D files become time steps.
// scl_slope/scl_inter are not applied (values stay in their native type); reported.
Volume loadNifti(const std::string& path, const LoadOptions& options);

// Triangle surfaces: .stl (binary or ASCII), .obj, .vtp through VTK, .ply by a reader of its
// own (surface_loader.cpp). Polygons become triangle fans, strips triangles; vertices and
// lines are ignored (noted).
DataSet loadSurfaceFile(const std::string& path, const LoadOptions& options);

struct PointStep;
// A .vtp file's points and point arrays (1 or 3 components; an integer "id" array becomes the
// particles' ids), its cells ignored: one step of a point set (data/point_set.h).
PointStep readVtkPointStep(const std::string& path, const LoadOptions& options);

std::string vtkVersion();

}  // namespace rs
