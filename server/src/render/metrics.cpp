#include "render/metrics.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <vector>

#include "util/error.h"
#include "util/format.h"

namespace rs {

FrameError compareFrames(const Frame& test, const Frame& ref, const Camera& camera,
                         double cellSize, double valueRange) {
  if (test.width != ref.width || test.height != ref.height)
    throw errorf("cannot compare frames of ", test.width, "x", test.height, " and ", ref.width,
                 "x", ref.height);
  FrameError e;
  e.pixels = int64_t(test.pixelCount());
  int64_t mismatch = 0, values = 0;
  std::vector<double> depthErr, byClass[3];  // silhouette, grazing, interior
  const auto refHit = [&](int x, int y) {
    return x < 0 || y < 0 || x >= ref.width || y >= ref.height ||
           ref.hit(size_t(y) * size_t(ref.width) + size_t(x));  // outside the frame: no silhouette
  };
  double colorSq = 0.0, valueSq = 0.0, valueAbs = 0.0;
  for (int y = 0; y < test.height; ++y) {
    for (int x = 0; x < test.width; ++x) {
      const size_t i = size_t(y) * size_t(test.width) + size_t(x);
      const bool a = test.hit(i), b = ref.hit(i);
      if (a != b) ++mismatch;
      if (a && b) {
        const Ray3d ray = camera.ray(x, y);
        const double rayLength = glm::length(ray.dir);  // world per unit t
        const double err = std::abs(double(test.depth[i]) - double(ref.depth[i])) * rayLength / cellSize;
        depthErr.push_back(err);
        bool silhouette = false;
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) silhouette |= !refHit(x + dx, y + dy);
        int cls = silhouette ? 0 : 2;
        if (!silhouette) {
          // Depth slope: the larger central difference of the reference's depth over the
          // pixel footprint at this depth.
          const double t = ref.depth[i];
          const auto dAt = [&](int xx, int yy) { return double(ref.depth[size_t(yy) * size_t(ref.width) + size_t(xx)]); };
          // The world distance between neighbouring rays at depth t (perspective and parallel).
          const auto at = [&](const Ray3d& r) { return r.origin + t * r.dir; };
          const double footX = glm::length(at(camera.ray(std::min(x + 1, ref.width - 1), y)) - at(ray));
          const double footY = glm::length(at(camera.ray(x, std::min(y + 1, ref.height - 1))) - at(ray));
          const double sx = x > 0 && x + 1 < ref.width && footX > 0.0
                                ? std::abs(dAt(x + 1, y) - dAt(x - 1, y)) * rayLength / (2.0 * footX) : 0.0;
          const double sy = y > 0 && y + 1 < ref.height && footY > 0.0
                                ? std::abs(dAt(x, y + 1) - dAt(x, y - 1)) * rayLength / (2.0 * footY) : 0.0;
          if (std::max(sx, sy) > FrameError::kGrazingSlope) cls = 1;
        }
        byClass[cls].push_back(err);
        static const char* const kWhere[3] = {"silhouette", "grazing", "interior"};
        if (e.worst.size() < FrameError::kWorstPixels || err > e.worst.back().err) {
          if (e.worst.size() == FrameError::kWorstPixels) e.worst.pop_back();
          const FrameError::WorstPixel w{x, y, kWhere[cls], err, double(test.depth[i]), double(ref.depth[i])};
          e.worst.insert(std::upper_bound(e.worst.begin(), e.worst.end(), w,
                                          [](const auto& p, const auto& q) { return p.err > q.err; }),
                         w);
        }
      }
      for (int ch = 0; ch < 3; ++ch) {
        const double d = double(test.rgba[i * 4 + size_t(ch)]) - double(ref.rgba[i * 4 + size_t(ch)]);
        colorSq += d * d;
        e.maxAbs = std::max(e.maxAbs, std::abs(d));
      }
      if (!std::isnan(test.value[i]) && !std::isnan(ref.value[i])) {
        const double d = std::abs(double(test.value[i]) - double(ref.value[i])) / valueRange;
        ++values;
        valueSq += d * d;
        valueAbs += d;
        e.valueMaxAbs = std::max(e.valueMaxAbs, d);
      }
    }
  }
  e.hitMismatchFrac = e.pixels ? double(mismatch) / double(e.pixels) : 0.0;
  if (!depthErr.empty()) {
    std::sort(depthErr.begin(), depthErr.end());
    const auto pct = [&](double q) {
      return depthErr[std::min(depthErr.size() - 1, size_t(q * double(depthErr.size() - 1) + 0.5))];
    };
    e.depthErrP50 = pct(0.5);
    e.depthErrP99 = pct(0.99);
    e.depthErrP999 = pct(0.999);
    e.depthErrMax = depthErr.back();
  }
  FrameError::DepthClass* classes[3] = {&e.silhouette, &e.grazing, &e.interior};
  for (int c = 0; c < 3; ++c) {
    std::vector<double>& v = byClass[c];
    if (v.empty()) continue;
    std::sort(v.begin(), v.end());
    const auto pct = [&](double q) { return v[std::min(v.size() - 1, size_t(q * double(v.size() - 1) + 0.5))]; };
    *classes[c] = {int64_t(v.size()), pct(0.5), pct(0.99), pct(0.999), v.back()};
  }
  const double mse = e.pixels ? colorSq / double(e.pixels * 3) : 0.0;
  e.rmse = std::sqrt(mse);
  e.psnrDb = mse > 0.0 ? std::min(99.0, 10.0 * std::log10(255.0 * 255.0 / mse)) : 99.0;
  if (values) {
    e.valueRmse = std::sqrt(valueSq / double(values));
    e.valueMeanAbs = valueAbs / double(values);
  }
  return e;
}

