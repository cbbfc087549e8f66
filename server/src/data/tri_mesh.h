// A triangle surface: points, triangles and per-vertex fields (thesis chapter 5: the
// casting mold; brain or organ surfaces, CAD parts). Immutable once built; shared read-only.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "data/tet_mesh.h"
#include "data/volume.h"
#include "math/types.h"

namespace rs {

class TriMesh {
 public:
  std::string source;
  std::vector<Vec3d> points;
  std::vector<std::array<int32_t, 3>> triangles;
  std::vector<MeshField> fields;  // per point
  std::vector<std::string> notes;

  size_t triangleCount() const { return triangles.size(); }
  Box3d bounds() const;
  // Field by name ("" = first); throws rs::Error listing the names that exist.
  const MeshField& field(const std::string& name) const;
  // Throws rs::Error naming the first inconsistency (indices, sizes, non-finite points, no
  // triangles).
  void validate() const;
  // Triangles that repeat a vertex or have no area, for info and notes.
  size_t degenerateCount() const;
  MemoryReport memory() const;

  // Shading normals per triangle corner (unit, or 0 for a corner of a degenerate triangle):
  // the area-weighted mean of the normals of the triangles around the corner's point whose
  // normal is within featureAngleDeg of this triangle's (as vtkPolyDataNormals splits
  // sharp edges), so curved surfaces shade smoothly and a mold's edges stay sharp. Normals
  // follow the triangles' winding; shading is two-sided, so inconsistent winding does not
  // matter. Double precision: the fast renderer rounds them, the reference uses them.
  static constexpr double kFeatureAngleDeg = 30.0;
  // The mean length of the triangles' edges (shadow-ray offsets are a hundredth of it).
  double meanEdge() const;
  std::vector<std::array<Vec3d, 3>> cornerNormals(double featureAngleDeg = kFeatureAngleDeg) const;
};

}  // namespace rs
