// Point sets from HDF5 (data/point_set.h describes the layouts), through the HDF5 C library
// (Debian's libhdf5-dev, serial). The serial library is not thread-safe: every call here holds
// one process-wide lock. HDF5's own error printing is off; its error stack becomes the
// rs::Error's message.

#include <algorithm>
#include <cmath>
#include <mutex>
#include <set>

#include "data/loaders/hdf5_util.h"
#include "data/point_set.h"
#include "util/error.h"
#include "util/format.h"

namespace rs {


namespace {

using hdf5::Handle;
using hdf5::Reader;
using hdf5::Shape;
using hdf5::hdf5Lock;
using hdf5::parentOf;

}  // namespace

PointSet readPointHdf5(const std::string& path, const PointSetOptions& options, const LoadOptions& load,
                       const std::string* image) {
  std::lock_guard<std::mutex> lock(hdf5Lock());
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  Reader r(path, load);
  Handle file = hdf5::openFile(path, image, r);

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
