// TIFF stacks through OpenImageIO (the card's image library, over Debian's libtiff): a
// multi-page .tif / .tiff (one page per z), or a folder of .tif slices (one file per z, in
// natural name order: s2 before s10). Every page must have the first one's size, channels and
// type; channels become fields ("intensity", or "intensity[c]"). Compressions, tiles, strips
// and byte orders are libtiff's. No frame: spacing 1 (microscopy stacks name none that TIFF
// standardizes), the grid is its world.
//
// (ITK's TIFF reader was used first: fuzz_itk found a heap overflow in its tag reading, so TIFF
// goes through OpenImageIO.)
#pragma once

#include <string>
#include <vector>

#include "data/data_set.h"

namespace rs {

// files: one multi-page file, or the slices in order. Throws rs::Error naming `where`.
Volume loadTiffStack(const std::vector<std::string>& files, const std::string& where, const LoadOptions& options);

}  // namespace rs
