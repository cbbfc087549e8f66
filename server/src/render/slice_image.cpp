#include "render/slice_image.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>

#include <tbb/parallel_for.h>

#include "util/error.h"

namespace rs {

Vec3d SliceView::pixelCentre(int i, int j) const {
  const double s = rect[0] + (double(i) + 0.5) * (rect[2] - rect[0]) / double(width);
  const double t = rect[3] - (double(j) + 0.5) * (rect[3] - rect[1]) / double(height);
  return origin + s * u + t * v;
}

SliceView makeSliceView(const SlicePlane& plane, const Box3d& box, int width, int height,
                        const std::optional<std::array<double, 4>>& rect, const std::optional<Vec3d>& up) {
  SliceView view;
  view.plane = plane;
  view.width = width;
  view.height = height;
  const Vec3d n = plane.normal;
  if (plane.axis >= 0 && !up) {
    const int a = plane.axis;
    view.origin = Vec3d(0.0);
    view.origin[a] = plane.point[a];
    view.u = a == 0 ? Vec3d(0, 1, 0) : Vec3d(1, 0, 0);
    view.v = a == 2 ? Vec3d(0, 1, 0) : Vec3d(0, 0, 1);
  } else {
    Vec3d hint = up.value_or(std::abs(n.z) > std::cos(M_PI / 6.0) ? Vec3d(0, 1, 0) : Vec3d(0, 0, 1));
    Vec3d v = hint - glm::dot(hint, n) * n;
    const double len = glm::length(v);
    if (!(len > 1e-9 * std::max(1e-300, glm::length(hint)))) throw Error("up: must not be parallel to the normal");
    view.v = v / len;
    view.u = glm::cross(view.v, n);
    view.origin = plane.point;
  }
  if (rect) {
    const auto& r = *rect;
    if (!(r[2] > r[0]) || !(r[3] > r[1])) throw Error("rect: needs s0 < s1 and t0 < t1");
    view.rect = r;
    return view;
  }
  double s0 = kInf, s1 = -kInf, t0 = kInf, t1 = -kInf;
  for (int c = 0; c < 8; ++c) {
    const Vec3d q = (box.empty() ? Vec3d(0.0) : box.corner(c)) - view.origin;
    const double s = glm::dot(q, view.u), t = glm::dot(q, view.v);
    s0 = std::min(s0, s), s1 = std::max(s1, s), t0 = std::min(t0, t), t1 = std::max(t1, t);
  }
  if (!(s1 > s0)) s1 = s0 + 1.0;
  if (!(t1 > t0)) t1 = t0 + 1.0;
  // Square pixels: widen the narrower side about its centre.
  const double aspect = double(width) / double(height);
  if ((s1 - s0) / (t1 - t0) < aspect) {
    const double half = 0.5 * (t1 - t0) * aspect, c = 0.5 * (s0 + s1);
    s0 = c - half, s1 = c + half;
  } else {
    const double half = 0.5 * (s1 - s0) / aspect, c = 0.5 * (t0 + t1);
    t0 = c - half, t1 = c + half;
  }
  view.rect = {s0, t0, s1, t1};
  return view;
}

SliceImage renderSliceImage(const SliceSampler& sampler, const SliceView& view) {
  SliceImage img;
  img.view = view;
  const size_t n = size_t(view.width) * size_t(view.height);
  img.rgba.assign(n * 4, 0);
  img.values.assign(n, std::numeric_limits<float>::quiet_NaN());
  std::atomic<uint64_t> samples{0};
  tbb::parallel_for(0, view.height, [&](int j) {
    int32_t hint = -1;
    uint64_t hits = 0;
    for (int i = 0; i < view.width; ++i) {
      const double value = sampler.sample(view.pixelCentre(i, j), hint);
      if (std::isnan(value)) continue;
      const size_t k = size_t(j) * size_t(view.width) + size_t(i);
      const Vec4d c = sampler.color(value);
      for (int ch = 0; ch < 4; ++ch)
        img.rgba[k * 4 + size_t(ch)] = uint8_t(std::lround(std::clamp(c[ch], 0.0, 1.0) * 255.0));
      img.values[k] = float(value);
      ++hits;
    }
    samples += hits;
  });
  img.samples = samples.load();
  img.lo = kInf;
  img.hi = -kInf;
  for (float x : img.values)
    if (!std::isnan(x)) img.lo = std::min(img.lo, double(x)), img.hi = std::max(img.hi, double(x));
  return img;
}

}  // namespace rs
