// The SIMD tetrahedral-mesh ray tracer (thesis ch. 4): packets of W rays traverse the
// min/max skd-tree (4.5.1) and test tets with the barycentric ray-tet test (Alg. 12, in
// its SIMD form Alg. 13); volume modes walk from tet to tet through the neighbours
// (4.5.4), each lane in its own tet, with re-entry passes for non-convex meshes (4.7.3).
//
// Modes: opaque (the mesh as a solid, coloured by a field), iso, semi-iso-above/-below
// (accelerated by the min/max tree, 4.5.3), volume (emission-absorption, 1D transfer
// function, early ray termination), mip, xray. Features (4.7): near-plane and clip-box
// cuts, mesh clipping (whole tets), mesh edges, iso lines, colour by another field,
// regions of interest (importance bits) without a rebuild, shadow rays.
//
// Defined behaviour on degenerate input (tested by tests/render/hard_cases_tet_test.cpp):
//   - a tet with a NaN or +-Inf vertex value of the rendered field is empty in every mode:
//     not drawn, adding nothing to volume rendering, MIP or x-ray; rays pass through it to
//     the tets behind (its record is flat, accel/tet/tet_accel.cpp). Non-finite values are
//     left out of the field's range (the default window);
//   - tets thinner than float records can hold (slivers) are flat in the same way;
//   - a clip box without interior draws nothing;
//   - where a ray meets the surface exactly at an edge or vertex of it (several faces or
//     tets tie), the hit met most head-on is taken; where tied faces meet at an angle, or the
//     ray enters through an inner face (only an edge or vertex of the hit tet is on the
//     surface), the surface has no normal there and is shaded facing the viewer.
// The reference (render/reference/reference_tets.cpp) follows the same rules.
#pragma once

#include <memory>
#include <vector>

#include "data/tet_mesh.h"
#include "render/object_renderer.h"
#include "render/scene.h"

namespace rs {

class AccelCache;
class TetAccel;

// Throws rs::Error naming what is wrong (mode, field, regions, packet width).
std::unique_ptr<ObjectRenderer> makeTetRenderer(std::shared_ptr<const TetMesh> mesh, const ObjectDesc& desc,
                                                const std::vector<Light>& lights, AccelCache& cache);

// The shared skd-tree and records of a mesh and field (built into the cache once).
std::shared_ptr<const TetAccel> tetAccelFor(const std::shared_ptr<const TetMesh>& mesh, const std::string& field,
                                            AccelCache& cache);

// A renderer over an explicit structure (deformation benchmarks and tests).
std::unique_ptr<ObjectRenderer> makeTetRenderer(std::shared_ptr<const TetMesh> mesh, const ObjectDesc& desc,
                                                const std::vector<Light>& lights,
                                                std::shared_ptr<const TetAccel> accel);

// The world box a tet object can draw: the mesh bounds, cut by the clip box unless the
// object clips whole tets (mesh_clip).
Box3d tetObjectBounds(const TetMesh& mesh, const ObjectDesc& desc);

}  // namespace rs
