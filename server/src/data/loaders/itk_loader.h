// Images read through ITK (Debian's libinsighttoolkit5-dev) and its GDCM: NRRD (.nrrd, .nhdr
// with detached data), MetaImage (.mha, .mhd + raw) and DICOM series (a folder of one series'
// files, sorted by position by GDCM; the rescale slope / intercept applied by ITK). The only
// files that include ITK. Folders of .tif slices are found here and read by tiff_loader.h.
//
// Placement: ITK gives origin, spacing and direction in LPS (DICOM's patient frame); NRRD,
// MetaImage and DICOM grids are placed in RAS millimetres (x and y of LPS negated) like the
// NIfTI files, so the same head from a DICOM series and its NIfTI conversion line up. TIFF
// stacks have no frame: spacing only, the grid is its world. 4D images (NRRD, MetaImage)
// become time steps, vector pixels one field per component.
#pragma once

#include <string>

#include "data/data_set.h"

namespace rs {

// .nrrd, .nhdr, .mha, .mhd, .dcm. Throws rs::Error naming the file and the problem.
Volume loadItkImage(const std::string& path, const LoadOptions& options);
// A folder: DICOM files (the first series when it holds several) or .tif slices.
Volume loadImageFolder(const std::string& dir, const LoadOptions& options);
// True when dir holds DICOM files (the "DICM" preamble) or .tif / .tiff files.
bool isImageFolder(const std::string& dir);

std::string itkVersion();

}  // namespace rs
