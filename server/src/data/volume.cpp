#include "data/volume.h"

#include <cmath>

#include <glm/glm.hpp>

#include "util/error.h"
#include "util/format.h"

namespace rs {

void Volume::setRegularGrid(const std::array<int64_t, 3>& d, const Vec3d& origin,
                            const Vec3d& spacing) {
  dims = d;
  for (int a = 0; a < 3; ++a) {
    planes[a].resize(size_t(std::max<int64_t>(d[a], 0)));
    for (int64_t i = 0; i < d[a]; ++i) planes[a][size_t(i)] = origin[a] + double(i) * spacing[a];
  }
}

Box3d Volume::bounds() const {
  Box3d b;
  if (planes[0].empty() || planes[1].empty() || planes[2].empty()) return b;
  b.lo = {planes[0].front(), planes[1].front(), planes[2].front()};
  b.hi = {planes[0].back(), planes[1].back(), planes[2].back()};
  return b;
}

bool Volume::regular(int axis) const {
  const auto& p = planes[axis];
  if (p.size() < 3) return true;
  const double step = (p.back() - p.front()) / double(p.size() - 1);
  const double tol = 1e-9 * std::abs(p.back() - p.front());
  for (size_t i = 0; i < p.size(); ++i)
    if (std::abs(p[i] - (p.front() + double(i) * step)) > tol) return false;
  return true;
}

double Volume::minCellSize() const {
  double m = kInf;
  for (int a = 0; a < 3; ++a)
    for (size_t i = 1; i < planes[a].size(); ++i) m = std::min(m, planes[a][i] - planes[a][i - 1]);
  return m;
}

int Volume::timeSteps() const {
  size_t n = 0;
  for (const Field& f : fields) n = std::max(n, f.steps.size());
  return int(n);
}

const Field& Volume::field(const std::string& name) const {
  if (fields.empty()) throw errorf("data set '", source, "' has no fields");
  if (name.empty()) return fields.front();
  for (const Field& f : fields)
    if (f.name == name) return f;
  std::string names;
  for (const Field& f : fields) names += (names.empty() ? "'" : ", '") + f.name + "'";
  throw errorf("data set '", source, "' has no field '", name, "' (fields: ", names, ")");
}

const FieldData& Volume::fieldStep(const std::string& name, int step) const {
  const Field& f = field(name);
  if (step < 0 || size_t(step) >= f.steps.size())
    throw errorf("field '", f.name, "' of '", source, "' has time steps 0..",
                 int(f.steps.size()) - 1, "; step ", step, " does not exist");
  return f.steps[size_t(step)];
}

void Volume::validate() const {
  for (int a = 0; a < 3; ++a) {
    if (dims[a] < 2)
      throw errorf("'", source, "': axis ", "xyz"[a], " has ", dims[a],
                   " points; a grid needs at least 2 per axis to have cells");
    if (planes[a].size() != size_t(dims[a]))
      throw errorf("'", source, "': axis ", "xyz"[a], " has ", planes[a].size(),
                   " plane coordinates for ", dims[a], " points");
    for (size_t i = 0; i < planes[a].size(); ++i) {
      if (!std::isfinite(planes[a][i]))
        throw errorf("'", source, "': axis ", "xyz"[a], " coordinate ", i, " is not finite");
      if (i > 0 && !(planes[a][i] > planes[a][i - 1]))
        throw errorf("'", source, "': axis ", "xyz"[a],
                     " coordinates must increase strictly (index ", i, ")");
    }
  }
  if (fields.empty()) throw errorf("'", source, "' has no fields");
  for (const Field& f : fields) {
    if (f.steps.empty()) throw errorf("'", source, "': field '", f.name, "' has no data");
    for (const FieldData& s : f.steps) {
      if (s.type() != f.type)
        throw errorf("'", source, "': field '", f.name, "' mixes scalar types across steps");
      if (s.count() != uint64_t(pointCount()))
        throw errorf("'", source, "': field '", f.name, "' has ", s.count(), " values for ",
                     pointCount(), " grid points");
    }
  }
}

MemoryReport Volume::memory() const {
  MemoryReport m;
  for (const auto& p : planes) m.ownedBytes += p.size() * sizeof(double);
  for (const Field& f : fields)
    for (const FieldData& s : f.steps) (s.mapped() ? m.mappedBytes : m.ownedBytes) += s.bytes();
  return m;
}

Box3d Volume::worldBounds() const {
  const Box3d b = bounds();
  if (!worldFromGrid) return b;
  Box3d w;
  for (int c = 0; c < 8; ++c) w.extend(Vec3d(*worldFromGrid * Vec4d(b.corner(c), 1.0)));
  return w;
}

Vec3d Volume::gridPoint(const Vec3d& world) const {
  if (!worldFromGrid) return world;
  // Rigid: the inverse is the transposed rotation.
  const Mat4d& m = *worldFromGrid;
  const Vec3d d = world - Vec3d(m[3]);
  return {glm::dot(Vec3d(m[0]), d), glm::dot(Vec3d(m[1]), d), glm::dot(Vec3d(m[2]), d)};
}

// A rigid transform from a 3 x 3 matrix and a translation: the matrix's nearest rotation
// (possibly improper: flips are kept) by the polar decomposition (Higham's iteration); `note`
// says how far the matrix was from one (scaling or shear beyond 1e-6).
Mat4d rigidTransform(const Mat3d& m, const Vec3d& t, std::string& note) {
  Mat3d r = m;
  const double det = glm::determinant(r);
  if (!(std::abs(det) > 1e-12) || !std::isfinite(det)) {
    note = "; the matrix is singular: identity used";
    r = Mat3d(1.0);
  } else {
    for (int it = 0; it < 50; ++it) {
      const Mat3d next = 0.5 * (r + glm::transpose(glm::inverse(r)));
      double change = 0.0;
      for (int c = 0; c < 3; ++c) change = std::max(change, glm::length(next[c] - r[c]));
      r = next;
      if (change < 1e-15) break;
    }
    double dev = 0.0;
    for (int c = 0; c < 3; ++c) dev = std::max(dev, glm::length(m[c] - r[c]));
    if (dev > 1e-6) note = "; its scaling / shear (" + formatNumber(dev) + ") left out: the nearest rotation is used";
  }
  Mat4d out(r);
  out[3] = Vec4d(t, 1.0);
  return out;
}

}  // namespace rs
