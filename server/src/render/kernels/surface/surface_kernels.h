// Triangle surfaces (thesis ch. 5: the casting mold; organ and brain surfaces, CAD parts),
// ray traced with Embree's BVH and packet kernels (accel/surface/surface_bvh.h).
//
// Mode opaque: the surface shaded (Phong, two-sided, render/shading/phong.h) with smooth
// normals that keep sharp edges (data/tri_mesh.h cornerNormals), coloured by a per-vertex
// field through the colour map (linear over the triangle), or with color_data by a grid's
// field at the hit point (thesis 5.6.3; trilinear, or the nearest grid point with
// color_interpolation nearest; the material colour outside the grid or where a corner value
// is not finite), or by the material colour when the surface has no fields; hard shadows of directional lights by shadow rays (rtcOccluded);
// the clip box and near plane cut the surface (rays start where they enter the box, so a
// cut closed surface shows its inside); the client's depth bound ends rays early.
// Packets of 1, 4 (2x2) or 8 (4x2) rays go through rtcIntersect1/4/8.
//
// Defined behaviour on degenerate input: triangles without area are never hit (Embree's
// test, and the reference's); a ray meeting an edge or vertex shared by several triangles
// hits one of them (the watertight test: no pinholes), at the same depth; where a hit
// triangle's corner normals cancel, the geometric normal is used.
// The reference (render/reference/reference_surface.cpp) follows the same rules.
#pragma once

#include <memory>
#include <vector>

#include "data/tri_mesh.h"
#include "render/object_renderer.h"
#include "render/scene.h"

namespace rs {

class AccelCache;
class SurfaceBvh;
class TetLocator;
class TetMesh;
class Volume;

// Throws rs::Error naming what is wrong (mode, field, keys that surfaces do not take).
// colorVolume / colorMesh: the object's color_data (as loadScene loads it: a grid or a tet
// mesh), or null; share: what a playback's step renderers share (makeCastingPassCache).
std::unique_ptr<ObjectRenderer> makeSurfaceRenderer(std::shared_ptr<const TriMesh> mesh, const ObjectDesc& desc,
                                                    const std::vector<Light>& lights, AccelCache& cache,
                                                    std::shared_ptr<const Volume> colorVolume = nullptr,
                                                    std::shared_ptr<StepShare> share = nullptr,
                                                    std::shared_ptr<const TetMesh> colorMesh = nullptr);
// Over an explicit BVH (the benchmark, which times the build); a tet mesh's color_data comes
// with its point locator.
std::unique_ptr<ObjectRenderer> makeSurfaceRenderer(std::shared_ptr<const TriMesh> mesh, const ObjectDesc& desc,
                                                    const std::vector<Light>& lights,
                                                    std::shared_ptr<const SurfaceBvh> bvh,
                                                    std::shared_ptr<const Volume> colorVolume = nullptr,
                                                    std::shared_ptr<StepShare> share = nullptr,
                                                    std::shared_ptr<const TetLocator> colorMesh = nullptr);
// The surface's shared BVH (built into the cache once).
std::shared_ptr<const SurfaceBvh> surfaceBvhFor(const std::shared_ptr<const TriMesh>& mesh, AccelCache& cache);
// A tet mesh's point locator (color_data of surfaces; built into the cache once).
std::shared_ptr<const TetLocator> tetLocatorFor(const std::shared_ptr<const TetMesh>& mesh, AccelCache& cache);

// Checks the object's keys against what surfaces take (colorVolume / colorMesh: its
// color_data, or null); throws rs::Error.
void checkSurfaceObject(const TriMesh& mesh, const ObjectDesc& desc, const Volume* colorVolume = nullptr,
                        const TetMesh* colorMesh = nullptr);

// Mode casting (casting_renderer.cpp): the metal threshold (metal_iso, else the middle of
// the metal field's range) and the region bin of a result value (0..31 over [lo, hi]).
double castingMetalIso(const Volume& grid, const ObjectDesc& desc);
// A metal gradient below this fraction of max |corner| / cell edge is no gradient.
inline constexpr double kCastingGradientCancel = 1e-4;
int castingBin(double value, double lo, double hi);
std::unique_ptr<ObjectRenderer> makeCastingRenderer(std::shared_ptr<const TriMesh> mesh, const ObjectDesc& desc,
                                                    const std::vector<Light>& lights,
                                                    std::shared_ptr<const SurfaceBvh> bvh,
                                                    std::shared_ptr<const Volume> grid,
                                                    std::shared_ptr<StepShare> share = nullptr);
// What the casting renderers of one playback's steps share (5.6.5): the mold's first pass
// per pixel while the camera stands still, and the mold's boundary cells.
std::shared_ptr<StepShare> makeCastingPassCache();

// The colour window [lo, hi]: the object's window, else the values' range (lo < hi always).
inline void colorWindow(const ObjectDesc& desc, const ValueRange& r, double& lo, double& hi) {
  lo = desc.windowLo.value_or(r.valid() ? r.min : 0.0);
  hi = desc.windowHi.value_or(r.valid() ? r.max : 1.0);
  if (!(hi > lo)) hi = lo + 1.0;
}

// The world box a surface object can draw: its bounds cut by the clip box.
Box3d surfaceObjectBounds(const TriMesh& mesh, const ObjectDesc& desc);

}  // namespace rs
