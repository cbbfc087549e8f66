// Vector and matrix types (GLM) used across the server, and an axis-aligned box.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include <glm/glm.hpp>

namespace rs {

using Vec2d = glm::dvec2;
using Vec3d = glm::dvec3;
using Vec4d = glm::dvec4;
using Vec3f = glm::vec3;
using Vec4f = glm::vec4;
using Mat4d = glm::dmat4;
using Mat3d = glm::dmat3;
using Vec3i = glm::ivec3;

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr float kInfF = std::numeric_limits<float>::infinity();

// Axis-aligned box; empty when lo > hi on any axis (the default).
struct Box3d {
  Vec3d lo{kInf};
  Vec3d hi{-kInf};

  bool empty() const { return lo.x > hi.x || lo.y > hi.y || lo.z > hi.z; }
  Vec3d size() const { return empty() ? Vec3d(0.0) : hi - lo; }
  Vec3d center() const { return 0.5 * (lo + hi); }
  double diagonal() const { return glm::length(size()); }
  void extend(const Vec3d& p) {
    lo = glm::min(lo, p);
    hi = glm::max(hi, p);
  }
  void extend(const Box3d& b) {
    if (b.empty()) return;
    extend(b.lo);
    extend(b.hi);
  }
  Box3d intersect(const Box3d& b) const { return {glm::max(lo, b.lo), glm::min(hi, b.hi)}; }
  bool contains(const Vec3d& p) const {
    return p.x >= lo.x && p.x <= hi.x && p.y >= lo.y && p.y <= hi.y && p.z >= lo.z && p.z <= hi.z;
  }
  Vec3d corner(int i) const {
    return {(i & 1) ? hi.x : lo.x, (i & 2) ? hi.y : lo.y, (i & 4) ? hi.z : lo.z};
  }
};

// A float ray direction with denormal components (|d| < FLT_MIN) set to 0: their reciprocals
// overflow to inf, and plane crossings (plane - o) * inf are NaN for a ray on the plane. Ray
// generation (render/ray_packet.h) and shadow rays pass their directions through this; the
// ray turns by less than 1e-38 radians.
inline Vec3f flushDenormals(Vec3f d) {
  for (int a = 0; a < 3; ++a)
    if (std::abs(d[a]) < std::numeric_limits<float>::min()) d[a] = 0.0f;
  return d;
}

// Slab test of the ray o + t*d against a box, intersected with [tMin, tMax].
// Direction components of +-0 are handled: the ray is inside the slab or misses it.
// Returns false when the clipped interval is empty.
inline bool clipRayToBox(const Vec3d& o, const Vec3d& d, const Box3d& box, double& tMin,
                         double& tMax) {
  for (int a = 0; a < 3; ++a) {
    if (d[a] == 0.0) {
      if (o[a] < box.lo[a] || o[a] > box.hi[a]) return false;
      continue;
    }
    const double inv = 1.0 / d[a];
    double t0 = (box.lo[a] - o[a]) * inv;
    double t1 = (box.hi[a] - o[a]) * inv;
    if (t0 > t1) std::swap(t0, t1);
    tMin = std::max(tMin, t0);
    tMax = std::min(tMax, t1);
  }
  return tMin <= tMax;
}

}  // namespace rs
