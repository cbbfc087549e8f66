// Point location in a tet mesh: which tet holds a point, with its barycentric coordinates.
// For values of a tet mesh's point field at arbitrary points (a surface coloured by a tet
// mesh's field, thesis 5.6.3, P1 interpolation as the tet kernels).
//
// Uniform bins over the mesh's bounds (about two tets per bin), each listing the tets whose
// boxes overlap it (CSR arrays). A query tests the candidates of its bin in double and takes
// the tet whose smallest barycentric coordinate is largest (a point on a shared face or edge
// belongs to either tet with the same value). A point outside every tet by at most
// kOutside (in barycentric units: a fraction of the tet's size) takes the nearest tet's value
// with its coordinates clamped: hits on a surface that is the mesh's boundary lie a float
// rounding outside as often as inside. Tets without volume are never found.
//
// Immutable once built; queries are thread-safe.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <vector>

#include "data/tet_mesh.h"

namespace rs {

class TetLocator {
 public:
  static constexpr double kOutside = 1e-3;  // barycentric slack (points on the boundary, rounding)
  static constexpr int kWalk = 16;
  static constexpr double kBoundsPad = 1e-5;  // of the bounds' size: points a rounding outside them

  static TetLocator build(std::shared_ptr<const TetMesh> mesh);
  // The tet holding p and p's barycentric coordinates in it (weights of its 4 vertices, sum 1),
  // or false outside the mesh. hint: a tet near p (the previous pixel's), or -1; from it the
  // query walks across faces towards p (at most kWalk steps, the face opposite the most
  // negative coordinate each time) before it looks in the bins. Neighbouring hits of a
  // surface lie in the same or adjacent tets, so most queries take a step or two.
  bool locate(const Vec3d& p, int32_t& tet, std::array<double, 4>& bary, int32_t hint = -1) const;
  // The field's value at p (barycentric, or the tet's nearest vertex's with nearest), NaN
  // outside the mesh or where a used vertex value is not finite. hint as for locate; set to
  // the tet found (unchanged when none).
  double sample(const MeshField& field, const Vec3d& p, bool nearest, int32_t* hint = nullptr) const;

  const TetMesh& mesh() const { return *mesh_; }
  const std::shared_ptr<const TetMesh>& meshPtr() const { return mesh_; }
  uint64_t bytes() const;

 private:
  std::shared_ptr<const TetMesh> mesh_;
  Box3d bounds_;
  int bins_[3] = {1, 1, 1};
  Vec3d invBin_{1.0};
  std::vector<uint32_t> start_;  // bins + 1 offsets into tets_
  std::vector<int32_t> tets_;
  bool binOf(const Vec3d& p, int b[3]) const;
  bool barycentric(int32_t t, const Vec3d& p, std::array<double, 4>& w) const;
  static void clampInside(std::array<double, 4>& w);
};

// Barycentric coordinates of p in the tet (a, b, c, d) by signed volumes, in double; false when
// the tet has no volume.
bool tetBarycentric(const Vec3d& a, const Vec3d& b, const Vec3d& c, const Vec3d& d, const Vec3d& p,
                    std::array<double, 4>& bary);

}  // namespace rs
