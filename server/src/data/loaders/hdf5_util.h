// The HDF5 C library (Debian's libhdf5-dev, serial) as the point-set and volume readers use
// it. The serial library is not thread-safe: every caller holds hdf5Lock() for all its HDF5
// calls. HDF5's own error printing is turned off by the callers; its error stack becomes the
// rs::Error's message (Reader::fail).
#pragma once

#include <hdf5.h>

#include <cstdio>
#include <mutex>
#include <set>
#include <string>
#include <vector>

#include "data/data_set.h"
#include "util/error.h"
#include "util/format.h"

namespace rs::hdf5 {

inline std::mutex& hdf5Lock() {
  static std::mutex m;
  return m;
}

// The innermost message of HDF5's error stack ("" when empty).
// The outermost message of HDF5's error stack and its cause (a missing filter, else the
// innermost message): "can't read data: required filter 'lzf' is not registered"; "" when empty.
inline std::string hdf5Message() {
  std::vector<std::string> msgs;
  H5Ewalk2(
      H5E_DEFAULT, H5E_WALK_DOWNWARD,
      [](unsigned, const H5E_error2_t* e, void* data) -> herr_t {
        if (e && e->desc) static_cast<std::vector<std::string>*>(data)->push_back(e->desc);
        return 0;
      },
      &msgs);
  H5Eclear2(H5E_DEFAULT);
  if (msgs.empty()) return "";
  // The cause: a missing filter (a compression HDF5 itself lacks) says most; else the deepest.
  std::string cause = msgs.back();
  for (const std::string& m : msgs)
    if (m.find("filter") != std::string::npos) {
      cause = m;
      break;
    }
  return cause == msgs.front() ? cause : msgs.front() + ": " + cause;
}

// Closes an HDF5 handle at scope exit.
class Handle {
 public:
  Handle(hid_t id, herr_t (*close)(hid_t)) : id_(id), close_(close) {}
  ~Handle() {
    if (id_ >= 0) close_(id_);
  }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  Handle(Handle&& o) noexcept : id_(o.id_), close_(o.close_) { o.id_ = -1; }
  hid_t get() const { return id_; }
  bool ok() const { return id_ >= 0; }

 private:
  hid_t id_;
  herr_t (*close_)(hid_t);
};

struct Shape {
  std::vector<hsize_t> dims;
  H5T_class_t type = H5T_NO_CLASS;
  uint64_t elements() const {
    uint64_t n = 1;
    for (hsize_t d : dims) n *= d;
    return n;
  }
  std::string str() const {
    std::string s = "(";
    for (size_t i = 0; i < dims.size(); ++i) s += (i ? ", " : "") + std::to_string(dims[i]);
    return s + ")";
  }
};

// Links of one group looked at (a point file holds a few datasets and groups; a corrupt or
// hostile one may claim millions).
inline constexpr size_t kMaxChildren = 4096;

class Reader {
 public:
  Reader(std::string source, const LoadOptions& load) : source_(std::move(source)), load_(load) {}

  [[noreturn]] void fail(const std::string& what) const {
    const std::string h = hdf5Message();
    throw Error("'" + source_ + "': " + what + (h.empty() ? "" : " (HDF5: " + h + ")"));
  }

  bool isDataset(hid_t file, const std::string& path) const {
    if (!linkExists(file, path)) return false;
    H5O_info_t info;
    if (H5Oget_info_by_name2(file, path.c_str(), &info, H5O_INFO_BASIC, H5P_DEFAULT) < 0) return (H5Eclear2(H5E_DEFAULT), false);
    return info.type == H5O_TYPE_DATASET;
  }
  bool isGroup(hid_t file, const std::string& path) const {
    if (!linkExists(file, path)) return false;
    H5O_info_t info;
    if (H5Oget_info_by_name2(file, path.c_str(), &info, H5O_INFO_BASIC, H5P_DEFAULT) < 0) return (H5Eclear2(H5E_DEFAULT), false);
    return info.type == H5O_TYPE_GROUP;
  }
  // Every link of the path must exist (H5Lexists fails on a missing parent).
  static bool linkExists(hid_t file, const std::string& path) {
    if (path == "/") return true;
    size_t at = 1;
    while (true) {
      const size_t next = path.find('/', at);
      const std::string part = path.substr(0, next);
      if (H5Lexists(file, part.c_str(), H5P_DEFAULT) <= 0) return (H5Eclear2(H5E_DEFAULT), false);
      if (next == std::string::npos) return true;
      at = next + 1;
    }
  }

  Shape shape(hid_t file, const std::string& path) const {
    Handle ds(H5Dopen2(file, path.c_str(), H5P_DEFAULT), H5Dclose);
    if (!ds.ok()) fail("cannot open dataset '" + path + "'");
    Handle space(H5Dget_space(ds.get()), H5Sclose);
    Handle type(H5Dget_type(ds.get()), H5Tclose);
    if (!space.ok() || !type.ok()) fail("cannot read the shape of '" + path + "'");
    const int rank = H5Sget_simple_extent_ndims(space.get());
    if (rank < 0 || rank > 8) fail("dataset '" + path + "' has rank " + std::to_string(rank));
    Shape s;
    s.dims.resize(size_t(rank));
    if (rank > 0) H5Sget_simple_extent_dims(space.get(), s.dims.data(), nullptr);
    s.type = H5Tget_class(type.get());
    return s;
  }

