// Objects in their own physical frame (issue 20: NIfTI qform / sform, VTK direction): a grid's
// kernels trace in the grid's frame; this wrapper gives the frame renderer the rigid transform
// (ObjectRenderer::frameTransform), so rays reach the kernel already in that frame, with the
// same t (camera linear depth): depths and the merge with other objects need nothing else.
// Directional lights are turned into the frame (lightsInFrame) before the kernel is made.
#pragma once

#include <memory>
#include <vector>

#include "render/object_renderer.h"
#include "render/scene.h"

namespace rs {

class TransformedRenderer final : public ObjectRenderer {
 public:
  TransformedRenderer(std::unique_ptr<ObjectRenderer> inner, const Mat4d& worldFromFrame)
      : inner_(std::move(inner)), transform_(worldFromFrame) {}
  Box3d worldBounds() const override { return inner_->worldBounds(); }
  Vec3d localOrigin() const override { return inner_->localOrigin(); }
  void renderTile(const RayGen& gen, const PixelRect& rect, TileFragments& out) const override {
    inner_->renderTile(gen, rect, out);
  }
  std::string describe() const override { return inner_->describe(); }
  bool opaque() const override { return inner_->opaque(); }
  void beginFrame(const RayGen& gen, int width, int height) const override { inner_->beginFrame(gen, width, height); }
  void endFrame() const override { inner_->endFrame(); }
  const Mat4d* frameTransform() const override { return &transform_; }

 private:
  std::unique_ptr<ObjectRenderer> inner_;
  Mat4d transform_;
};

// The lights as seen in a frame placed by worldFromFrame (directional ones turned by its
// inverse rotation; headlights follow the eye in any frame).
inline std::vector<Light> lightsInFrame(const std::vector<Light>& lights, const Mat4d& worldFromFrame) {
  std::vector<Light> out = lights;
  const Mat3d r(worldFromFrame);
  for (Light& l : out)
    if (l.type == Light::Type::kDirectional) l.direction = glm::transpose(r) * l.direction;
  return out;
}

// World box of a frame box through the transform.
inline Box3d boxToWorld(const Box3d& b, const Mat4d& worldFromFrame) {
  if (b.empty()) return b;
  Box3d w;
  for (int c = 0; c < 8; ++c) w.extend(Vec3d(worldFromFrame * Vec4d(b.corner(c), 1.0)));
  return w;
}

}  // namespace rs
