// Procedural data sets, usable by name wherever a file is accepted:
//
//   gen:NAME:SIZE[:key=value[,key=value...]]
//
// SIZE is N (N^3 grid points) or NXxNYxNZ; for meshes it is the generator's level.
// Volumes (values on grid points, domain [-1, 1]^3 unless stated):
//   marschner-lobb  Marschner & Lobb 1994 test signal, f_M = 6, alpha = 0.25 (iso 0.5)
//   sphere          distance to the centre, 1 at the middle of a face (iso r: sphere of radius r)
//   ramp            linear ramp (x + 1) / 2 along dir=x|y|z: trilinear interpolation is
//                   exact, so every iso surface is an exact plane
//   plateau         radial ramp with a shell where the value is exactly 0.5 (r in [0.3, 0.6])
//   sheet           one-voxel-thin sheet of 1 on the middle z plane, 0 elsewhere
//   checker         checkerboard of 0 and 1 per grid point
//   mask            boolean (0/1): a ball of radius 0.6 with a smaller ball touching it
//   labels          label ids (uint8): shells 1 + floor(r / 0.9 * count) of an ellipsoidal
//                   radius r, 0 outside; option count=K (default 8, up to 250)
// Volume options: type=uint8|uint16|int16|float32 (default float32; integer types quantize
//   [0, 1] to the type's full range), steps=T time steps (the shape breathes/moves with t),
//   grid=uniform|nonuniform (nonuniform: quadratically graded planes on every axis),
//   scale=S (domain [-S, S]^3), origin=X (shifts the domain by X on every axis).
// Meshes:
//   tetcube         thesis 4.8.1: the unit cube in (2^Q)^3 sub-cubes of 5 tets each,
//                   split orientation alternating in a checkerboard so faces match;
//                   field "distance" = distance of each vertex to the cube's corner (0, 0, 0);
//                   option origin=X shifts the points by X on every axis (the field stays)
#pragma once

#include <string>

#include "data/data_set.h"

namespace rs {

bool isGeneratorSpec(const std::string& spec);
// Throws rs::Error naming the spec part that is wrong and what is allowed.
DataSet generate(const std::string& spec, const LoadOptions& options);

}  // namespace rs
