// A rectilinear grid with named, native-typed fields and time steps.
//
// Values sit on grid points (node centred); cells lie between neighbouring points, so
// an axis with n points has n - 1 cells. Each axis keeps its plane (point) coordinates,
// which covers cartesian, regular and non-uniform rectilinear grids with one model;
// regular axes are flagged so kernels can take the scaling fast path (thesis 3.8).
// A Volume is immutable once built and shared read-only by all sessions.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "data/field_data.h"
#include "math/types.h"

namespace rs {

struct MemoryReport {
  uint64_t ownedBytes = 0;   // heap memory this object holds
  uint64_t mappedBytes = 0;  // file pages mapped (resident only when touched)
  uint64_t total() const { return ownedBytes + mappedBytes; }
};

struct LabelTable;  // data/label_table.h

struct Field {
  std::string name;
  ScalarType type = ScalarType::kUint8;
  std::vector<FieldData> steps;  // one per time step, same type and count
};

class Volume {
 public:
  std::string source;  // file path or generator spec it came from
  std::array<int64_t, 3> dims{0, 0, 0};        // points per axis, each >= 2
  std::array<std::vector<double>, 3> planes;   // planes[a].size() == dims[a], increasing
  std::string unit;                            // spatial unit if known ("mm"), else ""
  std::vector<Field> fields;
  std::vector<std::string> notes;              // loader remarks shown by `info`
  // Label maps: the colours and names of their labels (data/label_table.h), when the file
  // has tables beside it; null otherwise.
  std::shared_ptr<const LabelTable> labelTable;
  // The data's physical frame (issue 20): world = worldFromGrid * grid coordinates, a rigid
  // transform (rotation, possibly improper, and translation), from NIfTI's sform / qform or
  // VTK's origin and direction; unset: the grid's coordinates are world coordinates.
  // `space` names the world frame ("RAS": scanner / template coordinates, x to the right,
  // y anterior, z superior), "" when the file says nothing.
  std::optional<Mat4d> worldFromGrid;
  std::string space;
  // Where this volume's key trees are stored (accel/tree_store.h; a raw sidecar's "trees"
  // folder), "" for none: trees are built in memory at first use.
  std::string treeDir;
  // The world box of the grid (its bounds through worldFromGrid).
  Box3d worldBounds() const;
  // Grid coordinates of a world point (world itself without a transform).
  Vec3d gridPoint(const Vec3d& world) const;

  // Sets dims and regular planes origin + i * spacing.
  void setRegularGrid(const std::array<int64_t, 3>& dims, const Vec3d& origin,
                      const Vec3d& spacing);

  int64_t pointCount() const { return dims[0] * dims[1] * dims[2]; }
  int64_t cellCount() const { return (dims[0] - 1) * (dims[1] - 1) * (dims[2] - 1); }
  Box3d bounds() const;
  // True when the axis' planes are equally spaced (relative tolerance 1e-9 of the extent).
  bool regular(int axis) const;
  // Smallest cell edge over all axes: the "cell size" unit of depth errors.
  double minCellSize() const;
  int timeSteps() const;

  // Field by name; "" selects the first. Throws rs::Error listing the names that exist.
  const Field& field(const std::string& name) const;
  // Field step; throws rs::Error when the step is out of range.
  const FieldData& fieldStep(const std::string& name, int step) const;

  // Throws rs::Error naming the first inconsistency (dims, planes, field sizes).
  void validate() const;
  MemoryReport memory() const;
};

// A rigid transform from a 3 x 3 matrix (columns: where the grid axes point) and a
// translation: the matrix's nearest rotation, possibly improper (flips are kept), by the polar
// decomposition; `note` says how far the matrix was from one (scaling or shear beyond 1e-6).
Mat4d rigidTransform(const Mat3d& m, const Vec3d& t, std::string& note);

}  // namespace rs
