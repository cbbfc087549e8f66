#include "data/tri_mesh.h"

#include <cmath>

#include <glm/glm.hpp>

#include "util/error.h"

namespace rs {

Box3d TriMesh::bounds() const { return pointBounds(points); }

const MeshField& TriMesh::field(const std::string& name) const {
  return fieldByName(fields, "surface '" + source + "'", name);
}

void TriMesh::validate() const {
  if (points.empty()) throw errorf("surface '", source, "' has no points");
  if (triangles.empty()) throw errorf("surface '", source, "' has no triangles");
  for (size_t i = 0; i < points.size(); ++i) {
    const Vec3d& p = points[i];
    if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
      throw errorf("surface '", source, "': point ", i, " is not finite");
  }
  const int64_t n = int64_t(points.size());
  for (size_t t = 0; t < triangles.size(); ++t)
    for (int32_t v : triangles[t])
      if (v < 0 || v >= n) throw errorf("surface '", source, "': triangle ", t, " references point ", v, " of ", n);
  for (const MeshField& f : fields)
    if (f.values.size() != points.size())
      throw errorf("surface '", source, "': field '", f.name, "' has ", f.values.size(), " values for ",
                   points.size(), " points");
}

size_t TriMesh::degenerateCount() const {
  size_t n = 0;
  for (const auto& t : triangles) {
    const Vec3d& a = points[size_t(t[0])];
    const Vec3d e1 = points[size_t(t[1])] - a, e2 = points[size_t(t[2])] - a;
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2] || !(glm::length(glm::cross(e1, e2)) > 0.0)) ++n;
  }
  return n;
}

MemoryReport TriMesh::memory() const {
  MemoryReport m;
  m.ownedBytes = points.size() * sizeof(Vec3d) + triangles.size() * sizeof(triangles[0]);
  for (const MeshField& f : fields) m.ownedBytes += f.values.size() * sizeof(float);
  return m;
}

}  // namespace rs
