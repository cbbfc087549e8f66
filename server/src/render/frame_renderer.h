// Renders a frame of several objects: tiles on a work queue over all cores (thesis
// 2.5.5), only inside each object's bounding viewport (2.5.4), results merged by depth.
#pragma once

#include <vector>

#include "math/camera.h"
#include "render/frame.h"
#include "render/object_renderer.h"

namespace rs {

inline constexpr int kMaxObjects = 16;  // objects per scene (per-pixel merge is on the stack)

struct RenderOptions {
  int tileSize = 32;  // pixels per tile side
  // Per-pixel far bound of every ray (linear depth, width x height of the camera, rows
  // from the top; +inf: none), or null. The client's local depth in the implicit merge
  // (thesis 2.5.3, done across the network): nothing behind it is in the frame.
  const float* farBound = nullptr;
};

// Merging, per pixel: opaque objects first, the nearest wins (as the thesis merges several
// ray casters); then semi-transparent objects are traced with the nearest opaque depth as
// their far bound (the implicit merge of thesis 2.5.3), sorted by depth and composited
// front to back (premultiplied "over") on top. Depth is that of the nearest fragment with
// alpha > 0.
// With options.farBound, every object is cut at the bound (opaque fragments beyond it are
// dropped, semi-transparent rays stop there).
// The image is cleared to transparent black; tiles are processed centre-out.
Frame renderFrame(const std::vector<const ObjectRenderer*>& objects, const Camera& camera,
                  const RenderOptions& options = {});

// Centre-out order of the tiles of a w x h tile grid (nearest the centre first).
std::vector<int> centreOutTileOrder(int tilesX, int tilesY);

}  // namespace rs
