// Point sets from HDF5 (data/point_set.h describes the layouts), through the HDF5 C library
// (Debian's libhdf5-dev, serial). The serial library is not thread-safe: every call here holds
// one process-wide lock. HDF5's own error printing is off; its error stack becomes the
// rs::Error's message.
#include <hdf5.h>

#include <algorithm>
#include <cmath>
#include <mutex>
#include <set>

#include "data/point_set.h"
#include "util/error.h"
#include "util/format.h"

namespace rs {

namespace {

std::mutex& hdf5Lock() {
  static std::mutex m;
  return m;
}

// The innermost message of HDF5's error stack ("" when empty).
std::string hdf5Message() {
  std::string msg;
  H5Ewalk2(
      H5E_DEFAULT, H5E_WALK_DOWNWARD,
      [](unsigned, const H5E_error2_t* e, void* data) -> herr_t {
        auto* m = static_cast<std::string*>(data);
        if (m->empty() && e && e->desc) *m = e->desc;
        return 0;
      },
      &msg);
  H5Eclear2(H5E_DEFAULT);
  return msg;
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
constexpr size_t kMaxChildren = 4096;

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

std::string parentOf(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  return slash == 0 || slash == std::string::npos ? "/" : path.substr(0, slash);
}


}  // namespace

PointSet readPointHdf5(const std::string& path, const PointSetOptions& options, const LoadOptions& load,
                       const std::string* image) {
  std::lock_guard<std::mutex> lock(hdf5Lock());
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  Reader r(path, load);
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
  Handle file(fileId, H5Fclose);

  // Where the positions are and what lies beside them.
  std::string positions = options.positions;
  std::string timePath;
  struct Element {
    std::string name, path;
  };
  std::vector<Element> beside;
  std::string idPath;
  std::vector<std::string> notes;
  const auto lowerName = [](std::string s) {
    for (char& ch : s) ch = char(std::tolower(static_cast<unsigned char>(ch)));
    return s;
  };
  if (positions.empty() && r.isGroup(file.get(), "/particles")) {
    // H5MD: /particles/<group>/<element>/value, the first group with a position.
    for (const std::string& g : r.children(file.get(), "/particles")) {
      const std::string base = "/particles/" + g;
      if (!r.isDataset(file.get(), base + "/position/value")) continue;
      positions = base + "/position/value";
      if (r.isDataset(file.get(), base + "/position/time")) timePath = base + "/position/time";
      for (const std::string& c : r.children(file.get(), base)) {
        if (c == "position" || c == "box") continue;
        const std::string p = base + "/" + c;
        const std::string v = r.isDataset(file.get(), p + "/value") ? p + "/value" : r.isDataset(file.get(), p) ? p : "";
        if (v.empty()) continue;
        if (lowerName(c) == "id" || lowerName(c) == "species_id") {
          if (lowerName(c) == "id") idPath = v;
          continue;
        }
        beside.push_back({c, v});
      }
      notes.push_back("H5MD particle group '" + g + "'");
      break;
    }
  }
  if (positions.empty()) positions = r.findPositions(file.get(), "/");
  if (positions.empty())
    throw errorf("'", path, "': no positions dataset (H5MD /particles/<group>/position/value, a dataset named ",
                 "position(s), coords, points or xyz, or name it with 'positions')");
  if (positions.front() != '/') positions = "/" + positions;
  if (!r.isDataset(file.get(), positions)) throw errorf("'", path, "' has no dataset '", positions, "'");
  if (beside.empty() && timePath.empty()) {
    // Plain layout: the datasets in the positions' group.
    const std::string group = parentOf(positions);
    for (const std::string& c : r.children(file.get(), group)) {
      const std::string p = (group == "/" ? "" : group) + "/" + c;
      if (p == positions || !r.isDataset(file.get(), p)) continue;
      const std::string l = lowerName(c);
      if (l == "time" || l == "times" || l == "t") timePath = p;
      else if (l == "id" || l == "ids" || l == "particle_id" || l == "pid") idPath = p;
      else beside.push_back({c, p});
    }
  }

  const Shape ps = r.shape(file.get(), positions);
  if (ps.type != H5T_FLOAT && ps.type != H5T_INTEGER) throw errorf("'", path, "': positions '", positions, "' are not numbers");
  if (!((ps.dims.size() == 2 || ps.dims.size() == 3) && ps.dims.back() == 3))
    throw errorf("'", path, "': positions '", positions, "' have the shape ", ps.str(), "; expected (N, 3) or (T, N, 3)");
  const uint64_t steps = ps.dims.size() == 3 ? ps.dims[0] : 1;
  const uint64_t n = ps.dims.size() == 3 ? ps.dims[1] : ps.dims[0];
  if (steps == 0 || n == 0) throw errorf("'", path, "': positions '", positions, "' are empty ", ps.str());
  if (n > PointSet::kMaxCount) throw errorf("'", path, "': ", n, " particles, more than ", PointSet::kMaxCount);
  if (steps > uint64_t(PointSet::kMaxSteps)) throw errorf("'", path, "': ", steps, " steps, more than ", PointSet::kMaxSteps);
  const std::vector<float> xyz = r.read<float>(file.get(), positions, H5T_NATIVE_FLOAT, steps * n * 3);

  std::vector<double> times(steps);
  for (uint64_t s = 0; s < steps; ++s) times[s] = double(s);
  if (!timePath.empty()) {
    const Shape ts = r.shape(file.get(), timePath);
    if (ts.dims.size() == 1 && ts.dims[0] == steps && (ts.type == H5T_FLOAT || ts.type == H5T_INTEGER))
      times = r.read<double>(file.get(), timePath, H5T_NATIVE_DOUBLE, steps);
    else
      notes.push_back("'" + timePath + "' of shape " + ts.str() + " is not one time per step: steps numbered 0..");
  }
  std::vector<int64_t> ids;
  bool idsPerStep = false;
  if (!idPath.empty()) {
    const Shape is = r.shape(file.get(), idPath);
    if (is.type == H5T_INTEGER && is.dims.size() == 1 && is.dims[0] == n) {
      ids = r.read<int64_t>(file.get(), idPath, H5T_NATIVE_INT64, n);
    } else if (is.type == H5T_INTEGER && is.dims.size() == 2 && is.dims[0] == steps && is.dims[1] == n) {
      ids = r.read<int64_t>(file.get(), idPath, H5T_NATIVE_INT64, steps * n);
      idsPerStep = true;
    } else {
      notes.push_back("'" + idPath + "' of shape " + is.str() + " is not one integer id per particle: ignored");
    }
  }

  std::vector<PointStep> out(steps);
  for (uint64_t s = 0; s < steps; ++s) {
    out[s].time = times[s];
    out[s].xyz.assign(xyz.begin() + std::ptrdiff_t(s * n * 3), xyz.begin() + std::ptrdiff_t((s + 1) * n * 3));
    if (!ids.empty()) {
      const size_t at = idsPerStep ? size_t(s * n) : 0;
      out[s].ids.assign(ids.begin() + std::ptrdiff_t(at), ids.begin() + std::ptrdiff_t(at + n));
    }
  }
  for (const Element& e : beside) {
    const Shape as = r.shape(file.get(), e.path);
    if (as.type != H5T_FLOAT && as.type != H5T_INTEGER) {
      notes.push_back("'" + e.path + "' is not numeric: not an attribute");
      continue;
    }
    const auto& d = as.dims;
    int comps = 0;
    bool perStep = false;
    if (d.size() == 1 && d[0] == n) comps = 1;
    else if (d.size() == 2 && steps > 1 && d[0] == steps && d[1] == n) comps = 1, perStep = true;
    else if (d.size() == 2 && d[0] == n && d[1] == 3) comps = 3;
    else if (d.size() == 3 && d[0] == steps && d[1] == n && d[2] == 3) comps = 3, perStep = true;
    else if (d.size() == 2 && steps == 1 && d[0] == 1 && d[1] == n) comps = 1;
    if (comps == 0) {
      notes.push_back("'" + e.path + "' of shape " + as.str() + " does not fit " + std::to_string(n) + " particles: skipped");
      continue;
    }
    const std::vector<float> v = r.read<float>(file.get(), e.path, H5T_NATIVE_FLOAT, as.elements());
    const size_t per = size_t(n) * size_t(comps);
    for (uint64_t s = 0; s < steps; ++s) {
      const size_t at = perStep ? size_t(s) * per : 0;
      out[s].attributes.push_back({e.name, comps, std::vector<float>(v.begin() + std::ptrdiff_t(at), v.begin() + std::ptrdiff_t(at + per))});
    }
  }
  notes.push_back("positions '" + positions + "'" + (steps > 1 ? ", " + std::to_string(steps) + " steps" : ""));
  for (const PointStep& st : out)
    for (float c : st.xyz)
      if (std::isinf(c)) throw errorf("'", path, "': a position is infinite");
  return assemblePointSet(path, std::move(out), std::move(notes));
}

}  // namespace rs
