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
  RayGen g = RayGen::parallel(s.o0, s.dx, s.dy, s.dir);
  g.tNear = 0.0f;
  g.tFar = 100.0f;
  return g;
}

}  // namespace rs::hard_cases
