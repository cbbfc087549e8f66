// Helpers for render tests: build a scene from descriptions, render fast and reference.
#pragma once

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
  o.iso = iso;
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

}  // namespace rs::test
