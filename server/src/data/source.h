// Opens a data source by name: a generator spec ("gen:...") or a file, by extension.
#pragma once

#include <string>

#include "data/data_set.h"

namespace rs {

// Supported: gen:..., .nii, .nii.gz, .vti, .vtr, .vtu, .vtk, .vtp, .stl, .obj, .ply, and raw volumes given as
// their JSON sidecar (x.json) or as the raw file with a sidecar next to it (x.raw + x.raw.json).
// Throws rs::Error naming the source and the problem.
DataSet openData(const std::string& spec, const LoadOptions& options = {});

// The extensions and forms openData accepts, for help texts and error messages.
extern const char* const kSupportedSources;

// The readers' libraries: "ITK 5.2.1, OpenVDB 10.0, HDF5 1.10.8, blosc ..., zstd ..., zlib ...".
std::string readerLibraryVersions();

}  // namespace rs
