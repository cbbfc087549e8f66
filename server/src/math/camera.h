// Camera from an OpenGL-style modelview / projection pair (thesis 2.5.1, 2.5.5).
//
// Conventions (also in proto/README.md):
// - Matrices are GLM/OpenGL column-major, right-handed eye space looking down -z.
//   The projection is perspective (last row 0 0 -1 0) or parallel (last row 0 0 0 1).
// - Pixel (x, y) has its centre at window position (x + 0.5, y + 0.5); y = 0 is the
//   TOP row (image order), unlike OpenGL's bottom-left window origin.
// - Rays are o + t*d with d scaled so that eye-space z changes by -1 per unit t.
//   So t IS the linear depth (distance along the viewing axis, -z_eye) of thesis 2.5.2,
//   the same for every pixel, and frames store depth as this t (+inf: no hit).
// - Window depth is OpenGL's [0, 1] depth with glDepthRange(0, 1): 0 at near, 1 at far.
#pragma once

#include <string>

#include "math/types.h"
#include "util/error.h"

namespace rs {

enum class Projection { kPerspective, kParallel };

struct Ray3d {
  Vec3d origin;
  Vec3d dir;  // eye-z rate 1: not unit length (see above)
};

// What fromMatrices refuses, with the input at fault as data: "viewport", "modelview" or
// "projection" (the protocol's field names; the message names it too).
class CameraError : public Error {
 public:
  CameraError(std::string field, const std::string& message) : Error(message), field_(std::move(field)) {}
  const std::string& field() const { return field_; }

 private:
  std::string field_;
};

class Camera {
 public:
  // Validates both matrices and the viewport; throws CameraError naming what is wrong
  // (non-finite entries, singular modelview, unsupported projection, near/far order,
  // viewport outside 1..kMaxViewport).
  static Camera fromMatrices(const Mat4d& eyeFromWorld, const Mat4d& clipFromEye, int width,
                             int height);
  // gluLookAt + gluPerspective (fovY in degrees, aspect from the viewport).
  static Camera lookAt(const Vec3d& eye, const Vec3d& target, const Vec3d& up, double fovYDeg,
                       double zNear, double zFar, int width, int height);
  // gluLookAt + glOrtho with the given half height of the view volume (width from aspect).
  static Camera lookAtParallel(const Vec3d& eye, const Vec3d& target, const Vec3d& up,
                               double halfHeight, double zNear, double zFar, int width,
                               int height);

  static constexpr int kMaxViewport = 16384;

  Projection projection() const { return projection_; }
  int width() const { return width_; }
  int height() const { return height_; }
  double zNear() const { return near_; }  // linear depth of the near plane
  double zFar() const { return far_; }
  const Mat4d& eyeFromWorld() const { return eyeFromWorld_; }
  const Mat4d& worldFromEye() const { return worldFromEye_; }
  const Mat4d& clipFromEye() const { return clipFromEye_; }

  // Exact ray through the centre of pixel (x, y) (fractional pixels allowed: the
  // centre is at x + 0.5). Valid depths are t in [zNear(), zFar()].
  Ray3d ray(double x, double y) const;

  // Ray origin and direction as affine functions of the pixel: ray(x, y) equals
  // {origin0 + x*dOriginDx + y*dOriginDy, dir0 + x*dDirDx + y*dDirDy}. Perspective
  // rays share the origin; parallel rays share the direction (thesis 2.5.1).
  struct RayBasis {
    Vec3d origin0, dOriginDx, dOriginDy;
    Vec3d dir0, dDirDx, dDirDy;
  };
  RayBasis rayBasis() const;

  // World point to (pixel x, pixel y, window depth), pixel centres at +0.5.
  Vec3d project(const Vec3d& world) const;
  // Linear depth of a world point (-z_eye).
  double linearDepth(const Vec3d& world) const;

  // Thesis 2.5.2, for any valid projection matrix (exact for its entries).
  double windowDepthFromLinear(double linear) const;
  double linearFromWindowDepth(double window) const;

  // World-space viewing direction (unit) and, for perspective, the eye position.
  Vec3d viewDirection() const;
  Vec3d eyePosition() const;

 private:
  // Eye-space point at depth -zEye whose projection is (ndcX, ndcY).
  Vec3d eyePointAt(double ndcX, double ndcY, double zEye) const;

  Projection projection_ = Projection::kPerspective;
  int width_ = 0, height_ = 0;
  double near_ = 0, far_ = 0;
  Mat4d eyeFromWorld_{1.0}, worldFromEye_{1.0}, clipFromEye_{1.0};
  // Inverse of the projection's x/y block, for eyePointAt.
  glm::dmat2 xyInverse_{1.0};
};

}  // namespace rs
