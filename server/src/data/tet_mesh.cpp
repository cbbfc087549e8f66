#include "data/tet_mesh.h"

#include <algorithm>
#include <limits>

#include <tbb/parallel_sort.h>

#include "util/error.h"

namespace rs {

ValueRange MeshField::range() const {
  ValueRange r{std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity(),
               0};
  for (float v : values) {
    if (!std::isfinite(v)) {
      ++r.nonFinite;
      continue;
    }
    r.min = std::min(r.min, double(v));
    r.max = std::max(r.max, double(v));
  }
  return r;
}

Box3d TetMesh::bounds() const { return pointBounds(points); }

const MeshField& TetMesh::field(const std::string& name) const {
  return fieldByName(fields, "mesh '" + source + "'", name);
}

void TetMesh::buildNeighbors() {
  // Key: the face's three vertex ids sorted, packed with the (tet, face) it came from.
  struct FaceRef {
    std::array<int32_t, 3> v;
    int32_t tet;
    int8_t face;
  };
  std::vector<FaceRef> faces;
  faces.reserve(tets.size() * 4);
  for (size_t t = 0; t < tets.size(); ++t) {
    // A tet that repeats a vertex has no volume: its faces are left out, or they would make
    // the real faces they coincide with shared by three tets and leave those unmatched
    // (hard case: duplicate vertex ids, which opened cracks for volume rays).
    std::array<int32_t, 4> ids = tets[t];
    std::sort(ids.begin(), ids.end());
    if (std::adjacent_find(ids.begin(), ids.end()) != ids.end()) continue;
    for (int f = 0; f < 4; ++f) {
      std::array<int32_t, 3> v;
      int k = 0;
      for (int i = 0; i < 4; ++i)
        if (i != f) v[size_t(k++)] = tets[t][size_t(i)];
      std::sort(v.begin(), v.end());
      faces.push_back({v, int32_t(t), int8_t(f)});
    }
  }
  tbb::parallel_sort(faces.begin(), faces.end(), [](const FaceRef& a, const FaceRef& b) {
    return a.v != b.v ? a.v < b.v : a.tet < b.tet;
  });
  neighbors.assign(tets.size(), {-1, -1, -1, -1});
  size_t nonManifold = 0;
  for (size_t i = 0; i < faces.size();) {
    size_t j = i + 1;
    while (j < faces.size() && faces[j].v == faces[i].v) ++j;
    if (j - i == 2) {
      neighbors[size_t(faces[i].tet)][size_t(faces[i].face)] = faces[i + 1].tet;
      neighbors[size_t(faces[i + 1].tet)][size_t(faces[i + 1].face)] = faces[i].tet;
    } else if (j - i > 2) {
      ++nonManifold;
    }
    i = j;
  }
  if (nonManifold > 0)
    notes.push_back(std::to_string(nonManifold) +
                    " faces are shared by more than two tets; left without neighbours");
}

void TetMesh::validate() const {
  if (tets.empty()) throw errorf("mesh '", source, "' has no tetrahedra");
  for (size_t i = 0; i < points.size(); ++i)
    if (!std::isfinite(points[i].x) || !std::isfinite(points[i].y) || !std::isfinite(points[i].z))
      throw errorf("mesh '", source, "': point ", i, " has a non-finite coordinate");
  const int64_t n = int64_t(points.size());
  for (size_t t = 0; t < tets.size(); ++t)
    for (int32_t v : tets[t])
      if (v < 0 || v >= n)
        throw errorf("mesh '", source, "': tet ", t, " references point ", v, " of ", n);
  for (const MeshField& f : fields)
    if (f.values.size() != points.size())
      throw errorf("mesh '", source, "': field '", f.name, "' has ", f.values.size(),
                   " values for ", points.size(), " points");
  if (!regions.empty() && regions.size() != tets.size())
    throw errorf("mesh '", source, "': ", regions.size(), " region ids for ", tets.size(), " tets");
  if (!neighbors.empty() && neighbors.size() != tets.size())
    throw errorf("mesh '", source, "': neighbour table size does not match the tets");
}

double TetMesh::signedVolume(size_t t) const {
  const auto& c = tets[t];
  const Vec3d a = points[size_t(c[0])], b = points[size_t(c[1])], d = points[size_t(c[2])],
              e = points[size_t(c[3])];
  return glm::dot(glm::cross(b - a, d - a), e - a) / 6.0;
}

MemoryReport TetMesh::memory() const {
  MemoryReport m;
  m.ownedBytes += points.size() * sizeof(Vec3d);
  m.ownedBytes += tets.size() * sizeof(tets[0]);
  m.ownedBytes += neighbors.size() * sizeof(neighbors[0]);
  m.ownedBytes += regions.size() * sizeof(int32_t);
  for (const MeshField& f : fields) m.ownedBytes += f.values.size() * sizeof(float);
  return m;
}

}  // namespace rs
