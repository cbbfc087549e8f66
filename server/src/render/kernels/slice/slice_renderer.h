// Slice planes through grids and tet meshes (issue 20; scene.h SlicePlane): per pixel the
// nearest plane the ray meets inside the object's box (clip box applied) where the field has a
// value, the field sampled there exactly (grids: trilinear in double, data/grid_sample.h; label
// fields: the nearest grid point's label; tets: barycentric in the tet that holds the point,
// accel/tet/tet_locator.h), coloured by the object's colour map over its window (labels by
// label colour), unshaded and opaque. One ray-plane intersection per plane in double: the
// kernel is exact up to the float depth and colour it writes.
//
// Mode "slice" is this renderer alone; other modes of grids and tet meshes draw it as a second,
// opaque renderer of the object (BuiltScene::sliceRenderers).
#pragma once

#include <memory>
#include <optional>

#include "render/object_renderer.h"
#include "render/scene.h"
#include "render/shading/colormap.h"

namespace rs {

class AccelCache;
class TetLocator;
class TetMesh;
class Volume;

// Throws rs::Error when the object's field is unknown. Mode slice without slices: the three
// axis planes through the centre of the box (slicePlanesOf).
std::unique_ptr<ObjectRenderer> makeGridSliceRenderer(std::shared_ptr<const Volume> volume, const ObjectDesc& desc);
std::unique_ptr<ObjectRenderer> makeTetSliceRenderer(std::shared_ptr<const TetMesh> mesh, const ObjectDesc& desc,
                                                     AccelCache& cache);

// What a slice pixel shows: the sampler of an object's field on its planes, shared by the
// renderer, the reference and get_slice (the 2D views). Immutable; thread-safe.
class SliceSampler {
 public:
  SliceSampler(std::shared_ptr<const Volume> volume, const ObjectDesc& desc);
  SliceSampler(std::shared_ptr<const TetLocator> locator, const ObjectDesc& desc);
  // The field at world point p, NaN where it has none (outside the data or the clip box, a
  // label not shown). hint: the tet of a neighbouring sample (tets), updated.
  double sample(const Vec3d& p, int32_t& hint) const;
  // Premultiplied colour of a sampled value (alpha 1; never called with NaN).
  Vec4d color(double value) const;
  // The world box of what the planes are cut to: the data's bounds and the clip box (a box in
  // the data's own frame, placed in the world for grids with a qform / sform).
  const Box3d& box() const { return worldBox_; }
  double windowLo() const { return lo_; }
  double windowHi() const { return hi_; }
  bool labels() const { return labels_; }

 private:
  std::shared_ptr<const Volume> volume_;
  const void* field_ = nullptr;  // FieldData (grids) or MeshField (tets)
  std::shared_ptr<const TetLocator> locator_;
  std::vector<int64_t> shown_;   // labels (grids) / regions (tets) shown; empty: all
  bool labels_ = false;          // grids: a label field (nearest, label colours)
  std::vector<Vec3f> labelColors_;  // the label table's (objectLabelColor), or empty
  Box3d box_;       // in the data's frame
  Box3d worldBox_;  // its world box
  double lo_ = 0.0, hi_ = 1.0;
  std::optional<ColorMap> colormap_;
};

// The object's planes; none (mode slice): the three axis planes through the box's centre.
std::vector<SlicePlane> slicePlanesOf(const ObjectDesc& desc, const Box3d& box);

// The t where the ray origin + t dir meets the plane, NaN when it runs parallel to it.
double slicePlaneHit(const SlicePlane& s, const Vec3d& origin, const Vec3d& dir);

}  // namespace rs
