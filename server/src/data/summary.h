// What a client needs to know about a field to edit its view: the value histogram (behind
// a transfer-function editor), the distinct values of label maps (region toggles), and a
// coarse box-filtered preview grid (client-side particle advection along its gradient,
// without the full data leaving the server).
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "data/field_data.h"
#include "data/volume.h"
#include "math/types.h"

namespace rs {

inline constexpr int kHistogramBins = 256;
inline constexpr size_t kMaxLabelValues = 1024;  // more distinct values: not a label map
inline constexpr int kMaxPreview = 128;          // largest preview dimension

struct FieldSummary {
  ValueRange range;
  // Bin b counts values v with lo + b (hi - lo) / 256 <= v < lo + (b + 1) (hi - lo) / 256
  // (the maximum in the last bin); lo, hi = the range. Non-finite values are not counted.
  std::array<uint64_t, kHistogramBins> histogram{};
  // Distinct values of an integer field when there are at most kMaxLabelValues of them.
  std::vector<int32_t> labels;
  bool hasLabels = false;
  // Preview: dims[a] = ceil(volume dims / f[a]) with f[a] = ceil(dims / previewMax); voxel
  // i is the mean of points [i f, (i + 1) f), mapped to 0..255 over the range, x fastest.
  // It spans the volume's bounds (uniformly, also for non-uniform rectilinear grids).
  std::array<int, 3> previewDims{0, 0, 0};
  std::vector<uint8_t> preview;
};

// previewMax 0: no preview; else 2..kMaxPreview (callers validate).
FieldSummary summarizeGridField(const Volume& volume, const FieldData& field, int previewMax);
FieldSummary summarizeValues(const std::vector<float>& values);

}  // namespace rs
