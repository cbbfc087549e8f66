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
  std::vector<double> depthErr;
  double colorSq = 0.0, valueSq = 0.0, valueAbs = 0.0;
  for (int y = 0; y < test.height; ++y) {
    for (int x = 0; x < test.width; ++x) {
      const size_t i = size_t(y) * size_t(test.width) + size_t(x);
      const bool a = test.hit(i), b = ref.hit(i);
      if (a != b) ++mismatch;
      if (a && b) {
        const double rayLength = glm::length(camera.ray(x, y).dir);  // world per unit t
        depthErr.push_back(std::abs(double(test.depth[i]) - double(ref.depth[i])) * rayLength /
                           cellSize);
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
    << ", \"value_max_abs\": " << formatNumber(valueMaxAbs) << "}";
  return s.str();
}

}  // namespace rs
