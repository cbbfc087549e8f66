// Zarr v2 arrays and OME-Zarr image groups (chunked, compressed, multi-scale), read into a
// Volume. The metadata is JSON (.zarray, .zattrs, .zgroup); chunks are decoded with Debian's
// libblosc (any of its codecs and shuffles), libzstd and zlib (zlib and gzip streams).
//
// What becomes what:
//   - The three spatial axes (OME-Zarr axes of type "space", else the last three) are the
//     grid's z, y, x (x fastest); a "time" axis becomes time steps and a "channel" axis
//     fields (named by omero.channels[].label, else "c0", "c1", ...). Without axes: rank 3 is
//     (z, y, x), rank 4 (t, z, y, x), rank 5 (t, c, z, y, x).
//   - The spacing and origin come from the level's coordinateTransformations (scale,
//     translation; the multiscale's own transformations applied after), the unit from the
//     axes. No rotation exists in OME-Zarr, so the grid is its world frame.
//   - Missing chunks hold the fill value. Chunks in C or F order, separators "." or "/".
// An OME-Zarr group opens its first (finest) level; a level's own folder (image.zarr/2)
// opens that level, with the group's metadata.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "data/data_set.h"
#include "data/loaders/elements.h"

namespace rs {

struct ZarrArrayMeta {
  enum class Codec { kNone, kBlosc, kZstd, kZlib, kGzip };
  std::vector<uint64_t> shape, chunks;
  NumpyType dtype{ElementType::kUint8, false};
  Codec codec = Codec::kNone;
  bool fortranOrder = false;
  char separator = '.';
  double fill = 0.0;
  uint64_t chunkElements() const;
  uint64_t chunkBytes() const { return chunkElements() * elementSize(dtype.type); }
};

// Parses a .zarray document; `where` names it in errors. Throws rs::Error.
ZarrArrayMeta parseZarrArray(const std::string& text, const std::string& where);
// Decodes one stored chunk into exactly meta.chunkBytes() bytes. Throws rs::Error.
void decodeZarrChunk(const ZarrArrayMeta& meta, const uint8_t* data, size_t size, uint8_t* out,
                     const std::string& where);

// True when path is a folder holding .zarray, .zgroup or .zattrs.
bool isZarrFolder(const std::string& path);
Volume loadZarr(const std::string& path, const LoadOptions& options);

// "blosc 1.21.3, zstd 1.5.4, zlib 1.2.13"
std::string zarrCodecVersions();

}  // namespace rs
