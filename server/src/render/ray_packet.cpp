#include "render/ray_packet.h"

#include <cmath>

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
  g.exact = {b.origin0 - localOrigin, b.dOriginDx, b.dOriginDy, b.dir0, b.dDirDx, b.dDirDy};
  return g;
}

RayGen RayGen::parallel(const Vec3f& origin0, const Vec3f& dOriginDx, const Vec3f& dOriginDy, const Vec3f& dir) {
  RayGen g;
  g.origin0 = origin0;
  g.dOriginDx = dOriginDx;
  g.dOriginDy = dOriginDy;
  g.dir0 = dir;
  // +-0 components stay exactly what they are: x * (+-0) + (+-0) keeps the sign of dir.
  for (int a = 0; a < 3; ++a) g.dDirDx[a] = g.dDirDy[a] = std::copysign(0.0f, dir[a]);
  g.perspective = false;
  g.viewDir = glm::normalize(dir);
  g.exact = {Vec3d(origin0), Vec3d(dOriginDx), Vec3d(dOriginDy), Vec3d(dir), Vec3d(g.dDirDx), Vec3d(g.dDirDy)};
  return g;
}

RayGen RayGen::lattice(int x0, int y0, int step) const {
  RayGen g = *this;
  const float x = float(x0), y = float(y0), k = float(step);
  g.origin0 = origin0 + x * dOriginDx + y * dOriginDy;
  g.dir0 = dir0 + x * dDirDx + y * dDirDy;
  g.dOriginDx = k * dOriginDx;
  g.dOriginDy = k * dOriginDy;
  g.dDirDx = k * dDirDx;
  g.dDirDy = k * dDirDy;
  g.pixelStep = k * pixelStep;
  const Exact& e = exact;
  g.exact = {e.origin0 + double(x0) * e.dOriginDx + double(y0) * e.dOriginDy, double(step) * e.dOriginDx,
             double(step) * e.dOriginDy, e.dir0 + double(x0) * e.dDirDx + double(y0) * e.dDirDy,
             double(step) * e.dDirDx, double(step) * e.dDirDy};
  return g;
}

}  // namespace rs
