#include "math/bounding_viewport.h"

#include <vector>

namespace rs {
namespace {

// Sutherland-Hodgman against one half space {p : dot(n, p) + c >= 0}, any dimension.
template <typename V>
void clipPolygon(std::vector<V>& poly, const V& n, double c) {
  if (poly.empty()) return;
  std::vector<V> out;
  out.reserve(poly.size() + 2);
  for (size_t i = 0; i < poly.size(); ++i) {
    const V& a = poly[i];
    const V& b = poly[(i + 1) % poly.size()];
    const double da = glm::dot(n, a) + c, db = glm::dot(n, b) + c;
    if (da >= 0.0) out.push_back(a);
    if ((da >= 0.0) != (db >= 0.0)) out.push_back(a + (b - a) * (da / (da - db)));
  }
  poly.swap(out);
}

}  // namespace

PixelRect boundingViewport(const Camera& camera, const Box3d& worldBox) {
  if (worldBox.empty()) return {};
  // The 6 faces of the box as quads, in eye space.
  Vec3d corners[8];
  for (int i = 0; i < 8; ++i)
    corners[i] = Vec3d(camera.eyeFromWorld() * Vec4d(worldBox.corner(i), 1.0));
  static const int kFaces[6][4] = {{0, 2, 6, 4}, {1, 3, 7, 5}, {0, 1, 5, 4},
                                   {2, 3, 7, 6}, {0, 1, 3, 2}, {4, 5, 7, 6}};
  const Mat4d& p = camera.clipFromEye();
  const bool perspective = camera.projection() == Projection::kPerspective;

  Vec2d lo(kInf), hi(-kInf);
  std::vector<Vec3d> face;
  std::vector<Vec2d> ndc;
  for (const auto& f : kFaces) {
    face.assign({corners[f[0]], corners[f[1]], corners[f[2]], corners[f[3]]});
    // Linear depth L = -z in [near, far]:  -z - near >= 0  and  z + far >= 0.
    clipPolygon(face, Vec3d(0, 0, -1), -camera.zNear());
    clipPolygon(face, Vec3d(0, 0, 1), camera.zFar());
    if (face.empty()) continue;
    ndc.clear();
    for (const Vec3d& e : face) {
      const double w = perspective ? -e.z : 1.0;  // > 0 after the near clip
      ndc.emplace_back((p[0][0] * e.x + p[1][0] * e.y + p[2][0] * e.z + p[3][0]) / w,
                       (p[0][1] * e.x + p[1][1] * e.y + p[2][1] * e.z + p[3][1]) / w);
    }
    clipPolygon(ndc, Vec2d(1, 0), 1.0);
    clipPolygon(ndc, Vec2d(-1, 0), 1.0);
    clipPolygon(ndc, Vec2d(0, 1), 1.0);
    clipPolygon(ndc, Vec2d(0, -1), 1.0);
    for (const Vec2d& q : ndc) {
      lo = glm::min(lo, q);
      hi = glm::max(hi, q);
    }
  }
  if (lo.x > hi.x) return {};

  const int w = camera.width(), h = camera.height();
  // Window coordinates; pixel x covers [x, x+1). floor/ceil keep it conservative.
  PixelRect r;
  r.x0 = std::clamp(int(std::floor((lo.x + 1.0) * 0.5 * w)), 0, w);
  r.x1 = std::clamp(int(std::ceil((hi.x + 1.0) * 0.5 * w)), 0, w);
  r.y0 = std::clamp(int(std::floor((1.0 - hi.y) * 0.5 * h)), 0, h);
  r.y1 = std::clamp(int(std::ceil((1.0 - lo.y) * 0.5 * h)), 0, h);
  // A degenerate (flat) box still covers the pixels its projection touches.
  if (r.x1 == r.x0 && r.x0 < w) ++r.x1;
  if (r.y1 == r.y0 && r.y0 < h) ++r.y1;
  return r;
}

}  // namespace rs
