#include "data/tri_mesh.h"

#include <cmath>

#include <glm/glm.hpp>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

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

double TriMesh::meanEdge() const {
  if (triangles.empty()) return 0.0;
  const double sum = tbb::parallel_reduce(
      tbb::blocked_range<size_t>(0, triangles.size()), 0.0,
      [&](const tbb::blocked_range<size_t>& r, double s) {
        for (size_t t = r.begin(); t < r.end(); ++t)
          for (int c = 0; c < 3; ++c)
            s += glm::length(points[size_t(triangles[t][size_t(c)])] - points[size_t(triangles[t][size_t((c + 1) % 3)])]);
        return s;
      },
      std::plus<double>());
  return sum / (3.0 * double(triangles.size()));
}

std::vector<std::array<Vec3d, 3>> TriMesh::cornerNormals(double featureAngleDeg) const {
  const size_t nt = triangles.size(), np = points.size();
  // Area-weighted face normals (|cross| = twice the area).
  std::vector<Vec3d> face(nt);
  tbb::parallel_for(size_t(0), nt, [&](size_t t) {
    const auto& v = triangles[t];
    const Vec3d& a = points[size_t(v[0])];
    face[t] = glm::cross(points[size_t(v[1])] - a, points[size_t(v[2])] - a);
  });
  // The triangles around each point (compressed rows).
  std::vector<uint32_t> start(np + 1, 0);
  for (const auto& v : triangles)
    for (int32_t p : v) ++start[size_t(p) + 1];
  for (size_t i = 0; i < np; ++i) start[i + 1] += start[i];
  std::vector<uint32_t> around(start[np]);
  {
    std::vector<uint32_t> fill(start.begin(), start.end() - 1);
    for (size_t t = 0; t < nt; ++t)
      for (int32_t p : triangles[t]) around[fill[size_t(p)]++] = uint32_t(t);
  }
  const double cosLimit = std::cos(featureAngleDeg * M_PI / 180.0);
  std::vector<std::array<Vec3d, 3>> out(nt);
  tbb::parallel_for(size_t(0), nt, [&](size_t t) {
    const double len = glm::length(face[t]);
    for (int c = 0; c < 3; ++c) {
      if (!(len > 0.0)) {
        out[t][size_t(c)] = Vec3d(0.0);
        continue;
      }
      const Vec3d own = face[t] / len;
      Vec3d sum(0.0);
      const size_t p = size_t(triangles[t][size_t(c)]);
      for (uint32_t k = start[p]; k < start[p + 1]; ++k) {
        const Vec3d& f = face[around[k]];
        const double fl = glm::length(f);
        // The triangle itself always counts (it is within 0 degrees of itself).
        if (around[k] == t || (fl > 0.0 && glm::dot(f, own) >= cosLimit * fl)) sum += f;
      }
      const double sl = glm::length(sum);
      out[t][size_t(c)] = sl > 0.0 ? sum / sl : own;
    }
  });
  return out;
}

}  // namespace rs