  template <typename T>
  std::vector<T> read(hid_t file, const std::string& path, hid_t memType, uint64_t count) const {
    if (count * sizeof(T) * 2 > load_.budget())
      throw BudgetError("'" + source_ + "': dataset '" + path + "' needs " + formatBytes(count * sizeof(T)) +
                        ", over the memory budget of " + formatBytes(load_.budget()));
    Handle ds(H5Dopen2(file, path.c_str(), H5P_DEFAULT), H5Dclose);
    if (!ds.ok()) fail("cannot open dataset '" + path + "'");
    std::vector<T> out(count);
    if (count > 0 && H5Dread(ds.get(), memType, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()) < 0)
      fail("cannot read dataset '" + path + "'");
    return out;
  }

  // Names of a group's links, in name order.
  std::vector<std::string> children(hid_t file, const std::string& group) const {
    Handle g(H5Gopen2(file, group.c_str(), H5P_DEFAULT), H5Gclose);
    if (!g.ok()) fail("cannot open group '" + group + "'");
    std::vector<std::string> names;
    hsize_t idx = 0;
    const herr_t r = H5Literate(
        g.get(), H5_INDEX_NAME, H5_ITER_INC, &idx,
        [](hid_t, const char* name, const H5L_info_t*, void* data) -> herr_t {
          auto* v = static_cast<std::vector<std::string>*>(data);
          if (v->size() >= kMaxChildren) return 1;
          v->push_back(name);
          return 0;
        },
        &names);
    if (r < 0) fail("cannot list group '" + group + "'");
    return names;
  }

  // The first dataset below group (depth first, name order) whose name is a positions name.
  // Groups may link to each other in cycles (hard links): each object is visited once, and
  // at most kMaxVisits links are looked at.
  std::string findPositions(hid_t file, const std::string& group) const {
    std::set<haddr_t> visited;
    size_t budget = kMaxVisits;
    return findPositions(file, group, 0, visited, budget);
  }

  const std::string& source() const { return source_; }

 private:
  static constexpr size_t kMaxVisits = 4096;

  std::string findPositions(hid_t file, const std::string& group, int depth, std::set<haddr_t>& visited, size_t& budget) const {
    if (depth > 16) return "";
    H5O_info_t gi;
    if (H5Oget_info_by_name2(file, group.c_str(), &gi, H5O_INFO_BASIC, H5P_DEFAULT) < 0) return (H5Eclear2(H5E_DEFAULT), "");
    if (!visited.insert(gi.addr).second) return "";
    for (const std::string& c : children(file, group)) {
      if (budget == 0) return "";
      --budget;
      const std::string path = (group == "/" ? "" : group) + "/" + c;
      std::string l = c;
      for (char& ch : l) ch = char(std::tolower(static_cast<unsigned char>(ch)));
      if (isDataset(file, path)) {
        if (l == "position" || l == "positions" || l == "coords" || l == "coordinates" || l == "points" || l == "xyz" ||
            l == "pos")
          return path;
      } else if (isGroup(file, path)) {
        const std::string f = findPositions(file, path, depth + 1, visited, budget);
        if (!f.empty()) return f;
      }
    }
    return "";
  }

  std::string source_;
  const LoadOptions& load_;
};

inline std::string parentOf(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  return slash == 0 || slash == std::string::npos ? "/" : path.substr(0, slash);
}


// Opens path read-only (or, with image, the file's bytes: fuzzing), refusing what is not
// HDF5. The caller holds hdf5Lock().
inline Handle openFile(const std::string& path, const std::string* image, const Reader& r) {
  hid_t fileId = -1;
  if (image) {
    Handle fapl(H5Pcreate(H5P_FILE_ACCESS), H5Pclose);
    H5Pset_fapl_core(fapl.get(), 1 << 20, 0);
    if (H5Pset_file_image(fapl.get(), const_cast<char*>(image->data()), image->size()) < 0) r.fail("cannot take the file image");
    fileId = H5Fopen("image.h5", H5F_ACC_RDONLY, fapl.get());
  } else {
    std::FILE* f = std::fopen(path.c_str(), "rb");
    if (!f) throw errorf("cannot open '", path, "'");
    std::fclose(f);
    if (H5Fis_hdf5(path.c_str()) <= 0) {
      H5Eclear2(H5E_DEFAULT);
      throw errorf("'", path, "' is not an HDF5 file");
    }
    fileId = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  }
  if (fileId < 0) r.fail("cannot open the HDF5 file");
  return Handle(fileId, H5Fclose);
}

}  // namespace rs::hdf5
