#include "math/camera.h"

#include <glm/gtc/matrix_transform.hpp>

#include "util/error.h"

namespace rs {
namespace {

bool allFinite(const Mat4d& m) {
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r)
      if (!std::isfinite(m[c][r])) return false;
  return true;
}

double maxAbs(const Mat4d& m) {
  double v = 0.0;
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r) v = std::max(v, std::abs(m[c][r]));
  return v;
}

}  // namespace

Camera Camera::fromMatrices(const Mat4d& eyeFromWorld, const Mat4d& clipFromEye, int width,
                            int height) {
  if (width < 1 || height < 1 || width > kMaxViewport || height > kMaxViewport)
    throw CameraError("viewport", errorf("viewport ", width, "x", height, " is outside 1..", kMaxViewport, " pixels").what());
  if (!allFinite(eyeFromWorld)) throw CameraError("modelview", "modelview has a non-finite (NaN or Inf) entry");
  if (!allFinite(clipFromEye)) throw CameraError("projection", "projection has a non-finite (NaN or Inf) entry");

  // A singular modelview has no inverse: no ray origin. The threshold is relative to the
  // scale of the 3x3 block cubed (its determinant scales that way; translation does not).
  double scale = 0.0;
  for (int c = 0; c < 3; ++c)
    for (int r = 0; r < 3; ++r) scale = std::max(scale, std::abs(eyeFromWorld[c][r]));
  const double det3 = glm::determinant(glm::dmat3(eyeFromWorld));
  if (!(std::abs(det3) > 1e-12 * scale * scale * scale))
    throw CameraError("modelview", errorf("modelview is singular (determinant ", det3, ")").what());
  if (eyeFromWorld[0][3] != 0.0 || eyeFromWorld[1][3] != 0.0 || eyeFromWorld[2][3] != 0.0 ||
      eyeFromWorld[3][3] != 1.0)
    throw CameraError("modelview", "modelview must be affine (last row 0 0 0 1)");

  Camera cam;
  cam.width_ = width;
  cam.height_ = height;
  cam.eyeFromWorld_ = eyeFromWorld;
  cam.worldFromEye_ = glm::inverse(eyeFromWorld);
  cam.clipFromEye_ = clipFromEye;

  // Projection type from the last row (glm: m[column][row]).
  const Mat4d& p = clipFromEye;
  const double tol = 1e-12 * std::max(1.0, maxAbs(p));
  const bool lastRowPerspective = std::abs(p[0][3]) <= tol && std::abs(p[1][3]) <= tol &&
                                  std::abs(p[2][3] + 1.0) <= tol && std::abs(p[3][3]) <= tol;
  const bool lastRowParallel = std::abs(p[0][3]) <= tol && std::abs(p[1][3]) <= tol &&
                               std::abs(p[2][3]) <= tol && std::abs(p[3][3] - 1.0) <= tol;
  if (!lastRowPerspective && !lastRowParallel)
    throw CameraError("projection", 
        "projection must be perspective (last row 0 0 -1 0) or parallel (last row 0 0 0 1)");
  cam.projection_ = lastRowPerspective ? Projection::kPerspective : Projection::kParallel;

  const glm::dmat2 xy(p[0][0], p[0][1], p[1][0], p[1][1]);
  const double detXY = glm::determinant(xy);
  if (!(std::abs(detXY) > 1e-300)) throw CameraError("projection", "projection has a singular x/y block");
  cam.xyInverse_ = glm::inverse(xy);

  // Near and far from the depth row: z_ndc = (A z + B) / w (thesis 2.5.1).
  const double a = p[2][2], b = p[3][2];
  if (cam.projection_ == Projection::kPerspective) {
    cam.near_ = b / (a - 1.0);
    cam.far_ = b / (a + 1.0);
    if (!(cam.near_ > 0.0) || !(cam.far_ > cam.near_) || !std::isfinite(cam.far_))
      throw CameraError("projection", errorf("perspective projection needs 0 < near < far; got near ", cam.near_,
                   ", far ", cam.far_).what());
  } else {
    if (a == 0.0) throw CameraError("projection", "parallel projection has no depth range (entry [2][2] is 0)");
    cam.near_ = (b + 1.0) / a;
    cam.far_ = (b - 1.0) / a;
    if (!(cam.far_ > cam.near_))
      throw CameraError("projection", errorf("parallel projection needs near < far; got near ", cam.near_, ", far ",
                   cam.far_).what());
  }
  return cam;
}

Camera Camera::lookAt(const Vec3d& eye, const Vec3d& target, const Vec3d& up, double fovYDeg,
                      double zNear, double zFar, int width, int height) {
  if (!(fovYDeg > 0.0 && fovYDeg < 180.0))
    throw errorf("field of view ", fovYDeg, " degrees is outside (0, 180)");
  if (glm::length(glm::cross(target - eye, up)) <= 0.0 || !std::isfinite(glm::length(eye)))
    throw Error("camera eye, target and up must be finite, distinct and not parallel");
  const double aspect = double(width) / double(std::max(height, 1));
  return fromMatrices(glm::lookAt(eye, target, up),
                      glm::perspective(glm::radians(fovYDeg), aspect, zNear, zFar), width,
                      height);
}

