#include "data/generators/generators.h"

#include <cmath>
#include <functional>
#include <map>
#include <numbers>

#include <tbb/parallel_for.h>

#include "util/error.h"

namespace rs {
namespace {

struct Spec {
  std::string name;
  std::string size;
  std::map<std::string, std::string> options;
};

Spec parseSpec(const std::string& spec) {
  // gen:NAME:SIZE[:opts]
  Spec s;
  const std::string body = spec.substr(4);
  const size_t c1 = body.find(':');
  s.name = body.substr(0, c1);
  if (c1 == std::string::npos)
    throw errorf("generator '", spec, "': missing size (gen:NAME:SIZE, e.g. gen:sphere:64)");
  const size_t c2 = body.find(':', c1 + 1);
  s.size = body.substr(c1 + 1, c2 == std::string::npos ? std::string::npos : c2 - c1 - 1);
  if (c2 != std::string::npos) {
    std::string opts = body.substr(c2 + 1);
    size_t pos = 0;
    while (pos <= opts.size()) {
      const size_t comma = opts.find(',', pos);
      const std::string kv = opts.substr(pos, comma == std::string::npos ? std::string::npos : comma - pos);
      const size_t eq = kv.find('=');
      if (eq == std::string::npos || eq == 0)
        throw errorf("generator '", spec, "': option '", kv, "' is not key=value");
      s.options[kv.substr(0, eq)] = kv.substr(eq + 1);
      if (comma == std::string::npos) break;
      pos = comma + 1;
    }
  }
  return s;
}

int64_t parseInt(const std::string& spec, const std::string& text, int64_t lo, int64_t hi,
                 const char* what) {
  size_t used = 0;
  int64_t v = 0;
  try {
    v = std::stoll(text, &used);
  } catch (...) {
    used = 0;
  }
  if (used != text.size() || text.empty() || v < lo || v > hi)
    throw errorf("generator '", spec, "': ", what, " '", text, "' must be an integer in ", lo, "..", hi);
  return v;
}

double parseDouble(const std::string& spec, const std::string& text, const char* what) {
  size_t used = 0;
  double v = 0;
  try {
    v = std::stod(text, &used);
  } catch (...) {
    used = 0;
  }
  if (used != text.size() || text.empty() || !std::isfinite(v))
    throw errorf("generator '", spec, "': ", what, " '", text, "' must be a finite number");
  return v;
}

std::array<int64_t, 3> parseDims(const std::string& spec, const std::string& size) {
  std::array<int64_t, 3> d{};
  const size_t x1 = size.find('x');
  if (x1 == std::string::npos) {
    d[0] = d[1] = d[2] = parseInt(spec, size, 2, 65536, "size");
    return d;
  }
  const size_t x2 = size.find('x', x1 + 1);
  if (x2 == std::string::npos)
    throw errorf("generator '", spec, "': size '", size, "' must be N or NXxNYxNZ");
  d[0] = parseInt(spec, size.substr(0, x1), 2, 65536, "size");
  d[1] = parseInt(spec, size.substr(x1 + 1, x2 - x1 - 1), 2, 65536, "size");
  d[2] = parseInt(spec, size.substr(x2 + 1), 2, 65536, "size");
  return d;
}

// A volume generator evaluates f(x, y, z, t) on [-1, 1]^3 (t in [0, 1] over time steps),
// or directly on grid indices for the discrete patterns.
struct VolumeGen {
  std::function<double(double, double, double, double)> f;
  bool labels = false;  // values are label ids, stored as is (uint8 by default)
  std::function<double(int64_t, int64_t, int64_t, const std::array<int64_t, 3>&)> discrete;
};

// Time steps shift the phase of the rings (t = 0: the classic function).
double marschnerLobb(double x, double y, double z, double t = 0.0) {
  constexpr double fM = 6.0, alpha = 0.25;
  const double pi = std::numbers::pi;
  const double r = std::sqrt(x * x + y * y);
  const double rho = std::cos(2.0 * pi * fM * std::cos(pi * r / 2.0) + 2.0 * pi * t);
  return (1.0 - std::sin(pi * z / 2.0) + alpha * (1.0 + rho)) / (2.0 * (1.0 + alpha));
}

VolumeGen volumeGenerator(const std::string& spec, const std::string& name,
                          const std::map<std::string, std::string>& options) {
  VolumeGen g;
  if (name == "marschner-lobb") {
    g.f = [](double x, double y, double z, double t) { return marschnerLobb(x, y, z, t); };
  } else if (name == "sphere") {
    // The centre moves along x over time so time steps differ.
    g.f = [](double x, double y, double z, double t) {
      const double cx = 0.25 * std::sin(2.0 * std::numbers::pi * t);
      return std::sqrt((x - cx) * (x - cx) + y * y + z * z);
    };
  } else if (name == "ramp") {
    const std::string dir = options.count("dir") ? options.at("dir") : "x";
    if (dir != "x" && dir != "y" && dir != "z")
      throw errorf("generator '", spec, "': dir '", dir, "' must be x, y or z");
    const int axis = dir[0] - 'x';
    g.f = [axis](double x, double y, double z, double) {
      const double p[3] = {x, y, z};
      return (p[axis] + 1.0) * 0.5;
    };
  } else if (name == "plateau") {
    g.f = [](double x, double y, double z, double) {
      const double r = std::sqrt(x * x + y * y + z * z);
      return r < 0.3 ? r + 0.2 : (r < 0.6 ? 0.5 : r - 0.1);
    };
  } else if (name == "sheet") {
    g.discrete = [](int64_t, int64_t, int64_t k, const std::array<int64_t, 3>& d) {
      return k == d[2] / 2 ? 1.0 : 0.0;
    };
  } else if (name == "mask") {
    // Boolean: a ball of radius 0.6 and a smaller one touching it.
    g.f = [](double x, double y, double z, double) {
      const double a = std::sqrt(x * x + y * y + z * z);
      const double b = std::sqrt((x - 0.55) * (x - 0.55) + (y - 0.4) * (y - 0.4) + z * z);
      return a < 0.6 || b < 0.3 ? 1.0 : 0.0;
    };
  } else if (name == "labels") {
    // Label field: shells by radius, 1 + floor(r / 0.9 * count), 0 outside r = 0.9.
    int count = 8;
    if (options.count("count")) {
      const std::string& c = options.at("count");
      count = std::atoi(c.c_str());
      if (count < 1 || count > 250) throw errorf("generator '", spec, "': count '", c, "' must be in 1..250");
    }
    g.f = [count](double x, double y, double z, double) {
      const double r = std::sqrt(x * x + y * y + 0.7 * z * z);
      return r < 0.9 ? 1.0 + std::floor(r / 0.9 * count) : 0.0;
    };
    g.labels = true;
  } else if (name == "checker") {
    g.discrete = [](int64_t i, int64_t j, int64_t k, const std::array<int64_t, 3>&) {
      return double((i + j + k) & 1);
    };
  } else {
    return g;
  }
  return g;
}

template <typename T>
T quantize(double v) {
  if constexpr (std::is_floating_point_v<T>) {
    return T(v);
  } else {
    // [0, 1] onto the type's full range (int16: [-32768, 32767]).
    const double lo = double(std::numeric_limits<T>::lowest()), hi = double(std::numeric_limits<T>::max());
    const double x = lo + std::clamp(v, 0.0, 1.0) * (hi - lo);
    return T(std::lround(x));
  }
}

Volume generateVolume(const std::string& spec, const Spec& s, const VolumeGen& gen,
                      const LoadOptions& options) {
  const std::array<int64_t, 3> dims = parseDims(spec, s.size);
  ScalarType type = gen.labels ? ScalarType::kUint8 : ScalarType::kFloat32;
  int steps = 1;
  bool nonuniform = false;
  double scale = 1.0, shift = 0.0;
  for (const auto& [key, value] : s.options) {
    if (key == "type") {
      const auto t = parseScalarType(value);
      if (!t) throw errorf("generator '", spec, "': type '", value, "' is not one of ", kScalarTypeNames);
      type = *t;
    } else if (key == "steps") {
      steps = int(parseInt(spec, value, 1, 1000, "steps"));
    } else if (key == "grid") {
      if (value != "uniform" && value != "nonuniform")
        throw errorf("generator '", spec, "': grid '", value, "' must be uniform or nonuniform");
      nonuniform = value == "nonuniform";
    } else if (key == "scale") {
      scale = parseDouble(spec, value, "scale");
      if (!(scale > 0.0)) throw errorf("generator '", spec, "': scale must be > 0");
    } else if (key == "origin") {
      shift = parseDouble(spec, value, "origin");
    } else if (key != "dir" && key != "count") {
      throw errorf("generator '", spec, "': unknown option '", key,
                   "' (allowed: type, steps, grid, scale, origin", s.name == "ramp" ? ", dir" : "", ")");
    }
  }
  const uint64_t bytes = uint64_t(dims[0]) * uint64_t(dims[1]) * uint64_t(dims[2]) *
                         scalarSize(type) * uint64_t(steps);
  if (bytes > options.budget())
    throw BudgetError(errorf("generator '", spec, "' would need ", bytes, " bytes, over the memory budget of ",
                             options.budget()).what());

  Volume vol;
  vol.source = spec;
  vol.dims = dims;
  // Normalised coordinates in [-1, 1] per axis; nonuniform grading u -> u * |u| keeps the
  // ends fixed and makes cells at the centre 3x smaller than at the border.
  std::array<std::vector<double>, 3> unit;
  for (int a = 0; a < 3; ++a) {
    unit[size_t(a)].resize(size_t(dims[size_t(a)]));
    for (int64_t i = 0; i < dims[size_t(a)]; ++i) {
      double u = -1.0 + 2.0 * double(i) / double(dims[size_t(a)] - 1);
      if (nonuniform) u = 0.5 * (u + u * std::abs(u));  // blend: still strictly increasing
      unit[size_t(a)][size_t(i)] = u;
    }
    vol.planes[size_t(a)].resize(unit[size_t(a)].size());
    for (size_t i = 0; i < unit[size_t(a)].size(); ++i)
      vol.planes[size_t(a)][i] = shift + scale * unit[size_t(a)][i];
  }
  Field field{"value", type, {}};
  for (int step = 0; step < steps; ++step) {
    const double t = steps > 1 ? double(step) / double(steps) : 0.0;
    FieldData data = FieldData::allocate(type, uint64_t(vol.pointCount()));
    visitScalar(type, [&](auto tag) {
      using T = decltype(tag);
      T* out = static_cast<T*>(data.mutableData());
      tbb::parallel_for(int64_t(0), dims[2], [&](int64_t k) {
        for (int64_t j = 0; j < dims[1]; ++j)
          for (int64_t i = 0; i < dims[0]; ++i) {
            const double v = gen.discrete ? gen.discrete(i, j, k, dims)
                                          : gen.f(unit[0][size_t(i)], unit[1][size_t(j)],
                                                  unit[2][size_t(k)], t);
            out[(k * dims[1] + j) * dims[0] + i] = gen.labels ? T(v) : quantize<T>(v);
          }
      });
    });
    field.steps.push_back(std::move(data));
  }
  vol.fields.push_back(std::move(field));
  vol.validate();
  return vol;
}

TetMesh generateTetCube(const std::string& spec, const Spec& s, const LoadOptions& options) {
  const int q = int(parseInt(spec, s.size, 0, 9, "level Q"));
  double shift = 0.0;  // origin=X: the cube is [X, X + 1]^3 (the field stays the unshifted one)
  for (const auto& [key, value] : s.options) {
    if (key != "origin") throw errorf("generator '", spec, "': unknown option '", key, "' (allowed: origin)");
    shift = parseDouble(spec, value, "origin");
  }
  const int64_t n = int64_t(1) << q;  // sub-cubes per axis
  const int64_t np = n + 1;
  const uint64_t tets = uint64_t(n * n * n) * 5;
  if (tets * 64 + uint64_t(np * np * np) * 28 > options.budget())
    throw BudgetError(errorf("generator '", spec, "' would exceed the memory budget of ", options.budget(), " bytes").what());
  TetMesh mesh;
  mesh.source = spec;
  mesh.points.resize(size_t(np * np * np));
  MeshField dist{"distance", std::vector<float>(mesh.points.size())};
  for (int64_t k = 0; k < np; ++k)
    for (int64_t j = 0; j < np; ++j)
      for (int64_t i = 0; i < np; ++i) {
        const size_t id = size_t((k * np + j) * np + i);
        const Vec3d unit = Vec3d(double(i), double(j), double(k)) / double(n);
        mesh.points[id] = unit + Vec3d(shift);
        dist.values[id] = float(glm::length(unit));
      }
  // Cube corner c = i + 2j + 4k. Even sub-cubes: central tet on the odd corners; odd
  // sub-cubes: on the even corners. Neighbouring cubes then cut shared faces along the
  // same diagonal.
  static const int kEven[5][4] = {{1, 2, 4, 7}, {0, 1, 2, 4}, {3, 1, 2, 7}, {5, 1, 4, 7}, {6, 2, 4, 7}};
  static const int kOdd[5][4] = {{0, 3, 5, 6}, {1, 0, 3, 5}, {2, 0, 3, 6}, {4, 0, 5, 6}, {7, 3, 5, 6}};
  mesh.tets.reserve(tets);
  for (int64_t k = 0; k < n; ++k)
    for (int64_t j = 0; j < n; ++j)
      for (int64_t i = 0; i < n; ++i) {
        int32_t corner[8];
        for (int c = 0; c < 8; ++c)
          corner[c] = int32_t(((k + ((c >> 2) & 1)) * np + j + ((c >> 1) & 1)) * np + i + (c & 1));
        const auto& pattern = ((i + j + k) & 1) ? kOdd : kEven;
        for (const auto& t : pattern) {
          std::array<int32_t, 4> tet{corner[t[0]], corner[t[1]], corner[t[2]], corner[t[3]]};
          mesh.tets.push_back(tet);
          if (mesh.signedVolume(mesh.tets.size() - 1) < 0.0) std::swap(mesh.tets.back()[2], mesh.tets.back()[3]);
        }
      }
  mesh.fields.push_back(std::move(dist));
  mesh.validate();
  mesh.buildNeighbors();
  return mesh;
}

}  // namespace

bool isGeneratorSpec(const std::string& spec) { return spec.rfind("gen:", 0) == 0; }

DataSet generate(const std::string& spec, const LoadOptions& options) {
  const Spec s = parseSpec(spec);
  DataSet out;
  if (s.name == "tetcube") {
    out.mesh = std::make_shared<TetMesh>(generateTetCube(spec, s, options));
    return out;
  }
  const VolumeGen gen = volumeGenerator(spec, s.name, s.options);
  if (!gen.f && !gen.discrete)
    throw errorf("unknown generator '", s.name, "' in '", spec,
                 "' (volumes: marschner-lobb, sphere, ramp, plateau, sheet, checker, mask, labels; meshes: tetcube)");
  out.volume = std::make_shared<Volume>(generateVolume(spec, s, gen, options));
  return out;
}

}  // namespace rs
