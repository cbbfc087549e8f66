// Tracers in a tet mesh's vector field (issue 25): the three components are point fields of
// the mesh ("v" names the VTK vector array's v[0], v[1], v[2]; or "vx,vy,vz"), interpolated
// linearly in each tet (P1, barycentric, as the tet kernels sample), the tet found by the
// locator walking from the tracer's last tet (accel/tet/tet_locator.h). One time step.
#pragma once

#include <array>
#include <memory>
#include <string>

#include "accel/tet/tet_locator.h"
#include "data/advection.h"

namespace rs {

class TetVectorField : public VectorField {
 public:
  // Throws rs::Error naming the fields that are missing (and those that exist).
  static std::unique_ptr<TetVectorField> make(std::shared_ptr<const TetMesh> mesh, const std::string& spec);

  Sample sample(const Vec3d& p, double t, Vec3d& v, int32_t* hint = nullptr) const override;
  double maxSpeed() const override { return maxSpeed_; }
  // The edge of a cube of the mesh's mean tet volume.
  double minCell() const override { return cell_; }
  Box3d bounds() const override { return locator_.mesh().bounds(); }
  int timeSteps() const override { return 1; }
  const std::string& component(int i) const override { return names_[size_t(i)]; }
  std::vector<Vec3d> largest(const std::string& by, int n, int step) const override;

 private:
  explicit TetVectorField(TetLocator locator) : locator_(std::move(locator)) {}
  TetLocator locator_;
  std::array<const MeshField*, 3> fields_{};
  std::array<std::string, 3> names_;
  double maxSpeed_ = 0.0, cell_ = 1.0;
};

}  // namespace rs
