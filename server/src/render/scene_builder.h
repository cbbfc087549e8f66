// From a scene description to something renderable: data loaded (through a DataCache),
// one ObjectRenderer per object, the reference objects on demand, cameras resolved.
#pragma once

#include <memory>
#include <vector>

#include "accel/accel_cache.h"
#include "data/data_cache.h"
#include "math/camera.h"
#include "render/object_renderer.h"
#include "render/reference/reference_renderer.h"
#include "render/scene.h"

namespace rs {

struct BuiltScene {
  SceneDesc desc;
  std::vector<DataSet> data;  // per object
  std::vector<std::shared_ptr<const Volume>> labelData;  // per object: its label_data, or null
  std::vector<std::shared_ptr<const Volume>> colorData;  // per object: a surface's color_data grid, or null
  std::vector<std::shared_ptr<const TetMesh>> colorMesh;  // per object: a surface's color_data tet mesh, or null
  std::vector<std::shared_ptr<const PointSet>> particles;  // per desc.particles (drawn by the page)
  std::vector<std::unique_ptr<ObjectRenderer>> renderers;  // empty until makeRenderers
  // The slice planes of objects drawn in another mode, one opaque renderer per such object
  // (sliceOwners(): whose), after the objects' own in objects().
  std::vector<std::unique_ptr<ObjectRenderer>> sliceRenderers;
  Box3d bounds;  // union of the objects' world bounds (clip boxes applied) and the particles'
  // The radius particle set i is drawn with (its desc's, or 1/250 of the bounds' diagonal).
  double particleRadius(size_t i) const;

  std::vector<const ObjectRenderer*> objects() const;
  // The objects (indices) that have slices drawn by a renderer of their own: slices given and
  // a mode other than slice. Frames and references list them after the objects, in order.
  std::vector<size_t> sliceOwners() const;
  // The length depth errors are measured in: the smallest grid cell, or for tet meshes the
  // edge of a cube of a tet's mean volume; a scene of surfaces only: the scene diagonal.
  double depthUnit() const;
};

// Loads every object's data and checks fields and time steps. Throws rs::Error naming
// the object ("objects[1]: ...").
BuiltScene loadScene(const SceneDesc& desc, DataCache& cache);
// Fast kernels for every object (mode x accel x data type); acceleration structures come
// from (and are built into) accel.
void makeRenderers(BuiltScene& scene, AccelCache& accel);
// The fast renderer of object i for desc (the scene's description of it, or a variant: a
// time step, other parameters), with the object's label_data / color_data.
std::unique_ptr<ObjectRenderer> makeObjectRenderer(const BuiltScene& scene, size_t i, const ObjectDesc& desc,
                                                   AccelCache& accel, std::shared_ptr<StepShare> share = nullptr);
// What the renderers of object i's time steps share during one playback (object_renderer.h),
// or null when its kernel keeps nothing across frames (today: mode casting's first pass).
std::shared_ptr<StepShare> makeStepShare(const BuiltScene& scene, size_t i, const ObjectDesc& desc);
// The slice renderer of object i drawn in another mode (null when it has no slices or its mode
// is slice).
std::unique_ptr<ObjectRenderer> makeSliceRenderer(const BuiltScene& scene, size_t i, const ObjectDesc& desc,
                                                  AccelCache& accel);
// One per object, then one per sliceOwners() entry (their slices).
std::vector<std::unique_ptr<ReferenceObject>> makeReferenceObjects(const BuiltScene& scene);

// kAuto / kLookAt cameras are fitted to bounds (near/far from the box when unset).
Camera resolveCamera(const CameraDesc& desc, const Box3d& bounds, int width, int height);

}  // namespace rs
