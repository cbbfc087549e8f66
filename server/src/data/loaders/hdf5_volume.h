// Grid volumes from HDF5 (.h5, .hdf5): every dataset of integers or floats shaped (z, y, x)
// or (t, z, y, x) with the shape of the first one found (depth first, name order) is a field
// named by its path ("/entry/data"; `field` / `--field` choose one); datasets of other
// shapes are listed in the notes. Values are read through HDF5's own type conversion (byte
// orders, chunked and gzip / szip / shuffle-filtered layouts). Contiguous, unfiltered datasets
// in a stored type are memory-mapped instead of read. Spacing: an element_size_um attribute
// (z, y, x micrometres, as ilastik and Fiji write it) on the first field, else 1.
#pragma once

#include <string>

#include "data/data_set.h"

namespace rs {

// image: the file's bytes instead of the file (fuzzing). Throws rs::Error.
Volume loadHdf5Volume(const std::string& path, const LoadOptions& options, const std::string* image = nullptr);
// True when the file holds a point set (an H5MD /particles group or a positions dataset,
// data/point_set.h) rather than a volume.
bool hdf5IsPointFile(const std::string& path);

std::string hdf5Version();

}  // namespace rs
