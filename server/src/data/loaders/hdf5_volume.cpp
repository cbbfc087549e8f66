// Grid volumes from HDF5 files (simulation output, microscopy: ilastik / Fiji / BigDataViewer
// style datasets), through the HDF5 C library. See hdf5_volume.h.
#include "data/loaders/hdf5_volume.h"

#include <algorithm>
#include <atomic>
#include <cstring>

#include <tbb/parallel_for.h>
#include <zlib.h>
#include <cmath>
#include <set>

#include "data/loaders/elements.h"
#include "data/loaders/hdf5_util.h"
#include "data/mapped_file.h"
#include "util/error.h"
#include "util/format.h"

namespace rs {

namespace {

using hdf5::Handle;
using hdf5::Reader;

struct Candidate {
  std::string path;
  std::vector<hsize_t> dims;
  ElementType type;
};

// The element type of an HDF5 integer or float type; nullopt for others.
std::optional<ElementType> elementOf(hid_t type) {
  const H5T_class_t cls = H5Tget_class(type);
  const size_t size = H5Tget_size(type);
  if (cls == H5T_INTEGER) {
    const bool sign = H5Tget_sign(type) == H5T_SGN_2;
    switch (size) {
      case 1: return sign ? ElementType::kInt8 : ElementType::kUint8;
      case 2: return sign ? ElementType::kInt16 : ElementType::kUint16;
      case 4: return sign ? ElementType::kInt32 : ElementType::kUint32;
      case 8: return sign ? ElementType::kInt64 : ElementType::kUint64;
      default: return std::nullopt;
    }
  }
  if (cls == H5T_FLOAT) {
    if (size == 4) return ElementType::kFloat32;
    if (size == 8) return ElementType::kFloat64;
  }
  return std::nullopt;
}

hid_t nativeType(ScalarType t) {
  switch (t) {
    case ScalarType::kUint8: return H5T_NATIVE_UINT8;
    case ScalarType::kUint16: return H5T_NATIVE_UINT16;
    case ScalarType::kInt16: return H5T_NATIVE_INT16;
    case ScalarType::kFloat32: return H5T_NATIVE_FLOAT;
  }
  return H5T_NATIVE_FLOAT;
}

// Every numeric dataset of rank 3 or 4 (depth first, name order; each object once, at most
// kMaxVisits links looked at).
void collect(const Reader& r, hid_t file, const std::string& group, int depth, std::set<haddr_t>& visited, size_t& budget,
             std::vector<Candidate>& out, std::vector<std::string>& skipped) {
  if (depth > 16) return;
  H5O_info_t gi;
  if (H5Oget_info_by_name2(file, group.c_str(), &gi, H5O_INFO_BASIC, H5P_DEFAULT) < 0) return (void)H5Eclear2(H5E_DEFAULT);
  if (!visited.insert(gi.addr).second) return;
  for (const std::string& c : r.children(file, group)) {
    if (budget == 0) return;
    --budget;
    const std::string path = (group == "/" ? "" : group) + "/" + c;
    if (r.isGroup(file, path)) {
      collect(r, file, path, depth + 1, visited, budget, out, skipped);
      continue;
    }
    if (!r.isDataset(file, path)) continue;
    Handle ds(H5Dopen2(file, path.c_str(), H5P_DEFAULT), H5Dclose);
    if (!ds.ok()) {
      H5Eclear2(H5E_DEFAULT);
      continue;
    }
    Handle type(H5Dget_type(ds.get()), H5Tclose);
    Handle space(H5Dget_space(ds.get()), H5Sclose);
    if (!type.ok() || !space.ok()) {
      H5Eclear2(H5E_DEFAULT);
      continue;
    }
    const int rank = H5Sget_simple_extent_ndims(space.get());
    const auto e = elementOf(type.get());
    if (rank < 3 || rank > 4 || !e) {
      if (rank >= 1) skipped.push_back(path + (e ? " (rank " + std::to_string(rank) + ")" : " (not integers or floats)"));
      continue;
    }
    Candidate cand{path, std::vector<hsize_t>(size_t(rank)), *e};
    H5Sget_simple_extent_dims(space.get(), cand.dims.data(), nullptr);
    out.push_back(std::move(cand));
  }
}

// element_size_um (z, y, x: ilastik, Fiji, BigDataViewer write it) or nothing.
std::optional<Vec3d> elementSize(hid_t ds) {
  if (H5Aexists(ds, "element_size_um") <= 0) return (H5Eclear2(H5E_DEFAULT), std::nullopt);
  Handle a(H5Aopen(ds, "element_size_um", H5P_DEFAULT), H5Aclose);
  if (!a.ok()) return (H5Eclear2(H5E_DEFAULT), std::nullopt);
  Handle space(H5Aget_space(a.get()), H5Sclose);
  if (!space.ok() || H5Sget_simple_extent_npoints(space.get()) != 3) return (H5Eclear2(H5E_DEFAULT), std::nullopt);
  double v[3];
  if (H5Aread(a.get(), H5T_NATIVE_DOUBLE, v) < 0) return (H5Eclear2(H5E_DEFAULT), std::nullopt);
  for (double x : v)
    if (!(x > 0) || !std::isfinite(x)) return std::nullopt;
  return Vec3d(v[2], v[1], v[0]);
}

// The dataset's bytes inside the file when it can be mapped as it is: contiguous, unfiltered,
// stored in the field's own type and byte order, aligned.
std::optional<haddr_t> mappableOffset(hid_t ds, hid_t fileType, ScalarType stored, uint64_t bytes) {
  Handle dcpl(H5Dget_create_plist(ds), H5Pclose);
  if (!dcpl.ok() || H5Pget_layout(dcpl.get()) != H5D_CONTIGUOUS || H5Pget_nfilters(dcpl.get()) != 0) return (H5Eclear2(H5E_DEFAULT), std::nullopt);
  if (H5Tequal(fileType, nativeType(stored)) <= 0) return (H5Eclear2(H5E_DEFAULT), std::nullopt);
  const haddr_t offset = H5Dget_offset(ds);
  if (offset == HADDR_UNDEF || H5Dget_storage_size(ds) != bytes) return (H5Eclear2(H5E_DEFAULT), std::nullopt);
  if (offset % scalarSize(stored) != 0) return std::nullopt;
  return offset;
}

// Chunked datasets compressed with deflate, shuffled or not (what h5py and most writers make),
// are decoded here in parallel instead of by the serial library under its lock: HDF5 gives each
// chunk's place in the file, the mapped file its bytes, zlib inflates them, the shuffle is undone
// and the chunk is converted into the steps. Returns false (nothing written) for any other
// layout or pipeline, which H5Dread then reads.
bool readDeflatedChunks(hid_t ds, hid_t fileType, const Candidate& c, ScalarType stored, std::vector<FieldData>& steps,
                        const MappedFile& file, const std::string& where) {
  Handle dcpl(H5Dget_create_plist(ds), H5Pclose);
  if (!dcpl.ok() || H5Pget_layout(dcpl.get()) != H5D_CHUNKED) return (H5Eclear2(H5E_DEFAULT), false);
  const int rank = int(c.dims.size());
  hsize_t chunk[4] = {1, 1, 1, 1};
  if (H5Pget_chunk(dcpl.get(), rank, chunk) != rank) return (H5Eclear2(H5E_DEFAULT), false);
  const int nf = H5Pget_nfilters(dcpl.get());
  bool shuffle = false, deflate = false;
  for (int i = 0; i < nf; ++i) {
    unsigned flags = 0, cd[8];
    size_t ncd = 8;
    char name[64];
    unsigned config = 0;
    const H5Z_filter_t id = H5Pget_filter2(dcpl.get(), unsigned(i), &flags, &ncd, cd, sizeof name, name, &config);
    if (id == H5Z_FILTER_SHUFFLE && i == 0) shuffle = true;
    else if (id == H5Z_FILTER_DEFLATE && i == nf - 1) deflate = true;
    else return false;
  }
  if (!deflate) return false;
  const H5T_order_t order = H5Tget_order(fileType);
  if (order != H5T_ORDER_LE && order != H5T_ORDER_BE) return false;
  const bool swap = (order == H5T_ORDER_BE) == kLittleEndianHost;
  hsize_t count = 0;
  Handle space(H5Dget_space(ds), H5Sclose);
  if (!space.ok() || H5Dget_num_chunks(ds, space.get(), &count) < 0) return (H5Eclear2(H5E_DEFAULT), false);
  struct Chunk {
    hsize_t offset[4];
    haddr_t addr;
    hsize_t size;
  };
  std::vector<Chunk> chunks(static_cast<size_t>(count));
  for (hsize_t i = 0; i < count; ++i) {
    Chunk& k = chunks[size_t(i)];
    unsigned mask = 0;
    if (H5Dget_chunk_info(ds, space.get(), i, k.offset, &mask, &k.addr, &k.size) < 0 || mask != 0 || k.addr == HADDR_UNDEF ||
        k.addr > file.size() || k.size > file.size() - k.addr)
      return (H5Eclear2(H5E_DEFAULT), false);
  }
  const size_t esize = elementSize(c.type), ssize = scalarSize(stored);
  uint64_t chunkElems = 1;
  for (int d = 0; d < rank; ++d) chunkElems *= chunk[d];
  if (chunkElems * esize > (1ull << 31)) return false;
  // Fill value of the chunks never written.
  double fill = 0;
  if (H5Pget_fill_value(dcpl.get(), H5T_NATIVE_DOUBLE, &fill) < 0) H5Eclear2(H5E_DEFAULT);
  if (fill != 0 && std::isfinite(fill))
    for (FieldData& f : steps) fillElements(f, fill);
  const uint64_t nx = c.dims[size_t(rank - 1)], ny = c.dims[size_t(rank - 2)], nz = c.dims[size_t(rank - 3)];
  const hsize_t cx = chunk[rank - 1], cy = chunk[rank - 2], cz = chunk[rank - 3], ct = rank == 4 ? chunk[0] : 1;
  const uint64_t chunkBytes = chunkElems * esize;
  std::atomic<bool> bad{false};
  tbb::parallel_for(tbb::blocked_range<size_t>(0, chunks.size(), 1), [&](const tbb::blocked_range<size_t>& r) {
    std::vector<uint8_t> raw(static_cast<size_t>(chunkBytes)), plain(shuffle ? static_cast<size_t>(chunkBytes) : 0);
    for (size_t i = r.begin(); i != r.end() && !bad; ++i) {
      const Chunk& k = chunks[i];
      uLongf got = uLongf(chunkBytes);
      if (uncompress(raw.data(), &got, file.data() + k.addr, uLong(k.size)) != Z_OK || got != chunkBytes) {
        bad = true;
        return;
      }
      const uint8_t* elems = raw.data();
      if (shuffle) {  // byte planes back into elements
        for (size_t b = 0; b < esize; ++b)
          for (uint64_t e = 0; e < chunkElems; ++e) plain[size_t(e * esize + b)] = raw[size_t(b * chunkElems + e)];
        elems = plain.data();
      }
      const hsize_t t0 = rank == 4 ? k.offset[0] : 0;
      const hsize_t z0 = k.offset[rank - 3], y0 = k.offset[rank - 2], x0 = k.offset[rank - 1];
      const uint64_t runX = std::min<uint64_t>(cx, nx - x0);
      for (hsize_t t = 0; t < ct && t0 + t < steps.size(); ++t)
        for (hsize_t z = 0; z < cz && z0 + z < nz; ++z)
          for (hsize_t y = 0; y < cy && y0 + y < ny; ++y) {
            const uint8_t* src = elems + (((t * cz + z) * cy + y) * cx) * esize;
            auto* dst = static_cast<uint8_t*>(steps[size_t(t0 + t)].mutableData()) + (((z0 + z) * ny + (y0 + y)) * nx + x0) * ssize;
            convertElements(src, c.type, swap, runX, stored, dst);
          }
    }
  });
  if (bad) throw errorf(where, ": dataset '", c.path, "' has a chunk that does not inflate to its size (corrupt file)");
  return true;
}

}  // namespace

bool hdf5IsPointFile(const std::string& path) {
  std::lock_guard<std::mutex> lock(hdf5::hdf5Lock());
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  LoadOptions load;
  Reader r(path, load);
  try {
    Handle file = hdf5::openFile(path, nullptr, r);
    return r.isGroup(file.get(), "/particles") || !r.findPositions(file.get(), "/").empty();
  } catch (const Error&) {
    return false;  // the volume reader gives the error
  }
}

Volume loadHdf5Volume(const std::string& path, const LoadOptions& options, const std::string* image) {
  std::lock_guard<std::mutex> lock(hdf5::hdf5Lock());
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  Reader r(path, options);
  Handle file = hdf5::openFile(path, image, r);
  std::vector<Candidate> found;
  std::vector<std::string> skipped;
  std::set<haddr_t> visited;
  size_t budget = 4096;
  collect(r, file.get(), "/", 0, visited, budget, found, skipped);
  if (found.empty())
    throw errorf("'", path, "': no dataset of integers or floats with 3 dimensions (z, y, x) or 4 (t, z, y, x)",
                 skipped.empty() ? "" : "; found: ", [&] {
                   std::string s;
                   for (size_t i = 0; i < skipped.size() && i < 8; ++i) s += (i ? ", " : "") + skipped[i];
                   return s;
                 }());
  // The fields: every dataset of the first one's shape.
  const std::vector<hsize_t> shape = found.front().dims;
  Volume vol;
  vol.source = path;
  const size_t rank = shape.size();
  std::array<int64_t, 3> dims{};
  for (int a = 0; a < 3; ++a) {
    const hsize_t n = shape[rank - 1 - size_t(a)];
    if (n < 2 || n > (1ull << 31)) throw errorf("'", path, "': dataset '", found.front().path, "' has ", n, " points along ", "xyz"[a], " (2 to 2^31 needed)");
    dims[size_t(a)] = int64_t(n);
  }
  const uint64_t steps = rank == 4 ? shape[0] : 1;
  if (steps == 0 || steps > 100000) throw errorf("'", path, "': dataset '", found.front().path, "' has ", steps, " time steps");
  const uint64_t points = uint64_t(dims[0]) * uint64_t(dims[1]) * uint64_t(dims[2]);
  uint64_t total = 0;
  std::vector<const Candidate*> fields;
  for (const Candidate& c : found) {
    if (c.dims != shape) {
      std::string s;
      for (hsize_t d : c.dims) s += (s.empty() ? "" : " x ") + std::to_string(d);
      vol.notes.push_back("dataset '" + c.path + "' (" + s + ") skipped: its shape differs from '" + found.front().path + "'");
      continue;
    }
    fields.push_back(&c);
    total += points * steps * scalarSize(storedType(c.type));
  }
  if (points > (1ull << 40) || total > options.budget())
    throw BudgetError("'" + path + "': the volume needs " + formatBytes(total) + ", over the memory budget of " + formatBytes(options.budget()));

  Vec3d spacing(1.0);
  std::shared_ptr<const MappedFile> mapping;
  bool mappedAny = false;
  // A chunk cache that holds a whole layer of chunks, so that each chunk is decoded once.
  Handle dapl(H5Pcreate(H5P_DATASET_ACCESS), H5Pclose);
  H5Pset_chunk_cache(dapl.get(), 100003, size_t(256) << 20, 1.0);
  for (const Candidate* c : fields) {
    Handle ds(H5Dopen2(file.get(), c->path.c_str(), dapl.get()), H5Dclose);
    if (!ds.ok()) r.fail("cannot open dataset '" + c->path + "'");
    Handle fileType(H5Dget_type(ds.get()), H5Tclose);
    if (c == fields.front()) {
      if (auto s = elementSize(ds.get())) {
        spacing = *s;
        vol.unit = "um";
        vol.notes.push_back("spacing from '" + c->path + "' element_size_um");
      }
    }
    const ScalarType stored = storedType(c->type);
    Field f{c->path, stored, {}};
    const uint64_t stepBytes = points * scalarSize(stored);
    const auto offset = image ? std::nullopt : mappableOffset(ds.get(), fileType.get(), stored, stepBytes * steps);
    if (offset) {
      if (!mapping) mapping = MappedFile::open(path);
      if (*offset + stepBytes * steps > mapping->size()) throw errorf("'", path, "': dataset '", c->path, "' lies beyond the end of the file");
      for (uint64_t t = 0; t < steps; ++t)
        f.steps.emplace_back(stored, points, mapping->data() + *offset + t * stepBytes, mapping, true);
      mappedAny = true;
    } else if (std::vector<FieldData> parallel = [&] {
                 std::vector<FieldData> out;
                 if (image) return out;
                 if (!mapping) mapping = MappedFile::open(path);
                 for (uint64_t t = 0; t < steps; ++t) out.push_back(FieldData::allocate(stored, points));
                 if (!readDeflatedChunks(ds.get(), fileType.get(), *c, stored, out, *mapping, "'" + path + "'")) out.clear();
                 return out;
               }();
               !parallel.empty()) {
      f.steps = std::move(parallel);
      vol.notes.push_back("dataset '" + c->path + "': deflate chunks decoded in parallel");
    } else {
      Handle space(H5Dget_space(ds.get()), H5Sclose);
      for (uint64_t t = 0; t < steps; ++t) {
        FieldData step = FieldData::allocate(stored, points);
        // Memory shaped as the file's step (a flat memory space made HDF5 map every element:
        // 6 s instead of 1 s for 512^3 gzip-chunked points).
        Handle fileSpace(H5Scopy(space.get()), H5Sclose);
        const hsize_t memDims[4] = {1, shape[rank - 3], shape[rank - 2], shape[rank - 1]};
        Handle memSpace(H5Screate_simple(int(rank), rank == 4 ? memDims : memDims + 1, nullptr), H5Sclose);
        if (rank == 4) {
          const hsize_t start[4] = {t, 0, 0, 0};
          if (H5Sselect_hyperslab(fileSpace.get(), H5S_SELECT_SET, start, nullptr, memDims, nullptr) < 0)
            r.fail("cannot select step " + std::to_string(t) + " of '" + c->path + "'");
        }
        if (H5Dread(ds.get(), nativeType(stored), memSpace.get(), fileSpace.get(), H5P_DEFAULT, step.mutableData()) < 0)
          r.fail("cannot read dataset '" + c->path + "'");
        f.steps.push_back(std::move(step));
      }
    }
    const std::string note = conversionNote(c->path, c->type);
    if (!note.empty()) vol.notes.push_back(note);
    vol.fields.push_back(std::move(f));
  }
  vol.setRegularGrid(dims, Vec3d(0.0), spacing);
  if (mappedAny) vol.notes.push_back("contiguous datasets are memory-mapped from the file");
  vol.validate();
  return vol;
}

std::string hdf5Version() {
  unsigned major = 0, minor = 0, release = 0;
  H5get_libversion(&major, &minor, &release);
  return std::to_string(major) + "." + std::to_string(minor) + "." + std::to_string(release);
}

}  // namespace rs
