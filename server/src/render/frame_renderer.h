// Renders a frame of several objects: tiles on a work queue over all cores (thesis
// 2.5.5), only inside each object's bounding viewport (2.5.4), results merged by depth.
#pragma once

#include <atomic>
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
  // Thresholded screen interpolation (thesis 5.7.4.2), in 8-bit colour units; 0 = off
  // (every pixel ray cast). On: the four corner rays of every 4 x 4 pixel block of a tile
  // are cast first; the twelve pixels between them are interpolated bilinearly (colour,
  // depth, value) where the corners' premultiplied RGBA differ by less than this on every
  // channel, they agree on hit or miss, and their depths show no jump (see
  // kMaxDepthSlope); other blocks are ray cast. Per object, before the depth merge.
  int screenInterpolation = 0;
  // Checked before every tile (any thread may set it): once set, the remaining tiles are
  // skipped and the frame says stats.cancelled (a session drops a refinement frame when a
  // new camera arrives instead of making the new camera wait for it).
  const std::atomic<bool>* cancel = nullptr;
};

// Merging, per pixel: opaque objects first, the nearest wins (as the thesis merges several
// ray casters); then semi-transparent objects are traced with the nearest opaque depth as
// their far bound (the implicit merge of thesis 2.5.3), sorted by depth and composited
// front to back (premultiplied "over") on top. Depth is that of the nearest fragment with
// alpha > 0.
// With options.farBound, every object is cut at the bound (opaque fragments beyond it are
// dropped, semi-transparent rays stop there).
// The image is cleared to transparent black; tiles are processed centre-out.
// Screen interpolation (options.screenInterpolation > 0): a block whose corners all miss is
// left empty, so details thinner than the 3-pixel corner spacing can vanish there (tet mesh
// edges and iso lines keep their one-pixel width at the corners: RayGen::pixelStep).
Frame renderFrame(const std::vector<const ObjectRenderer*>& objects, const Camera& camera,
                  const RenderOptions& options = {});

// Centre-out order of the tiles of a w x h tile grid (nearest the centre first).
std::vector<int> centreOutTileOrder(int tilesX, int tilesY);

}  // namespace rs
