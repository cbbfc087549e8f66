// Grid volumes from HDF5 files (simulation output, microscopy: ilastik / Fiji / BigDataViewer
// style datasets), through the HDF5 C library. See hdf5_volume.h.
#include "data/loaders/hdf5_volume.h"

#include <algorithm>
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
  if (mapping) vol.notes.push_back("contiguous datasets are memory-mapped from the file");
  vol.validate();
  return vol;
}

std::string hdf5Version() {
  unsigned major = 0, minor = 0, release = 0;
  H5get_libversion(&major, &minor, &release);
  return std::to_string(major) + "." + std::to_string(minor) + "." + std::to_string(release);
}

}  // namespace rs
