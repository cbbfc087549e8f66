#include "data/advection.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>

#include "util/error.h"

namespace rs {

std::array<std::string, 3> vectorComponents(const std::string& spec) {
  std::array<std::string, 3> names;
  const size_t comma = spec.find(',');
  if (comma == std::string::npos) {
    for (int i = 0; i < 3; ++i) names[size_t(i)] = spec + "[" + std::to_string(i) + "]";
    return names;
  }
  std::vector<std::string> parts;
  size_t start = 0;
  for (;;) {
    const size_t c = spec.find(',', start);
    parts.push_back(spec.substr(start, c == std::string::npos ? std::string::npos : c - start));
    if (c == std::string::npos) break;
    start = c + 1;
  }
  if (parts.size() != 3 || std::any_of(parts.begin(), parts.end(), [](const std::string& s) { return s.empty(); }))
    throw errorf("vector field '", spec, "': name one vector array (\"v\": its fields v[0], v[1], v[2]) or three "
                 "fields (\"vx,vy,vz\")");
  for (int i = 0; i < 3; ++i) names[size_t(i)] = parts[size_t(i)];
  return names;
}

GridVectorField GridVectorField::make(std::shared_ptr<const Volume> volume, const std::string& spec) {
  if (!volume) throw Error("vector field: no grid");
  GridVectorField f;
  const std::array<std::string, 3> names = vectorComponents(spec);
  std::string missing, have;
  for (const Field& x : volume->fields) have += (have.empty() ? "'" : ", '") + x.name + "'";
  for (int i = 0; i < 3; ++i) {
    const Field* found = nullptr;
    for (const Field& x : volume->fields)
      if (x.name == names[size_t(i)]) found = &x;
    if (!found) missing += (missing.empty() ? "'" : ", '") + names[size_t(i)] + "'";
    f.fields_[size_t(i)] = found;
  }
  if (!missing.empty())
    throw errorf("vector field '", spec, "': '", volume->source, "' has no field ", missing, " (fields: ", have, ")");
  f.steps_ = int(f.fields_[0]->steps.size());
  for (int i = 1; i < 3; ++i)
    if (int(f.fields_[size_t(i)]->steps.size()) != f.steps_)
      throw errorf("vector field '", spec, "': the components have different numbers of time steps");
  f.names_ = names;
  f.volume_ = std::move(volume);
  const Volume& g = *f.volume_;
  for (int a = 0; a < 3; ++a) {
    f.regular_[size_t(a)] = g.regular(a);
    f.lo_[size_t(a)] = g.planes[size_t(a)].front();
    f.invStep_[size_t(a)] = double(g.dims[size_t(a)] - 1) / (g.planes[size_t(a)].back() - g.planes[size_t(a)].front());
  }
  f.values_.resize(size_t(f.steps_));
  for (int s = 0; s < f.steps_; ++s)
    for (int c = 0; c < 3; ++c) {
      const FieldData& d = f.fields_[size_t(c)]->steps[size_t(s)];
      if (d.type() == ScalarType::kFloat32) {
        f.values_[size_t(s)][size_t(c)] = static_cast<const float*>(d.data());
      } else {
        std::vector<float> copy(size_t(g.pointCount()));
        for (size_t i = 0; i < copy.size(); ++i) copy[i] = float(d.valueAt(i));
        f.owned_.push_back(std::move(copy));
        f.values_[size_t(s)][size_t(c)] = f.owned_.back().data();
      }
    }
  // The largest speed over the grid points of every step (for the step size).
  const int64_t n = f.volume_->pointCount();
  for (int s = 0; s < f.steps_; ++s)
    for (int64_t i = 0; i < n; ++i) {
      const double x = f.fields_[0]->steps[size_t(s)].valueAt(uint64_t(i)),
                   y = f.fields_[1]->steps[size_t(s)].valueAt(uint64_t(i)),
                   z = f.fields_[2]->steps[size_t(s)].valueAt(uint64_t(i));
      const double speed = std::sqrt(x * x + y * y + z * z);
      if (std::isfinite(speed)) f.maxSpeed_ = std::max(f.maxSpeed_, speed);
    }
  return f;
}

GridVectorField::Sample GridVectorField::sampleStep(const Vec3d& p, int step, Vec3d& v) const {
  const Volume& g = *volume_;
  int64_t c[3];
  double w[3];
  for (int a = 0; a < 3; ++a) {
    const auto& pl = g.planes[size_t(a)];
    if (!std::isfinite(p[a])) return Sample::kNotFinite;
    if (!(p[a] >= pl.front() && p[a] <= pl.back())) return Sample::kOutside;
    const int64_t last = g.dims[size_t(a)] - 2;
    int64_t k = regular_[size_t(a)] ? int64_t((p[a] - lo_[size_t(a)]) * invStep_[size_t(a)])
                                    : int64_t(std::upper_bound(pl.begin(), pl.end(), p[a]) - pl.begin()) - 1;
    k = std::clamp<int64_t>(k, 0, last);
    c[a] = k;
    w[a] = (p[a] - pl[size_t(k)]) / (pl[size_t(k) + 1] - pl[size_t(k)]);
  }
  const int64_t nx = g.dims[0], nxy = g.dims[0] * g.dims[1];
  const int64_t base = c[0] + nx * c[1] + nxy * c[2];
  const int64_t off[8] = {0, 1, nx, nx + 1, nxy, nxy + 1, nxy + nx, nxy + nx + 1};
  double wt[8];
  for (int corner = 0; corner < 8; ++corner) {
    const int dx = corner & 1, dy = (corner >> 1) & 1, dz = corner >> 2;
    wt[corner] = (dx ? w[0] : 1.0 - w[0]) * (dy ? w[1] : 1.0 - w[1]) * (dz ? w[2] : 1.0 - w[2]);
  }
  for (int comp = 0; comp < 3; ++comp) {
    const float* f = values_[size_t(step)][size_t(comp)] + base;
    double sum = 0.0;
    for (int corner = 0; corner < 8; ++corner) {
      const double x = f[off[corner]];
      if (!std::isfinite(x)) return Sample::kNotFinite;
      sum += x * wt[corner];
    }
    v[comp] = sum;
  }
  return Sample::kOk;
}

GridVectorField::Sample GridVectorField::sample(const Vec3d& p, double t, Vec3d& v, int32_t*) const {
  if (steps_ == 1) return sampleStep(p, 0, v);
  const double tc = std::clamp(t, 0.0, double(steps_ - 1));
  const int s0 = std::min(int(std::floor(tc)), steps_ - 2);
  const double f = tc - s0;
  Vec3d a, b;
  if (const Sample r = sampleStep(p, s0, a); r != Sample::kOk) return r;
  if (f == 0.0) {
    v = a;
    return Sample::kOk;
  }
  if (const Sample r = sampleStep(p, s0 + 1, b); r != Sample::kOk) return r;
  v = a + f * (b - a);
  return Sample::kOk;
}

double advectionStep(const VectorField& field, const AdvectOptions& options) {
  if (!(options.stepCells > 0.0) || !std::isfinite(options.stepCells))
    throw errorf("advection: step_cells ", options.stepCells, " must be a positive number");
  if (!(field.maxSpeed() > 0.0)) return 0.0;  // a still field: tracers stay
  return options.stepCells * field.minCell() / field.maxSpeed();
}

VectorField::Sample rk4Step(const VectorField& field, Vec3d& p, double fieldTime, double dt, double stepTime,
                            int32_t* hint) {
  using S = VectorField::Sample;
  Vec3d k1, k2, k3, k4;
  const double h = 0.5 * dt;
  if (const S r = field.sample(p, fieldTime, k1, hint); r != S::kOk) return r;
  if (const S r = field.sample(p + h * k1, fieldTime + h * stepTime, k2, hint); r != S::kOk) return r;
  if (const S r = field.sample(p + h * k2, fieldTime + h * stepTime, k3, hint); r != S::kOk) return r;
  if (const S r = field.sample(p + dt * k3, fieldTime + dt * stepTime, k4, hint); r != S::kOk) return r;
  p += (dt / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
  return S::kOk;
}

std::vector<Track> advect(const VectorField& field, const std::vector<Vec3d>& seeds, const AdvectOptions& options) {
  using S = VectorField::Sample;
  if (options.steps < 0) throw errorf("advection: steps ", options.steps, " must be >= 0");
  if (options.keepEvery < 1) throw errorf("advection: keep_every ", options.keepEvery, " must be >= 1");
  if (!(options.stepTime > 0.0) || !std::isfinite(options.stepTime))
    throw errorf("advection: step_time ", options.stepTime, " must be a positive number");
  const double dt = advectionStep(field, options);
  std::vector<Track> tracks(seeds.size());
  tbb::parallel_for(size_t(0), seeds.size(), [&](size_t i) {
    Track& tr = tracks[i];
    Vec3d p = seeds[i];
    tr.points.push_back(p);
    Vec3d v;
    int32_t hint = -1;
    if (const S r = field.sample(p, options.startTime, v, &hint); r != S::kOk) {
      tr.end = r == S::kOutside ? Track::End::kLeft : Track::End::kNotFinite;
      return;
    }
    if (dt == 0.0) {
      tr.end = Track::End::kStill;
      return;
    }
    for (int s = 0; s < options.steps; ++s) {
      const S r = rk4Step(field, p, options.startTime + s * dt * options.stepTime, dt, options.stepTime, &hint);
      if (r != S::kOk) {
        tr.end = r == S::kOutside ? Track::End::kLeft : Track::End::kNotFinite;
        if (tr.points.back() != p) tr.points.push_back(p);
        return;
      }
      if ((s + 1) % options.keepEvery == 0 || s + 1 == options.steps) tr.points.push_back(p);
    }
    tr.end = Track::End::kSteps;
  });
  return tracks;
}

double GridVectorField::speedAt(int64_t i, int step) const {
  const auto& v = values_[size_t(std::clamp(step, 0, steps_ - 1))];
  const double x = v[0][i], y = v[1][i], z = v[2][i];
  return std::sqrt(x * x + y * y + z * z);
}

std::vector<Vec3d> seedsAtLargest(const VectorField& field, const std::string& by, int n, int step) {
  return field.largest(by, n, step);
}

std::vector<Vec3d> GridVectorField::largest(const std::string& by, int n, int step) const {
  const GridVectorField& field = *this;
  const Volume& g = field.volume();
  const int64_t count = g.pointCount();
  const FieldData* scalar = nullptr;
  if (!by.empty() && by != "speed") scalar = &g.fieldStep(by, std::clamp(step, 0, std::max(0, int(g.field(by).steps.size()) - 1)));
  std::vector<std::pair<double, int64_t>> values;
  values.reserve(size_t(count));
  for (int64_t i = 0; i < count; ++i) {
    const double v = scalar ? scalar->valueAt(uint64_t(i)) : field.speedAt(i, step);
    if (std::isfinite(v)) values.emplace_back(-v, i);
  }
  const size_t k = std::min(values.size(), size_t(std::max(0, n)));
  std::partial_sort(values.begin(), values.begin() + std::ptrdiff_t(k), values.end());
  std::vector<Vec3d> seeds;
  const int64_t nx = g.dims[0], ny = g.dims[1];
  for (size_t j = 0; j < k; ++j) {
    const int64_t i = values[j].second;
    seeds.push_back(Vec3d(g.planes[0][size_t(i % nx)], g.planes[1][size_t((i / nx) % ny)], g.planes[2][size_t(i / (nx * ny))]));
  }
  return seeds;
}

std::vector<Vec3d> seedsOnPlane(const Box3d& box, const Vec3d& origin, const Vec3d& normal, int n) {
  const double len = glm::length(normal);
  if (!(len > 0.0) || !std::isfinite(len)) throw Error("seeds.plane.normal: must be a non-zero vector");
  const Vec3d nn = normal / len;
  // Tangents u, v of the plane; the box's corners projected on them bound the lattice.
  const Vec3d helper = std::abs(nn.x) < 0.9 ? Vec3d(1, 0, 0) : Vec3d(0, 1, 0);
  const Vec3d u = glm::normalize(glm::cross(nn, helper)), v = glm::cross(nn, u);
  double u0 = kInf, u1 = -kInf, v0 = kInf, v1 = -kInf;
  for (int c = 0; c < 8; ++c) {
    const Vec3d corner((c & 1) ? box.hi.x : box.lo.x, (c & 2) ? box.hi.y : box.lo.y, (c & 4) ? box.hi.z : box.lo.z);
    const Vec3d d = corner - origin;
    u0 = std::min(u0, glm::dot(d, u)), u1 = std::max(u1, glm::dot(d, u));
    v0 = std::min(v0, glm::dot(d, v)), v1 = std::max(v1, glm::dot(d, v));
  }
  const double slack = 1e-12 * std::max(1.0, glm::length(box.size()));
  const auto inside = [&](const Vec3d& p) {
    for (int a = 0; a < 3; ++a)
      if (p[a] < box.lo[a] - slack || p[a] > box.hi[a] + slack) return false;
    return true;
  };
  std::vector<Vec3d> points;
  if (n <= 0) return points;
  // Refine the lattice until at least n of its points lie inside; then take n evenly.
  for (int64_t k = int64_t(std::ceil(std::sqrt(double(n)))); k <= 16 * int64_t(std::ceil(std::sqrt(double(n)))) + 16; k = k * 5 / 4 + 1) {
    points.clear();
    for (int64_t j = 0; j < k; ++j)
      for (int64_t i = 0; i < k; ++i) {
        const Vec3d p = origin + u * (u0 + (u1 - u0) * (i + 0.5) / double(k)) + v * (v0 + (v1 - v0) * (j + 0.5) / double(k));
        if (inside(p)) points.push_back(p);
      }
    if (points.size() >= size_t(n)) break;
  }
  if (points.size() <= size_t(n)) return points;
  std::vector<Vec3d> out;
  for (int i = 0; i < n; ++i) out.push_back(points[size_t(double(i) * double(points.size()) / n)]);
  return out;
}

const char* trackEndName(Track::End e) {
  switch (e) {
    case Track::End::kSteps: return "steps";
    case Track::End::kLeft: return "left";
    case Track::End::kNotFinite: return "not_finite";
    case Track::End::kStill: return "still";
  }
  return "?";
}

}  // namespace rs
