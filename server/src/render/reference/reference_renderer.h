// The reference renderer: the oracle for accuracy tests and benchmark errors.
//
// Slow, brute force, double precision, and independent of the fast path: its own rays
// (Camera::ray per pixel), its own grid traversal (all plane crossings sorted), its own
// cubic (fitted through exact trilinear evaluations), roots and maxima found by
// bisection to double precision.
//   grid iso: first root along the ray of the cell cubics (sign change, or 0 at a point);
//   grid semi iso: the first point where the field is >= (<=) iso: the entry, if it is
//     inside already (normal: the clip box face or the near plane), else the first root;
//   grid MIP: exact maximum of the cubic over each cell segment (values at or below the
//     background threshold are not shown); hard shadows by double-precision shadow rays;
//   tets (reference_tets.cpp): exact, since fields are linear per tet (opaque, iso, semi
//     iso, MIP, x-ray); volume rendering by midpoint steps of at most 1/256 of the unit
//     distance and 1/1024 of the window, with the exact transfer function.
// Conventions shared with the fast path (so results are comparable, not copied code):
// cells with a non-finite corner are empty, and so are tets with a non-finite vertex value;
// a clip box without interior holds nothing; a surface at a plateau is hit where the
// plateau starts; normals are central-difference gradients interpolated trilinearly (one
// that cancels to below kGradientCancel of its terms' size, render/kernels/grid/grid_view.h, is
// zero: the surface faces the viewer);
// Phong shading (render/shading/phong.h).
#pragma once

#include <memory>
#include <vector>

#include "data/data_set.h"
#include "math/camera.h"
#include "render/frame.h"
#include "render/scene.h"

namespace rs {

struct RefFragment {
  double t = kInf;
  Vec4d rgba{0.0};  // premultiplied
  double value = std::numeric_limits<double>::quiet_NaN();
};

// What a ray needs to know of the camera: the near plane's normal and a pixel's world
// size at ray parameter t (lines about a pixel wide: iso lines, mesh edges).
struct RefView {
  Vec3d viewDir{0.0, 0.0, -1.0};
  bool perspective = true;
  double pixelDir = 0.0, pixelOrigin = 0.0;  // |d dir / dx|, |d origin / dx|
  double footprint(double t) const { return perspective ? pixelDir * t : pixelOrigin; }
};

class ReferenceObject {
 public:
  virtual ~ReferenceObject() = default;
  virtual Box3d worldBounds() const = 0;
  // The fragment of the ray origin + t*dir for t in [tNear, tFar]; t = kInf: none.
  virtual RefFragment trace(const Ray3d& ray, double tNear, double tFar, const RefView& view) const = 0;
  // As ObjectRenderer::opaque: non-opaque objects are traced up to the nearest opaque hit.
  virtual bool opaque() const = 0;
};

// Throws rs::Error for modes the reference does not know.
// labelVolume: the object's label_data (as for makeGridRenderer), or null.
// colorVolume / colorMesh: a surface's color_data (as for makeSurfaceRenderer), or null.
std::unique_ptr<ReferenceObject> makeReferenceObject(const DataSet& data, const ObjectDesc& desc,
                                                     const std::vector<Light>& lights,
                                                     std::shared_ptr<const Volume> labelVolume = nullptr,
                                                     std::shared_ptr<const Volume> colorVolume = nullptr,
                                                     std::shared_ptr<const TetMesh> colorMesh = nullptr);

// The object's slice planes (scene.h SlicePlane) as an opaque reference object of their own
// (grids and tet meshes; mode slice: the object itself).
std::unique_ptr<ReferenceObject> makeReferenceSlice(const DataSet& data, const ObjectDesc& desc);

// What the reference sees at one pixel (pick and probe, issue 20): the nearest opaque
// object's fragment, else the nearest semi-transparent one (where its first contribution
// lies), as renderReference merges them. object -1: nothing there.
struct RefPick {
  int object = -1;
  double t = kInf;
  Vec3d world{0.0};
  double linearDepth = kInf;
  RefFragment fragment;
};
RefPick pickReference(const std::vector<const ReferenceObject*>& objects, const Camera& camera, double x, double y);

// Every pixel, in parallel over rows; merges objects as renderFrame does (opaque nearest
// first, then the semi-transparent ones bounded by it, composited over). farBound: as
// RenderOptions::farBound.
Frame renderReference(const std::vector<const ReferenceObject*>& objects, const Camera& camera,
                      const float* farBound = nullptr);

}  // namespace rs
