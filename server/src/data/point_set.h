// Point sets (issue 25, part 1): the user's own particles (simulation tracers, cell
// positions, DEM or SPH particles, detected objects) with per-particle attributes and time
// steps. The server reads, validates and serves them; the page draws them (proto/protocol.md,
// "Particles") and merges them by depth with the server's frames.
//
// One layout for every format: `count` particles in each of `steps` steps, particle i of one
// step the same particle as i of the next (so the page can interpolate between steps). Files
// with ids (a CSV "id" column, a VTK "id" point array) are matched by id: a particle missing
// from a step has NaN positions there. Without ids, steps are matched by order (steps with
// fewer particles are padded with NaN).
//
// The order of the particles is a fixed pseudo-random permutation of the file's (the same in
// every step): any first k particles are a uniform subsample of all, which is the page's
// level of detail and what a bounded request sends (protocol `max_count`).
//
// Formats (openPointSet):
// - CSV (.csv, .txt): a header row; positions from x, y, z (any case) or ParaView's
//   "Points:0".."Points:2" (or the columns the `positions` option names); a time column
//   ("time", "t", "step", "timestep", "frame") groups rows into steps; an id column ("id",
//   "particle_id", "pid", "track", "track_id"); every other column is a scalar attribute,
//   and "name:0..2", "name_x/_y/_z" or "name[0..2]" triples are one vector attribute. Comma,
//   semicolon or tab separated; empty cells are NaN.
// - VTK polydata (.vtp): the points and their point arrays (1 or 3 components); the cells are
//   ignored. A ParaView file series (.vtp.series, JSON: {"files": [{"name", "time"}]}) gives
//   time steps, one file each, beside the series file.
// - HDF5 (.h5, .hdf5; data/loaders/hdf5_points.cpp): H5MD particle groups
//   (/particles/<group>/position/value, shape (T, N, 3) with .../time, and each other
//   element's value (T, N) or (T, N, 3)), or a positions dataset, (N, 3) or (T, N, 3), named
//   by the `positions` option or found by its name (position(s), coords, coordinates, points,
//   xyz), with the datasets beside it of shape (N), (N, 3), (T, N) or (T, N, 3) as attributes
//   and a (T) "time" dataset.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "data/data_set.h"
#include "math/types.h"

namespace rs {

struct PointAttribute {
  std::string name;
  int components = 1;         // 1 (scalar) or 3 (vector)
  std::vector<float> values;  // steps x count x components
  // Over every step's finite values: scalars their range, vectors the range of their length.
  double lo = 0.0, hi = 0.0;
};

class PointSet {
 public:
  std::string source;
  uint32_t count = 0;            // particles per step
  int steps = 1;
  std::vector<double> times;     // per step: the file's time values, or 0, 1, 2, ...
  std::vector<float> positions;  // steps x count x 3, world coordinates; NaN where absent
  std::vector<PointAttribute> attributes;
  std::vector<std::string> notes;
  bool matchedById = false;

  static constexpr uint32_t kMaxCount = 50'000'000;
  static constexpr int kMaxSteps = 100'000;

  const float* stepPositions(int step) const { return positions.data() + size_t(step) * count * 3; }
  // Over the finite positions of every step (empty when none is finite).
  Box3d bounds() const { return bounds_; }
  // Particles present (finite position) in a step.
  uint64_t present(int step) const;
  // An attribute by name; throws rs::Error listing the names that exist.
  const PointAttribute& attribute(const std::string& name) const;
  // The scalar a colour is made from, for one step: a scalar attribute's values, a vector's
  // length ("v") or one component ("v[1]"); "" = none (empty result). Throws rs::Error for a
  // name that does not exist (listing those that do).
  std::vector<float> channel(const std::string& spec, int step) const;
  // The range of channel(spec, step) over every step (a component's own range).
  std::pair<double, double> channelRange(const std::string& spec) const;
  // Throws naming the first inconsistency (sizes, counts, steps, non-finite times).
  void validate() const;
  MemoryReport memory() const;

  // Filled by the loaders (assemblePointSet).
  void finish();

 private:
  Box3d bounds_;
};

// A step as a reader yields it (before matching and the permutation).
struct PointStep {
  double time = 0.0;
  std::vector<float> xyz;                   // n x 3
  std::vector<int64_t> ids;                 // n, or empty
  std::vector<PointAttribute> attributes;  // values n x components (lo / hi unset)
};

// Steps to a PointSet: attributes checked alike in every step, particles matched by id (or
// by order), permuted, ranges and bounds computed. Throws rs::Error about source.
PointSet assemblePointSet(const std::string& source, std::vector<PointStep> steps, std::vector<std::string> notes);

struct PointSetOptions {
  // CSV: "a,b,c" names the position columns; HDF5: the positions dataset's path. "": found.
  std::string positions;
};

// By extension (see above). Throws rs::Error naming the file and the problem; checks sizes
// against the options' memory budget before it allocates.
std::shared_ptr<const PointSet> openPointSet(const std::string& path, const PointSetOptions& options,
                                             const LoadOptions& load = {});
// Readers (the formats above), for tests and fuzzers.
PointSet readPointCsv(const std::string& text, const std::string& source, const PointSetOptions& options,
                      const LoadOptions& load = {});
// data/loaders/hdf5_points.cpp; `image`: the file's bytes instead of a file (fuzzing).
PointSet readPointHdf5(const std::string& path, const PointSetOptions& options, const LoadOptions& load = {},
                       const std::string* image = nullptr);

extern const char* const kPointSetFormats;

}  // namespace rs
