// A tetrahedral mesh: points, tetrahedra, per-vertex fields and face neighbours.
//
// Face f of a tet is the face opposite its vertex f. neighbors[t][f] is the tet across
// that face, or -1 on the mesh boundary. Immutable once built; shared read-only.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "data/volume.h"
#include "math/types.h"
#include "util/error.h"

namespace rs {

struct MeshField {
  std::string name;
  std::vector<float> values;  // one per point
  ValueRange range() const;
};

// What tet meshes and triangle surfaces share (inline: TriMesh lives in another library).
inline Box3d pointBounds(const std::vector<Vec3d>& points) {
  Box3d b;
  for (const Vec3d& p : points) b.extend(p);
  return b;
}
// The field by name ("" = the first); throws rs::Error naming the owner ("mesh 'x'") and
// listing the names that exist.
inline const MeshField& fieldByName(const std::vector<MeshField>& fields, const std::string& owner,
                                    const std::string& name) {
  if (fields.empty()) throw errorf(owner, " has no point fields");
  if (name.empty()) return fields.front();
  for (const MeshField& f : fields)
    if (f.name == name) return f;
  std::string names;
  for (const MeshField& f : fields) names += (names.empty() ? "'" : ", '") + f.name + "'";
  throw errorf(owner, " has no field '", name, "' (fields: ", names, ")");
}

class TetMesh {
 public:
  std::string source;
  std::vector<Vec3d> points;
  std::vector<std::array<int32_t, 4>> tets;
  std::vector<MeshField> fields;
  std::vector<std::array<int32_t, 4>> neighbors;
  // Per-tet region ids (a cell field named "region", e.g. gmsh's volumes); empty: none.
  std::vector<int32_t> regions;
  std::vector<std::string> notes;

  size_t tetCount() const { return tets.size(); }
  Box3d bounds() const;
  // Field by name ("" = first); throws rs::Error listing the names that exist.
  const MeshField& field(const std::string& name) const;

  // Fills neighbors by matching faces (sort by sorted vertex triple, O(n log n)).
  // A face shared by more than two tets is reported in notes and left unmatched. Tets that
  // repeat a vertex (no volume) take part in no match and get no neighbours.
  void buildNeighbors();
  // Throws rs::Error naming the first inconsistency (indices, sizes, non-finite points).
  void validate() const;
  // Signed volume of tet t (positive when vertex 3 lies on the side that the
  // right-handed normal of (0, 1, 2) points to).
  double signedVolume(size_t t) const;
  MemoryReport memory() const;
};

}  // namespace rs