std::string FrameError::toJson() const {
  std::ostringstream s;
  s << "{\"pixels\": " << pixels << ", \"hit_mismatch_frac\": " << formatNumber(hitMismatchFrac)
    << ", \"depth_err_p50\": " << formatNumber(depthErrP50)
    << ", \"depth_err_p99\": " << formatNumber(depthErrP99)
    << ", \"depth_err_p999\": " << formatNumber(depthErrP999)
    << ", \"depth_err_max\": " << formatNumber(depthErrMax) << ", \"rmse\": " << formatNumber(rmse)
    << ", \"psnr_db\": " << formatNumber(psnrDb) << ", \"max_abs\": " << formatNumber(maxAbs)
    << ", \"value_rmse\": " << formatNumber(valueRmse)
    << ", \"value_mean_abs\": " << formatNumber(valueMeanAbs)
    << ", \"value_max_abs\": " << formatNumber(valueMaxAbs);
  const std::pair<const char*, const DepthClass*> classes[] = {
      {"silhouette", &silhouette}, {"grazing", &grazing}, {"interior", &interior}};
  s << ", \"depth_err_by_class\": {";
  for (size_t c = 0; c < 3; ++c) {
    const DepthClass& d = *classes[c].second;
    s << (c ? ", " : "") << "\"" << classes[c].first << "\": {\"pixels\": " << d.pixels
      << ", \"p50\": " << formatNumber(d.p50) << ", \"p99\": " << formatNumber(d.p99)
      << ", \"p999\": " << formatNumber(d.p999) << ", \"max\": " << formatNumber(d.max) << "}";
  }
  s << "}, \"worst_pixels\": [";
  for (size_t k = 0; k < worst.size(); ++k) {
    const WorstPixel& w = worst[k];
    s << (k ? ", " : "") << "{\"x\": " << w.x << ", \"y\": " << w.y << ", \"where\": \"" << w.where
      << "\", \"err\": " << formatNumber(w.err) << ", \"depth\": " << formatNumber(w.depth)
      << ", \"ref_depth\": " << formatNumber(w.refDepth) << "}";
  }
  s << "]}";
  return s.str();
}

}  // namespace rs
