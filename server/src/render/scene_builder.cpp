#include "render/scene_builder.h"

#include "render/bricked_renderer.h"

#include "data/label_table.h"
#include "render/frame_renderer.h"
#include "render/kernels/grid/grid_factory.h"
#include "render/kernels/slice/slice_renderer.h"
#include "render/transformed_renderer.h"
#include "render/kernels/surface/surface_kernels.h"
#include "render/kernels/tet/tet_kernels.h"
#include "util/error.h"

#include <cmath>

namespace rs {

std::vector<const ObjectRenderer*> BuiltScene::objects() const {
  std::vector<const ObjectRenderer*> out;
  for (const auto& r : renderers) out.push_back(r.get());
  for (const auto& r : sliceRenderers) out.push_back(r.get());
  return out;
}

std::vector<size_t> BuiltScene::sliceOwners() const {
  std::vector<size_t> out;
  for (size_t i = 0; i < desc.objects.size() && i < data.size(); ++i)
    if (!desc.objects[i].slices.empty() && desc.objects[i].mode != RenderMode::kSlice && !data[i].surface)
      out.push_back(i);
  return out;
}

double BuiltScene::depthUnit() const {
  double cell = kInf;
  for (const DataSet& d : data) {
    if (d.volume) cell = std::min(cell, d.volume->minCellSize());
    if (d.mesh) {
      const Vec3d size = d.mesh->bounds().size();
      cell = std::min(cell, std::cbrt(std::max(1e-300, size.x * size.y * size.z) / double(d.mesh->tetCount())));
    }
  }
  if (cell < kInf) return cell;
  return bounds.empty() || !(bounds.diagonal() > 0.0) ? 1.0 : bounds.diagonal();
}

double BuiltScene::particleRadius(size_t i) const {
  const double r = desc.particles[i].radius;
  if (r > 0.0) return r;
  return bounds.empty() || !(bounds.diagonal() > 0.0) ? 1.0 : bounds.diagonal() / 250.0;
}

BuiltScene loadScene(const SceneDesc& desc, DataCache& cache) {
  BuiltScene scene;
  scene.desc = desc;
  for (size_t i = 0; i < desc.objects.size(); ++i) {
    const ObjectDesc& o = desc.objects[i];
    try {
      DataSet d = cache.get(o.data);
      std::shared_ptr<const Volume> labels;
      if (!o.labelData.empty()) {
        if (!d.volume) throw Error("label_data is for grids; tet meshes have regions ('labels')");
        DataSet l = cache.get(o.labelData);
        if (!l.volume) throw errorf("label_data '", o.labelData, "' is not a grid");
        checkLabelData(*d.volume, *l.volume, o);
        labels = l.volume;
      }
      scene.labelData.push_back(labels);
      std::shared_ptr<const Volume> colors;
      std::shared_ptr<const TetMesh> colorMesh;
      if (!o.surface.colorData.empty()) {
        if (!d.surface) throw Error("color_data is for triangle surfaces");
        DataSet c = cache.get(o.surface.colorData);
        if (!c.volume && !c.mesh)
          throw errorf("color_data '", o.surface.colorData, "' is a triangle surface (surfaces are coloured by a "
                       "grid or a tet mesh)");
        colors = c.volume;
        colorMesh = c.mesh;
      }
      scene.colorData.push_back(colors);
      scene.colorMesh.push_back(colorMesh);
      if (d.volume) {
        d.volume->fieldStep(o.field, o.timeStep);  // throws with the names that exist
        const Box3d gb = gridObjectBounds(*d.volume, o);  // the grid's frame: placed in the world
        scene.bounds.extend(d.volume->worldFromGrid ? boxToWorld(gb, *d.volume->worldFromGrid) : gb);
      } else if (d.surface) {
        checkSurfaceObject(*d.surface, o, scene.colorData.back().get(), scene.colorMesh.back().get());
        scene.bounds.extend(surfaceObjectBounds(*d.surface, o));
      } else {
        d.mesh->field(o.field);
        if (o.timeStep != 0) throw errorf("meshes have one time step; 'time' ", o.timeStep, " does not exist");
        Box3d b = d.mesh->bounds();
        if (o.clipBox) b = b.intersect(*o.clipBox);
        scene.bounds.extend(b);
      }
      // Label colours from the label map's table (mricron's .lut beside the atlas).
      const Volume* labelGrid = labels ? labels.get() : d.volume.get();
      if (labelGrid && labelGrid->labelTable && labelGrid->labelTable->colors.size() == 256)
        scene.desc.objects[i].labelColors = labelGrid->labelTable->colors;
      scene.data.push_back(std::move(d));
    } catch (const BudgetError& e) {
      throw BudgetError(errorf("objects[", i, "]: ", e.what()).what());
    } catch (const Error& e) {
      throw errorf("objects[", i, "]: ", e.what());
    }
  }
  for (size_t i = 0; i < desc.particles.size(); ++i) {
    const ParticleDesc& p = desc.particles[i];
    try {
      std::shared_ptr<const PointSet> set = cache.getPoints(p.data, PointSetOptions{p.positions});
      if (!p.colorBy.empty()) set->channelRange(p.colorBy);  // throws with the names that exist
      scene.particles.push_back(set);
      scene.bounds.extend(set->bounds());
    } catch (const BudgetError& e) {
      throw BudgetError(errorf("particles[", i, "]: ", e.what()).what());
    } catch (const Error& e) {
      throw errorf("particles[", i, "]: ", e.what());
    }
  }
  return scene;
}

std::unique_ptr<ObjectRenderer> makeObjectRenderer(const BuiltScene& scene, size_t i, const ObjectDesc& desc,
                                                   AccelCache& accel, std::shared_ptr<StepShare> share) {
  const DataSet& d = scene.data[i];
  if (d.surface && !desc.slices.empty()) throw Error("slices are for grids and tet meshes");
  if (desc.mode == RenderMode::kSlice) {
    if (d.volume) return makeGridSliceRenderer(d.volume, desc);
    if (d.mesh) return makeTetSliceRenderer(d.mesh, desc, accel);
    requireModeFor(desc.mode, DataKind::kSurface);
  }
  if (d.bricked) return makeBrickedRenderer(d.bricked, desc, scene.desc.lights, desc.brickPixels);
  if (d.volume) return makeGridRenderer(d.volume, desc, scene.desc.lights, accel, scene.labelData[i]);
  if (d.surface)
    return makeSurfaceRenderer(d.surface, desc, scene.desc.lights, accel, scene.colorData[i], std::move(share),
                               scene.colorMesh[i]);
  return makeTetRenderer(d.mesh, desc, scene.desc.lights, accel);
}

std::shared_ptr<StepShare> makeStepShare(const BuiltScene& scene, size_t i, const ObjectDesc& desc) {
  if (scene.data[i].surface && desc.mode == RenderMode::kCasting) return makeCastingPassCache();
  return nullptr;
}

std::unique_ptr<ObjectRenderer> makeSliceRenderer(const BuiltScene& scene, size_t i, const ObjectDesc& desc,
                                                  AccelCache& accel) {
  const DataSet& d = scene.data[i];
  if (desc.slices.empty() || desc.mode == RenderMode::kSlice || d.surface) return nullptr;
  if (d.volume) return makeGridSliceRenderer(d.volume, desc);
  return makeTetSliceRenderer(d.mesh, desc, accel);
}

void makeRenderers(BuiltScene& scene, AccelCache& accel) {
  scene.renderers.clear();
  scene.sliceRenderers.clear();
  const size_t total = scene.data.size() + scene.sliceOwners().size();
  if (total > size_t(kMaxObjects))
    throw errorf("a scene draws at most ", kMaxObjects, " objects (the slices of an object in another mode count as "
                 "one more), not ", total);
  for (size_t i = 0; i < scene.data.size(); ++i) {
    try {
      scene.renderers.push_back(makeObjectRenderer(scene, i, scene.desc.objects[i], accel));
    } catch (const Error& e) {
      throw errorf("objects[", i, "]: ", e.what());
    }
  }
  for (size_t i : scene.sliceOwners()) {
    try {
      scene.sliceRenderers.push_back(makeSliceRenderer(scene, i, scene.desc.objects[i], accel));
    } catch (const Error& e) {
      throw errorf("objects[", i, "]: ", e.what());
    }
  }
}

std::vector<std::unique_ptr<ReferenceObject>> makeReferenceObjects(const BuiltScene& scene) {
  std::vector<std::unique_ptr<ReferenceObject>> out;
  for (size_t i = 0; i < scene.data.size(); ++i) {
    try {
      if (scene.data[i].bricked)
        throw Error("the reference renderer needs the whole grid in memory, and this one is out of core (bricked): "
                    "compare against the volume it was converted from");
      out.push_back(makeReferenceObject(scene.data[i], scene.desc.objects[i], scene.desc.lights, scene.labelData[i],
                                        scene.colorData[i], scene.colorMesh[i]));
    } catch (const Error& e) {
      throw errorf("objects[", i, "]: ", e.what());
    }
  }
  for (size_t i : scene.sliceOwners()) {
    try {
      out.push_back(makeReferenceSlice(scene.data[i], scene.desc.objects[i]));
    } catch (const Error& e) {
      throw errorf("objects[", i, "]: ", e.what());
    }
  }
  return out;
}

Camera resolveCamera(const CameraDesc& desc, const Box3d& bounds, int width, int height) {
  if (desc.kind == CameraDesc::Kind::kMatrices)
    return Camera::fromMatrices(desc.modelview, desc.projection, width, height);
  const Vec3d center = bounds.empty() ? Vec3d(0.0) : bounds.center();
  const double diag = bounds.empty() || bounds.diagonal() == 0.0 ? 1.0 : bounds.diagonal();
  Vec3d eye = desc.eye, target = desc.target;
  if (desc.kind == CameraDesc::Kind::kAuto) {
    target = center;
    eye = center + glm::normalize(desc.viewDirection) * diag * desc.distanceScale;
  }
  Vec3d up = desc.up;
  if (glm::length(glm::cross(target - eye, up)) < 1e-9 * glm::length(target - eye) * glm::length(up))
    up = std::abs(glm::normalize(target - eye).y) < 0.9 ? Vec3d(0, 1, 0) : Vec3d(0, 0, 1);
  // Near/far from the scene box as seen along the view axis, unless given.
  const Vec3d viewDir = glm::normalize(target - eye);
  double nearest = kInf, farthest = -kInf;
  for (int i = 0; i < 8; ++i) {
    const double z = glm::dot((bounds.empty() ? center : bounds.corner(i)) - eye, viewDir);
    nearest = std::min(nearest, z);
    farthest = std::max(farthest, z);
  }
  double zNear, zFar;
  if (desc.parallel) {
    zNear = desc.zNear.value_or(nearest - 1e-3 * diag);
    zFar = desc.zFar.value_or(farthest + 1e-3 * diag);
    return Camera::lookAtParallel(eye, target, up, desc.parallelHalfHeight.value_or(0.5 * diag), zNear,
                                  zFar, width, height);
  }
  zNear = desc.zNear.value_or(std::max(nearest * 0.99, 1e-3 * diag));
  zFar = desc.zFar.value_or(std::max(farthest * 1.01, zNear * 2.0));
  return Camera::lookAt(eye, target, up, desc.fovYDeg, zNear, zFar, width, height);
}

}  // namespace rs
