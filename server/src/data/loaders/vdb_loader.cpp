#include "data/loaders/vdb_loader.h"

#include <openvdb/io/File.h>
#include <openvdb/openvdb.h>
#include <openvdb/tools/Dense.h>

#include <cmath>
#include <cstring>
#include <mutex>

#include "data/loaders/elements.h"
#include "data/mapped_file.h"
#include "data/volume.h"
#include "util/error.h"
#include "util/format.h"

namespace rs {

namespace {

void initOpenVdb() {
  static std::once_flag once;
  std::call_once(once, [] { openvdb::initialize(); });
}

// Copies one scalar grid's values over box into a float field (x fastest).
template <typename GridT>
FieldData denseField(const GridT& grid, const openvdb::CoordBBox& box) {
  const openvdb::Coord d = box.dim();
  const uint64_t points = uint64_t(d.x()) * uint64_t(d.y()) * uint64_t(d.z());
  FieldData out = FieldData::allocate(ScalarType::kFloat32, points);
  float* dst = static_cast<float*>(out.mutableData());
  if constexpr (std::is_same_v<typename GridT::ValueType, float>) {
    openvdb::tools::Dense<float, openvdb::tools::LayoutXYZ> dense(box, dst);
    openvdb::tools::copyToDense(grid, dense);
  } else {
    std::vector<typename GridT::ValueType> tmp(static_cast<size_t>(points));
    openvdb::tools::Dense<typename GridT::ValueType, openvdb::tools::LayoutXYZ> dense(box, tmp.data());
    openvdb::tools::copyToDense(grid, dense);
    for (uint64_t i = 0; i < points; ++i) dst[i] = float(tmp[i]);
  }
  return out;
}

// OpenVDB trusts the lengths a file gives: a truncated or corrupt file made it allocate and fill
// a 4 GB string (74 s, found by tests/cli/test_formats.py). Before OpenVDB reads anything, the
// header, the file's metadata and each grid's descriptor and metadata are walked here, and
// every length and offset must lie inside the file. (The trees' payloads are left to OpenVDB.)
class VdbCheck {
 public:
  VdbCheck(const std::string& path, const std::string& where) : where_(where), file_(MappedFile::open(path)) {}
  void run() {
    if (u64() != uint64_t(uint32_t(openvdb::OPENVDB_MAGIC))) throw errorf(where_, ": not a VDB file (no VDB magic number)");
    const uint32_t version = u32();
    if (version < openvdb::OPENVDB_FILE_VERSION_BOOST_UUID || version > openvdb::OPENVDB_FILE_VERSION)
      return;  // older or newer layouts: left to OpenVDB
    skip(8);   // library version
    const bool offsets = byte() != 0;
    if (version >= openvdb::OPENVDB_FILE_VERSION_SELECTIVE_COMPRESSION && version < openvdb::OPENVDB_FILE_VERSION_NODE_MASK_COMPRESSION)
      skip(1);
    skip(36);  // the UUID, as text
    metaMap();
    if (!offsets) return;
    const uint32_t grids = u32();
    if (grids > 100000) throw errorf(where_, ": claims ", grids, " grids");
    for (uint32_t g = 0; g < grids; ++g) {
      string();  // unique name
      string();  // type
      if (version >= openvdb::OPENVDB_FILE_VERSION_GRID_INSTANCING) string();  // instance parent
      const uint64_t gridPos = u64(), blockPos = u64(), endPos = u64();
      if (!(gridPos <= blockPos && blockPos <= endPos && endPos <= data_.size() && gridPos >= at_))
        throw errorf(where_, ": grid ", g, " lies outside the file (corrupt or truncated)");
      at_ = size_t(gridPos);
      if (version >= openvdb::OPENVDB_FILE_VERSION_NODE_MASK_COMPRESSION) skip(4);  // the grid's compression flags
      metaMap();
      at_ = size_t(endPos);
    }
  }

