// A slice plane as a 2D image (the page's axial / coronal / sagittal views, get_slice): the
// field sampled exactly at every pixel centre of a rectangle on the plane (SliceSampler: the
// renderer's and the 3D view's samples), its colour and its value.
//
// Plane coordinates: world p = origin + s u + t v, (u, v, normal) right-handed orthonormal.
// Axis planes: origin on the axis (the other coordinates 0), so s and t are world
// coordinates: x (sagittal) u = +y, v = +z; y (coronal) u = +x, v = +z; z (axial) u = +x,
// v = +y. Other planes: origin = the plane's point, v = `up` projected onto the plane (default
// +z, or +y when the normal is within 30 degrees of z), u = v x normal.
// Pixel (i, j), rows from the top, has its centre at s = s0 + (i + 0.5) (s1 - s0) / width,
// t = t1 - (j + 0.5) (t1 - t0) / height. The default rectangle is the box's extent on the plane,
// widened on one side pair so that pixels are square.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <vector>

#include "render/kernels/slice/slice_renderer.h"

namespace rs {

struct SliceView {
  SlicePlane plane;
  Vec3d origin{0.0}, u{1.0, 0.0, 0.0}, v{0.0, 1.0, 0.0};
  std::array<double, 4> rect{0.0, 0.0, 1.0, 1.0};  // s0, t0, s1, t1
  int width = 1, height = 1;
  Vec3d pixelCentre(int i, int j) const;
};

// Throws rs::Error for an up vector along the normal or an empty rectangle.
SliceView makeSliceView(const SlicePlane& plane, const Box3d& box, int width, int height,
                        const std::optional<std::array<double, 4>>& rect = std::nullopt,
                        const std::optional<Vec3d>& up = std::nullopt);

struct SliceImage {
  SliceView view;
  std::vector<uint8_t> rgba;   // width x height x 4, rows from the top; alpha 0 where no value
  std::vector<float> values;   // NaN where no value
  double lo = 0.0, hi = 0.0;   // the values' range on the image (lo > hi: none)
  uint64_t samples = 0;        // pixels with a value
};

// In parallel over rows.
SliceImage renderSliceImage(const SliceSampler& sampler, const SliceView& view);

}  // namespace rs
