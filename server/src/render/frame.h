// A rendered frame: premultiplied RGBA8 colour, float linear depth, per-pixel value, stats.
#pragma once

#include <cstdint>
#include <vector>

#include "math/bounding_viewport.h"

namespace rs {

struct FrameStats {
  double ms = 0.0;                // wall time of the frame
  uint64_t rays = 0;              // primary rays traced
  uint64_t lostRays = 0;          // tet volume modes: rays that left the mesh through a crack
  uint64_t concaveExits = 0;      // tet volume modes: real exits at concave edges, re-entered at once
  uint64_t interpolatedPixels = 0;  // screen interpolation: object pixels filled without a ray
  bool cancelled = false;         // RenderOptions::cancel was set: tiles are missing
  int tilesTotal = 0;             // tiles in the image
  int tilesRendered = 0;          // tiles inside some object's bounding viewport
  PixelRect boundingViewport;     // union over objects
};

struct Frame {
  int width = 0, height = 0;
  // Row 0 is the top row. Colour is premultiplied by alpha (alpha 0: nothing drawn).
  std::vector<uint8_t> rgba;
  // Linear depth t (math/camera.h): distance along the viewing axis; +inf: no hit.
  std::vector<float> depth;
  // The scalar that decided the pixel (iso: the field at the hit, MIP: the maximum),
  // NaN where nothing was hit. Used for error metrics in data units.
  std::vector<float> value;
  FrameStats stats;

  void resize(int w, int h);  // clears to background: rgba 0, depth +inf, value NaN
  size_t pixelCount() const { return size_t(width) * size_t(height); }
  bool hit(size_t i) const { return depth[i] < std::numeric_limits<float>::infinity(); }
};

}  // namespace rs