 private:
  [[noreturn]] void truncated() const { throw errorf(where_, ": truncated or corrupt (a length runs past the end of the file)"); }
  void skip(uint64_t n) {
    if (n > data_.size() - at_) truncated();
    at_ += size_t(n);
  }
  template <typename T>
  T read() {
    T v;
    if (sizeof v > data_.size() - at_) truncated();
    std::memcpy(&v, data_.data() + at_, sizeof v);
    at_ += sizeof v;
    return v;
  }
  uint32_t u32() { return read<uint32_t>(); }
  uint64_t u64() { return read<uint64_t>(); }
  uint8_t byte() {
    if (at_ >= data_.size()) truncated();
    return uint8_t(data_[at_++]);
  }
  void string() { skip(u32()); }
  void metaMap() {
    const uint32_t count = u32();
    if (count > data_.size()) truncated();
    for (uint32_t i = 0; i < count; ++i) {
      string();  // name
      string();  // type name
      skip(u32());  // value bytes
    }
  }
  struct Bytes {
    const uint8_t* p;
    size_t n;
    size_t size() const { return n; }
    const uint8_t* data() const { return p; }
    uint8_t operator[](size_t i) const { return p[i]; }
  };
  std::string where_;
  std::shared_ptr<const MappedFile> file_;
  Bytes data_{file_->data(), size_t(file_->size())};
  size_t at_ = 0;
};

}  // namespace

Volume loadVdb(const std::string& path, const LoadOptions& options) {
  initOpenVdb();
  const std::string where = "'" + path + "'";
  try {
    VdbCheck(path, where).run();
    openvdb::io::File file(path);
    file.open(false);  // read whole grids, not delay-loaded (the file may change under us)
    openvdb::GridPtrVecPtr grids = file.getGrids();
    file.close();
    if (!grids || grids->empty()) throw errorf(where, ": the file holds no grids");
    Volume vol;
    vol.source = path;
    std::vector<openvdb::GridBase::Ptr> used;
    openvdb::CoordBBox box;
    openvdb::math::Transform::Ptr xform;
    for (const openvdb::GridBase::Ptr& g : *grids) {
      const std::string name = g->getName().empty() ? "grid" + std::to_string(used.size()) : g->getName();
      const bool scalar = g->isType<openvdb::FloatGrid>() || g->isType<openvdb::DoubleGrid>() || g->isType<openvdb::Int32Grid>();
      if (!scalar) {
        vol.notes.push_back("grid '" + name + "' (" + g->valueType() + ") skipped: only scalar grids are read");
        continue;
      }
      if (xform && !(g->transform() == *xform)) {
        vol.notes.push_back("grid '" + name + "' skipped: its transform differs from the first grid's");
        continue;
      }
      if (!xform) xform = g->transformPtr();
      const openvdb::CoordBBox b = g->evalActiveVoxelBoundingBox();
      if (b.empty()) {
        vol.notes.push_back("grid '" + name + "' has no active voxels");
      } else {
        box.expand(b);
      }
      used.push_back(g);
    }
    if (used.empty()) throw errorf(where, ": no scalar grid (float, double or int32)");
    if (box.empty()) throw errorf(where, ": no grid has active voxels");
    box.expand(1);  // one voxel of background around the active voxels
    const openvdb::Coord d = box.dim();
    std::array<int64_t, 3> dims{int64_t(d.x()), int64_t(d.y()), int64_t(d.z())};
    uint64_t points = 1;
    for (int64_t n : dims) {
      if (n < 2 || n > (1ll << 31)) throw errorf(where, ": the active box spans ", n, " voxels");
      points *= uint64_t(n);
      if (points > (1ull << 40)) throw BudgetError(where + ": the dense box of its active voxels is too large");
    }
    const uint64_t total = points * 4 * used.size();
    if (total > options.budget())
      throw BudgetError(where + ": the dense volume needs " + formatBytes(total) + ", over the memory budget of " +
                        formatBytes(options.budget()));
    // Placement: the index axes' images under the (linear) transform.
    if (!xform->isLinear()) throw errorf(where, ": the grids' transform is not linear (frustum maps are not read)");
    const openvdb::Vec3d o = xform->indexToWorld(box.min());
    Mat3d cols;
    Vec3d spacing;
    for (int a = 0; a < 3; ++a) {
      openvdb::Coord e = box.min();
      e[a] += 1;
      const openvdb::Vec3d c = xform->indexToWorld(e) - o;
      spacing[a] = c.length();
      if (!(spacing[a] > 0) || !std::isfinite(spacing[a])) throw errorf(where, ": the voxel size is ", spacing[a]);
      cols[a] = Vec3d(c.x(), c.y(), c.z()) / spacing[a];
    }
    bool axisAligned = true;
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) axisAligned = axisAligned && std::abs(cols[a][b] - (a == b ? 1.0 : 0.0)) < 1e-12;
    if (axisAligned) {
      vol.setRegularGrid(dims, Vec3d(o.x(), o.y(), o.z()), spacing);
    } else {
      vol.setRegularGrid(dims, Vec3d(0.0), spacing);
      std::string note;
      vol.worldFromGrid = rigidTransform(cols, Vec3d(o.x(), o.y(), o.z()), note);
      vol.notes.push_back("placed by the grids' rotated transform" + note);
    }
    for (const openvdb::GridBase::Ptr& g : used) {
      FieldData data;
      if (auto f = openvdb::gridPtrCast<openvdb::FloatGrid>(g)) data = denseField(*f, box);
      else if (auto dg = openvdb::gridPtrCast<openvdb::DoubleGrid>(g)) data = denseField(*dg, box);
      else if (auto ig = openvdb::gridPtrCast<openvdb::Int32Grid>(g)) data = denseField(*ig, box);
      const std::string name = g->getName().empty() ? "density" : g->getName();
      vol.fields.push_back({name, ScalarType::kFloat32, {data}});
      if (g->getGridClass() == openvdb::GRID_LEVEL_SET)
        vol.notes.push_back("grid '" + name + "' is a level set: its surface is iso 0");
      if (!g->isType<openvdb::FloatGrid>()) vol.notes.push_back("grid '" + name + "': " + g->valueType() + " converted to float32");
    }
    vol.notes.push_back("OpenVDB: " + std::to_string(used.size()) + " grid(s) over the active box [" + std::to_string(box.min().x()) +
                        ".." + std::to_string(box.max().x()) + "] x [" + std::to_string(box.min().y()) + ".." +
                        std::to_string(box.max().y()) + "] x [" + std::to_string(box.min().z()) + ".." +
                        std::to_string(box.max().z()) + "] (index space, one voxel of background around)");
    vol.validate();
    return vol;
  } catch (const openvdb::Exception& e) {
    std::string what = e.what();
    if (what.size() > 300) what = what.substr(0, 300) + "...";
    throw errorf(where, ": OpenVDB: ", what);
  } catch (const std::bad_alloc&) {
    throw errorf(where, ": out of memory while reading it");
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {
    throw errorf(where, ": ", e.what());
  }
}

std::string openvdbVersion() { return openvdb::getLibraryVersionString(); }

}  // namespace rs
