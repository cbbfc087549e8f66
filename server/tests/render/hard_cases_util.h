// Shared by the hard-case suites (hard_cases_grid_test.cpp, hard_cases_tet_test.cpp): the
// object under test, explicit sets of parallel rays, hit counts and the debug switch.
#pragma once

#include <cmath>
#include <cstdlib>

#include "render/frame.h"
#include "render/ray_packet.h"
#include "render/scene.h"

namespace rs::hard_cases {

inline bool isSurface(RenderMode m) { return !isSemiTransparent(m); }

inline ObjectDesc objectOf(RenderMode mode, double iso) {
  ObjectDesc o;
  o.data = "hard case";
  o.mode = mode;
  o.iso.value = iso;
  return o;
}

inline size_t hits(const Frame& f) {
  size_t n = 0;
  for (size_t i = 0; i < f.pixelCount(); ++i) n += f.hit(i);
  return n;
}

// RAYSTREAM_HARD_CASES_LOG=1 prints the measured errors of every comparison.
inline bool logging() {
  static const bool on = std::getenv("RAYSTREAM_HARD_CASES_LOG") != nullptr;
  return on;
}

// Explicit parallel rays in the object's local frame (origin: its bounds' low corner):
// pixel (x, y) starts at o0 + x * dx + y * dy and goes along dir.
struct RaySet {
  const char* name;
  Vec3f dir, o0, dx, dy;
};

inline RayGen rayGen(const RaySet& s) {
  RayGen g;
  g.origin0 = s.o0;
  g.dOriginDx = s.dx;
  g.dOriginDy = s.dy;
  g.dir0 = s.dir;
  // +-0 components stay exactly what they are: x * (+-0) + (+-0) keeps the sign of dir.
  for (int a = 0; a < 3; ++a) g.dDirDx[a] = g.dDirDy[a] = std::copysign(0.0f, s.dir[a]);
  g.tNear = 0.0f;
  g.tFar = 100.0f;
  g.perspective = false;
  g.viewDir = glm::normalize(s.dir);
  return g;
}

}  // namespace rs::hard_cases