Camera Camera::lookAtParallel(const Vec3d& eye, const Vec3d& target, const Vec3d& up,
                              double halfHeight, double zNear, double zFar, int width,
                              int height) {
  if (!(halfHeight > 0.0)) throw errorf("parallel view half height ", halfHeight, " must be > 0");
  if (glm::length(glm::cross(target - eye, up)) <= 0.0)
    throw Error("camera eye, target and up must be finite, distinct and not parallel");
  const double halfWidth = halfHeight * double(width) / double(std::max(height, 1));
  return fromMatrices(glm::lookAt(eye, target, up),
                      glm::ortho(-halfWidth, halfWidth, -halfHeight, halfHeight, zNear, zFar),
                      width, height);
}

Vec3d Camera::eyePointAt(double ndcX, double ndcY, double zEye) const {
  // Solve P_xy * (x, y) = ndc * w - P_xz * z - P_xw for the eye-space x and y.
  const Mat4d& p = clipFromEye_;
  const double w = projection_ == Projection::kPerspective ? -zEye : 1.0;
  const glm::dvec2 rhs(ndcX * w - p[2][0] * zEye - p[3][0], ndcY * w - p[2][1] * zEye - p[3][1]);
  const glm::dvec2 xy = xyInverse_ * rhs;
  return {xy.x, xy.y, zEye};
}

Ray3d Camera::ray(double x, double y) const {
  const double ndcX = 2.0 * (x + 0.5) / width_ - 1.0;
  const double ndcY = 1.0 - 2.0 * (y + 0.5) / height_;
  Vec3d originEye, dirEye;
  if (projection_ == Projection::kPerspective) {
    originEye = Vec3d(0.0);
    dirEye = eyePointAt(ndcX, ndcY, -1.0);  // (x, y, -1): eye-z rate of -1
  } else {
    originEye = eyePointAt(ndcX, ndcY, 0.0);
    dirEye = eyePointAt(ndcX, ndcY, -1.0) - originEye;
  }
  const Vec4d o = worldFromEye_ * Vec4d(originEye, 1.0);
  const Vec4d d = worldFromEye_ * Vec4d(dirEye, 0.0);
  return {Vec3d(o), Vec3d(d)};
}

Camera::RayBasis Camera::rayBasis() const {
  // Rays are affine in the pixel position, so three rays define all of them.
  const Ray3d r00 = ray(0.0, 0.0), r10 = ray(1.0, 0.0), r01 = ray(0.0, 1.0);
  RayBasis b;
  b.origin0 = r00.origin;
  b.dOriginDx = r10.origin - r00.origin;
  b.dOriginDy = r01.origin - r00.origin;
  b.dir0 = r00.dir;
  b.dDirDx = r10.dir - r00.dir;
  b.dDirDy = r01.dir - r00.dir;
  if (projection_ == Projection::kPerspective) b.dOriginDx = b.dOriginDy = Vec3d(0.0);
  return b;
}

Vec3d Camera::project(const Vec3d& world) const {
  const Vec4d clip = clipFromEye_ * (eyeFromWorld_ * Vec4d(world, 1.0));
  const Vec3d ndc = Vec3d(clip) / clip.w;
  return {(ndc.x + 1.0) * 0.5 * width_, (1.0 - ndc.y) * 0.5 * height_, (ndc.z + 1.0) * 0.5};
}

double Camera::linearDepth(const Vec3d& world) const {
  return -(eyeFromWorld_ * Vec4d(world, 1.0)).z;
}

double Camera::windowDepthFromLinear(double linear) const {
  const double a = clipFromEye_[2][2], b = clipFromEye_[3][2];
  if (projection_ == Projection::kPerspective) {
    // z_ndc = -a + b / L; window = (z_ndc + 1) / 2 = b1 / L + b2 (thesis 2.5.2).
    const double b1 = 0.5 * b, b2 = 0.5 * (1.0 - a);
    return b1 / linear + b2;
  }
  return 0.5 * (-a * linear + b + 1.0);
}

double Camera::linearFromWindowDepth(double window) const {
  const double a = clipFromEye_[2][2], b = clipFromEye_[3][2];
  if (projection_ == Projection::kPerspective) {
    const double b1 = 0.5 * b, b2 = 0.5 * (1.0 - a);
    return b1 / (window - b2);
  }
  return (b + 1.0 - 2.0 * window) / a;
}

Vec3d Camera::viewDirection() const {
  return glm::normalize(Vec3d(worldFromEye_ * Vec4d(0.0, 0.0, -1.0, 0.0)));
}

Vec3d Camera::eyePosition() const { return Vec3d(worldFromEye_ * Vec4d(0.0, 0.0, 0.0, 1.0)); }

}  // namespace rs
