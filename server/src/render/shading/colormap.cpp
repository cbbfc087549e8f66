#include "render/shading/colormap.h"

#include <algorithm>
#include <cmath>

namespace rs {

ColorMap::ColorMap(std::vector<Stop> stops) : stops_(std::move(stops)) {
  std::sort(stops_.begin(), stops_.end(), [](const Stop& a, const Stop& b) { return a.x < b.x; });
}

std::optional<ColorMap> ColorMap::preset(const std::string& name) {
  if (name == "grayscale") return ColorMap({{0.0, Vec3d(0.0)}, {1.0, Vec3d(1.0)}});
  if (name == "viridis")  // 9 samples of matplotlib's viridis
    return ColorMap({{0.000, {0.267, 0.005, 0.329}}, {0.125, {0.279, 0.175, 0.483}},
                     {0.250, {0.230, 0.322, 0.546}}, {0.375, {0.173, 0.449, 0.558}},
                     {0.500, {0.128, 0.567, 0.551}}, {0.625, {0.158, 0.684, 0.502}},
                     {0.750, {0.369, 0.789, 0.383}}, {0.875, {0.678, 0.864, 0.190}},
                     {1.000, {0.993, 0.906, 0.144}}});
  if (name == "bone")
    return ColorMap({{0.0, {0.0, 0.0, 0.0}}, {0.375, {0.319, 0.319, 0.444}},
                     {0.75, {0.652, 0.777, 0.777}}, {1.0, {1.0, 1.0, 1.0}}});
  if (name == "coolwarm")
    return ColorMap({{0.0, {0.230, 0.299, 0.754}}, {0.5, {0.865, 0.865, 0.865}},
                     {1.0, {0.706, 0.016, 0.150}}});
  return std::nullopt;
}

Vec3d ColorMap::map(double x) const {
  if (std::isnan(x) || stops_.empty()) return Vec3d(0.0);
  x = std::clamp(x, 0.0, 1.0);
  if (x <= stops_.front().x) return stops_.front().rgb;
  for (size_t i = 1; i < stops_.size(); ++i) {
    if (x <= stops_[i].x) {
      const double f = (x - stops_[i - 1].x) / std::max(1e-300, stops_[i].x - stops_[i - 1].x);
      return glm::mix(stops_[i - 1].rgb, stops_[i].rgb, f);
    }
  }
  return stops_.back().rgb;
}

Vec3f labelColor(int64_t label) {
  const float h = std::fmod(float(label) * 0.6180339887f, 1.0f) * 6.0f;
  const float s = 0.55f, v = 0.92f;
  const int sector = int(h);
  const float f = h - float(sector), p = v * (1 - s), q = v * (1 - s * f), t = v * (1 - s * (1 - f));
  switch (sector % 6) {
    case 0: return {v, t, p};
    case 1: return {q, v, p};
    case 2: return {p, v, t};
    case 3: return {p, q, v};
    case 4: return {t, p, v};
    default: return {v, p, q};
  }
}

}  // namespace rs
