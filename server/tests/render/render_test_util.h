// Helpers for render tests: build a scene from descriptions, render fast and reference.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <vector>

#include "render/frame_renderer.h"
#include "render/metrics.h"
#include "render/reference/reference_renderer.h"
#include "render/scene_builder.h"

namespace rs::test {

// Trees shared across the tests of one binary, like the data (one build per variant).
inline AccelCache& accelCache() {
  static AccelCache cache;
  return cache;
}

struct Rendered {
  Frame fast, reference;
  FrameError error;
  Camera camera;
};

inline ObjectDesc object(const std::string& data, RenderMode mode, double iso = 0.5) {
  ObjectDesc o;
  o.data = data;
  o.mode = mode;
  o.iso.value = iso;
  o.accel = AccelKind::kNone;
  return o;
}

inline Rendered renderBoth(const SceneDesc& desc, const Camera& camera, int tileSize = 16,
                           const float* farBound = nullptr) {
  static DataCache cache;  // generated volumes shared across tests of one binary
  BuiltScene scene = loadScene(desc, cache);
  makeRenderers(scene, accelCache());
  auto refs = makeReferenceObjects(scene);
  std::vector<const ReferenceObject*> refPtrs;
  for (const auto& r : refs) refPtrs.push_back(r.get());
  RenderOptions options;
  options.tileSize = tileSize;
  options.farBound = farBound;
  Rendered out{renderFrame(scene.objects(), camera, options), renderReference(refPtrs, camera, farBound), {},
               camera};
  double cell = kInf, range = 1.0;
  for (size_t i = 0; i < scene.data.size(); ++i) {
    if (!scene.data[i].volume) continue;
    cell = std::min(cell, scene.data[i].volume->minCellSize());
    const ValueRange& r = scene.data[i].volume->fieldStep(desc.objects[i].field, desc.objects[i].timeStep).range();
    if (i == 0) range = std::max(1e-30, r.max - r.min);
  }
  out.error = compareFrames(out.fast, out.reference, camera, cell, range);
  return out;
}

inline Rendered renderBoth(const ObjectDesc& object, const Camera& camera) {
  SceneDesc desc;
  desc.objects = {object};
  return renderBoth(desc, camera);
}

// Explicit rays instead of a camera's, for directions a camera cannot make exactly (components
// of +0, -0, 1e-30): pixel (x, y) of a w x h frame is the ray gen.ray(x, y) in the object's
// local frame, t in [gen.tNear, gen.tFar]. Choose values that float sums and products keep
// exact (multiples of powers of two), so that both renderers trace the same rays whether or
// not the compiler fuses the packet's multiply-adds.
inline Frame traceRaysFast(const ObjectRenderer& object, const RayGen& gen, int w, int h) {
  const size_t n = size_t(w) * size_t(h);
  std::vector<float> depth(n, kInfF), rgba(n * 4, 0.0f), value(n, std::numeric_limits<float>::quiet_NaN());
  TileFragments out;
  out.stride = w;
  out.depth = depth.data();
  out.rgba = rgba.data();
  out.value = value.data();
  object.renderTile(gen, PixelRect{0, 0, w, h}, out);
  Frame f;
  f.resize(w, h);
  for (size_t i = 0; i < n; ++i) {
    if (!(rgba[i * 4 + 3] > 0.0f) || !(depth[i] < kInfF)) continue;  // as renderFrame: alpha 0 is no fragment
    f.depth[i] = depth[i];
    f.value[i] = value[i];
    for (size_t c = 0; c < 4; ++c) f.rgba[i * 4 + c] = uint8_t(std::lround(std::clamp(rgba[i * 4 + c], 0.0f, 1.0f) * 255.0f));
  }
  f.stats.rays = out.rays;
  f.stats.lostRays = out.lostRays;
  return f;
}

// The same rays through the reference: in double, in the world frame (localOrigin + the float
// local ray), with the direction the fast path traces (denormal components flushed to 0,
// render/ray_packet.h).
inline Frame traceRaysReference(const ReferenceObject& object, const RayGen& gen, const Vec3d& localOrigin, int w,
                                int h) {
  Frame f;
  f.resize(w, h);
  RefView view;
  view.viewDir = glm::normalize(Vec3d(gen.viewDir));
  view.perspective = gen.perspective;
  view.pixelDir = glm::length(Vec3d(gen.dDirDx));
  view.pixelOrigin = glm::length(Vec3d(gen.dOriginDx));
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      Vec3f o, d;
      gen.ray(x, y, o, d);
      const RefFragment frag =
          object.trace(Ray3d{localOrigin + Vec3d(o), Vec3d(flushDenormals(d))}, gen.tNear, gen.tFar, view);
      if (!(frag.t < kInf && frag.rgba.a > 0.0)) continue;
      const size_t i = size_t(y) * size_t(w) + size_t(x);
      f.depth[i] = float(frag.t);
      f.value[i] = float(frag.value);
      for (int c = 0; c < 4; ++c)
        f.rgba[i * 4 + size_t(c)] = uint8_t(std::lround(std::clamp(frag.rgba[c], 0.0, 1.0) * 255.0));
    }
  return f;
}

// Debug output of a fast frame against its reference: the first pixels whose hit differs,
// then the pixel of the largest colour difference (RGBA and depth of both).
inline void printFrameDifferences(const Frame& fast, const Frame& ref, int maxPixels = 6) {
  const size_t w = size_t(fast.width);
  int shown = 0;
  for (size_t i = 0; i < fast.pixelCount() && shown < maxPixels; ++i)
    if (fast.hit(i) != ref.hit(i))
      std::printf("    pixel %zu,%zu: fast %s (t %g), reference %s (t %g)\n", i % w, i / w,
                  fast.hit(i) ? "hit" : "miss", double(fast.depth[i]), ref.hit(i) ? "hit" : "miss",
                  double(ref.depth[i])),
          ++shown;
  size_t worst = 0;
  int worstDiff = -1;
  for (size_t i = 0; i < fast.pixelCount(); ++i)
    for (size_t c = 0; c < 4; ++c) {
      const int diff = std::abs(int(fast.rgba[i * 4 + c]) - int(ref.rgba[i * 4 + c]));
      if (diff > worstDiff) worstDiff = diff, worst = i;
    }
  const uint8_t* a = &fast.rgba[worst * 4];
  const uint8_t* b = &ref.rgba[worst * 4];
  std::printf("    largest colour difference %d at pixel %zu,%zu: fast %d %d %d %d t %g, reference %d %d %d %d t %g\n",
              worstDiff, worst % w, worst / w, a[0], a[1], a[2], a[3], double(fast.depth[worst]), b[0], b[1], b[2],
              b[3], double(ref.depth[worst]));
}

}  // namespace rs::test
