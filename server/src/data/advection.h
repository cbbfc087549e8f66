// Tracers in a grid's vector field (issue 25, part 2): the field's three components sampled
// trilinearly at world points, and particles advected by the classical fourth-order
// Runge-Kutta method (RK4) with a fixed step.
//
// The vector field: three fields of one grid. A VTK vector array "v" loads as the fields
// "v[0]", "v[1]", "v[2]" (data/loaders/vtk_loader.cpp), so the spec "v" names them; or
// "vx,vy,vz" names three fields. Time-varying fields: each time step of the components is a
// snapshot; between snapshots the velocity is interpolated linearly in time (steps one
// `step_time` apart).
//
// The step: `step_cells` (default 0.25) is how far the fastest point of the field moves in
// one step, in cells of the grid's smallest cell edge: dt = step_cells * min_cell / max_speed.
// A tracer stops when it leaves the grid (its last point is the last inside), where the field
// is not finite, or after `steps` steps.
//
// Exactness: trilinear interpolation reproduces fields linear in x, y, z, so on a rotation
// field v = (-y, x, 0) only RK4's error remains; its radius drift per revolution at the
// default step is below 1e-9 of the radius (data_tests Advection.*).
#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "data/volume.h"
#include "math/types.h"

namespace rs {

// A velocity field the tracers move in: a grid's (GridVectorField, below) or a tet mesh's
// (accel/tet/tet_vector_field.h: P1 in each tet, through the tet locator).
class VectorField {
 public:
  virtual ~VectorField() = default;
  enum class Sample { kOk, kOutside, kNotFinite };
  // The velocity at p at time t (in time steps, fractional: linear between steps; clamped to
  // the first and last step); kOutside outside the domain, kNotFinite where a value used is
  // not. hint: the caller's state between calls of one tracer (a tet mesh walks from the last
  // tet found), or null.
  virtual Sample sample(const Vec3d& p, double t, Vec3d& v, int32_t* hint = nullptr) const = 0;
  virtual double maxSpeed() const = 0;
  // The length step_cells counts in (a grid's smallest cell edge; a tet mesh's mean tet size).
  virtual double minCell() const = 0;
  virtual Box3d bounds() const = 0;
  virtual int timeSteps() const = 0;
  virtual const std::string& component(int i) const = 0;
  // The n points (grid points, mesh vertices) where `by` is largest at time step `step` (""
  // or "speed": the field's length; else a field of the data by name), the larger first,
  // ties by index; never where it is not finite. Throws rs::Error for a missing field.
  virtual std::vector<Vec3d> largest(const std::string& by, int n, int step) const = 0;
};

class GridVectorField : public VectorField {
 public:
  // Throws rs::Error naming the fields that are missing (and those that exist), a grid with
  // fewer than two points on an axis, or components whose time steps differ.
  static GridVectorField make(std::shared_ptr<const Volume> volume, const std::string& spec);

  Sample sample(const Vec3d& p, double t, Vec3d& v, int32_t* hint = nullptr) const override;
  double maxSpeed() const override { return maxSpeed_; }
  double minCell() const override { return volume_->minCellSize(); }
  Box3d bounds() const override { return volume_->bounds(); }
  int timeSteps() const override { return steps_; }
  const Volume& volume() const { return *volume_; }
  // The speed at grid point i (x fastest) of a time step (NaN where a component is not finite).
  double speedAt(int64_t i, int step) const;
  const std::string& component(int i) const override { return names_[size_t(i)]; }
  std::vector<Vec3d> largest(const std::string& by, int n, int step) const override;

 private:
  std::shared_ptr<const Volume> volume_;
  std::array<const Field*, 3> fields_{};
  // Per step and component the values as float: the field's own storage when it is float32,
  // else a copy (owned_). Per axis: regular (index by scaling) or not (binary search).
  std::vector<std::array<const float*, 3>> values_;
  std::vector<std::vector<float>> owned_;
  std::array<bool, 3> regular_{};
  std::array<double, 3> lo_{}, invStep_{};
  std::array<std::string, 3> names_;
  int steps_ = 1;
  double maxSpeed_ = 0.0;
  Sample sampleStep(const Vec3d& p, int step, Vec3d& v) const;
};

// The component names a vector spec means: "v" -> v[0], v[1], v[2] (a VTK vector array);
// "a,b,c" -> a, b, c. Throws rs::Error for a malformed spec.
std::array<std::string, 3> vectorComponents(const std::string& spec);

struct AdvectOptions {
  double stepCells = 0.25;  // the fastest point moves this many (smallest) cells per step
  int steps = 100;          // steps per tracer at most
  int keepEvery = 1;        // a track keeps every k-th point (and the last)
  double startTime = 0.0;   // the field's time (in its time steps) at the seeds
  double stepTime = 1.0;    // field time steps per unit of advection time (time-varying fields)
};

struct Track {
  std::vector<Vec3d> points;  // the seed first
  enum class End { kSteps, kLeft, kNotFinite, kStill } end = End::kSteps;
};

// dt of one step for these options (world time units of the field's velocity).
double advectionStep(const VectorField& field, const AdvectOptions& options);
// Every seed advected (in parallel); seeds outside the grid give one-point tracks that left.
std::vector<Track> advect(const VectorField& field, const std::vector<Vec3d>& seeds,
                          const AdvectOptions& options);
// One RK4 step of dt from p, the field at time fieldTime (its steps; a stage at advection
// time s past the start sees fieldTime + s * stepTime); p is unchanged unless kOk.
VectorField::Sample rk4Step(const VectorField& field, Vec3d& p, double fieldTime, double dt, double stepTime,
                            int32_t* hint = nullptr);

const char* trackEndName(Track::End e);

// Seeding (issue 25, "seeds placed by the user or the server's seeding of the field's largest
// values"):
// The n grid points where `by` is largest at the field's time step `step` ("" or "speed": the
// field's length; else a field of the grid by name), the larger first, ties by index; points
// where it is not finite never. Throws rs::Error for a field the grid lacks.
std::vector<Vec3d> seedsAtLargest(const VectorField& field, const std::string& by, int n, int step);
// n seeds spread evenly over the part of the plane (through origin, normal) inside box: a
// square lattice, as fine as n needs, every point inside the box. Fewer when the plane misses
// the box (none) or touches it at an edge. Throws rs::Error for a zero normal.
std::vector<Vec3d> seedsOnPlane(const Box3d& box, const Vec3d& origin, const Vec3d& normal, int n);

}  // namespace rs
