#include "render/ray_packet.h"

namespace rs {

RayGen RayGen::make(const Camera& camera, const Vec3d& localOrigin) {
  const Camera::RayBasis b = camera.rayBasis();
  RayGen g;
  g.origin0 = Vec3f(b.origin0 - localOrigin);
  g.dOriginDx = Vec3f(b.dOriginDx);
  g.dOriginDy = Vec3f(b.dOriginDy);
  g.dir0 = Vec3f(b.dir0);
  g.dDirDx = Vec3f(b.dDirDx);
  g.dDirDy = Vec3f(b.dDirDy);
  g.tNear = float(camera.zNear());
  g.tFar = float(camera.zFar());
  g.perspective = camera.projection() == Projection::kPerspective;
  g.viewDir = Vec3f(camera.viewDirection());
  return g;
}

}  // namespace rs
