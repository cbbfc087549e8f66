#include "accel/tet/tet_vector_field.h"

#include <algorithm>
#include <cmath>

#include "util/error.h"

namespace rs {

std::unique_ptr<TetVectorField> TetVectorField::make(std::shared_ptr<const TetMesh> mesh, const std::string& spec) {
  if (!mesh) throw Error("vector field: no tet mesh");
  const std::array<std::string, 3> names = vectorComponents(spec);
  std::array<const MeshField*, 3> fields{};
  std::string missing, have;
  for (const MeshField& f : mesh->fields) have += (have.empty() ? "'" : ", '") + f.name + "'";
  for (int i = 0; i < 3; ++i) {
    for (const MeshField& f : mesh->fields)
      if (f.name == names[size_t(i)]) fields[size_t(i)] = &f;
    if (!fields[size_t(i)]) missing += (missing.empty() ? "'" : ", '") + names[size_t(i)] + "'";
  }
  if (!missing.empty())
    throw errorf("vector field '", spec, "': '", mesh->source, "' has no field ", missing, " (fields: ", have, ")");
  std::unique_ptr<TetVectorField> f(new TetVectorField(TetLocator::build(mesh)));
  f->fields_ = fields;
  f->names_ = names;
  // P1: the largest speed of a tet lies at one of its vertices.
  for (size_t i = 0; i < mesh->points.size(); ++i) {
    const double x = fields[0]->values[i], y = fields[1]->values[i], z = fields[2]->values[i];
    const double s = std::sqrt(x * x + y * y + z * z);
    if (std::isfinite(s)) f->maxSpeed_ = std::max(f->maxSpeed_, s);
  }
  double volume = 0.0;
  for (const auto& t : mesh->tets) {
    const Vec3d a = mesh->points[size_t(t[0])];
    volume += std::abs(glm::dot(mesh->points[size_t(t[1])] - a, glm::cross(mesh->points[size_t(t[2])] - a, mesh->points[size_t(t[3])] - a))) / 6.0;
  }
  if (!mesh->tets.empty() && volume > 0.0) f->cell_ = std::cbrt(volume / double(mesh->tets.size()));
  return f;
}

TetVectorField::Sample TetVectorField::sample(const Vec3d& p, double, Vec3d& v, int32_t* hint) const {
  if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) return Sample::kNotFinite;
  int32_t tet = -1;
  std::array<double, 4> w{};
  if (!locator_.locate(p, tet, w, hint ? *hint : -1)) return Sample::kOutside;
  if (hint) *hint = tet;
  const auto& t = locator_.mesh().tets[size_t(tet)];
  for (int c = 0; c < 3; ++c) {
    double sum = 0.0;
    for (int k = 0; k < 4; ++k) {
      const double x = fields_[size_t(c)]->values[size_t(t[size_t(k)])];
      if (!std::isfinite(x)) return Sample::kNotFinite;
      sum += w[size_t(k)] * x;
    }
    v[c] = sum;
  }
  return Sample::kOk;
}

std::vector<Vec3d> TetVectorField::largest(const std::string& by, int n, int) const {
  const TetMesh& m = locator_.mesh();
  const MeshField* scalar = by.empty() || by == "speed" ? nullptr : &m.field(by);
  std::vector<std::pair<double, size_t>> values;
  for (size_t i = 0; i < m.points.size(); ++i) {
    double s;
    if (scalar) {
      s = scalar->values[i];
    } else {
      const double x = fields_[0]->values[i], y = fields_[1]->values[i], z = fields_[2]->values[i];
      s = std::sqrt(x * x + y * y + z * z);
    }
    if (std::isfinite(s)) values.emplace_back(-s, i);
  }
  const size_t k = std::min(values.size(), size_t(std::max(0, n)));
  std::partial_sort(values.begin(), values.begin() + std::ptrdiff_t(k), values.end());
  std::vector<Vec3d> out;
  for (size_t j = 0; j < k; ++j) out.push_back(m.points[values[j].second]);
  return out;
}

}  // namespace rs
