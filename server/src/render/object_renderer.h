// The kernel interface: one ObjectRenderer per scene object (data set x mode x accel).
//
// Thread contract: built once, then immutable; renderTile is called concurrently from all
// render workers for different tiles and must not allocate, lock, log or throw. beginFrame
// and endFrame bracket every frame (single-threaded, before and after its tiles): a kernel
// that keeps state across frames (the casting mold's cached first pass) prepares it there.
#pragma once

#include <cstdint>
#include <string>

#include "math/bounding_viewport.h"
#include "math/camera.h"
#include "render/ray_packet.h"

namespace rs {

// One object's output for a tile, tile-local row-major (index (y - y0) * stride + x - x0).
// The frame renderer clears it (depth +inf, rgba 0, value NaN) before the call; a kernel
// writes only pixels it hits.
struct TileFragments {
  int x0 = 0, y0 = 0, stride = 0;
  float* depth = nullptr;  // linear depth t
  float* rgba = nullptr;   // premultiplied, 4 per pixel, [0, 1]
  float* value = nullptr;  // scalar behind the pixel (see Frame::value)
  // Per-pixel far bound for the rays, or null: for semi-transparent objects the nearest
  // opaque depth (and the client's bound), where their rays stop (thesis 2.5.3, implicit
  // merge); for opaque objects the client's bound only, which a kernel may use to stop
  // early (the frame renderer drops opaque fragments beyond it either way).
  const float* tFarLimit = nullptr;
  uint64_t rays = 0;       // kernel adds the rays it traced
  uint64_t lostRays = 0;   // tet volume modes: rays that left the mesh between tets (cracks)
  // tet volume modes: rays that left through the boundary at a concave edge and came back
  // within the crack distance (real exits, told apart from cracks in double; not lost)
  uint64_t concaveExits = 0;

  size_t index(int x, int y) const { return size_t(y - y0) * size_t(stride) + size_t(x - x0); }
};

class ObjectRenderer {
 public:
  virtual ~ObjectRenderer() = default;
  // World-space box that holds everything the object can draw (clip box applied); in the
  // object's own frame when frameTransform() is set.
  virtual Box3d worldBounds() const = 0;
  // Objects placed by a rigid transform (a grid in its physical frame, issue 20): world =
  // transform * frame; the frame renderer then traces the object with the camera composed
  // with it (a rigid map keeps every ray's t). Null: the object's frame is the world.
  virtual const Mat4d* frameTransform() const { return nullptr; }
  // The double-precision origin of the object's local float frame (see ray_packet.h).
  virtual Vec3d localOrigin() const { return worldBounds().lo; }
  // Renders the pixels of rect (inside one tile) with rays from gen (local frame).
  virtual void renderTile(const RayGen& gen, const PixelRect& rect, TileFragments& out) const = 0;
  // "grid-iso/none", for stats and logs.
  virtual std::string describe() const = 0;
  // Opaque objects (surfaces) are rendered first; the others (MIP, later DVR, x-ray) are
  // then traced only up to the nearest opaque depth of each pixel and composited over it.
  virtual bool opaque() const { return true; }
  // Before beginFrame, with the camera in the object's frame (the frame renderer's): objects
  // that choose what to draw by the view (out-of-core bricks) do it here.
  virtual void prepareFrame(const Camera& camera) const { (void)camera; }
  // Before the frame's first tile (gen: the rays of the frame's pixels) and after its last.
  virtual void beginFrame(const RayGen& gen, int width, int height) const {
    (void)gen, (void)width, (void)height;
  }
  virtual void endFrame() const {}
};

// What the renderers of one object's time steps share during a playback (thesis 5.6.5: the
// casting mold's first pass, kept across steps while the camera stands still). Made once per
// playback (makeStepShare, render/scene_builder.h); a kernel that keeps nothing gets none.
class StepShare {
 public:
  virtual ~StepShare() = default;
  virtual std::string describe() const = 0;
  virtual uint64_t bytes() const = 0;
  // Rays whose kept state was used (casting: first passes not traced again).
  virtual uint64_t reusedRays() const = 0;
};

}  // namespace rs
