// Error metrics between a frame and a reference frame of the same camera.
#pragma once

#include <string>
#include <vector>

#include "math/camera.h"
#include "render/frame.h"

namespace rs {

struct FrameError {
  int64_t pixels = 0;
  double hitMismatchFrac = 0.0;  // pixels hit in one frame and not in the other
  // Depth error along the ray, over pixels hit in both, in units of cellSize.
  double depthErrP50 = 0.0, depthErrP99 = 0.0, depthErrP999 = 0.0, depthErrMax = 0.0;
  // The same split by where the pixel lies in the reference frame: silhouette (a
  // neighbour of the 8 misses), grazing (the surface slope against the view exceeds
  // kGrazingSlope: more than ~76 degrees from facing the camera), interior (the rest).
  struct DepthClass {
    int64_t pixels = 0;
    double p50 = 0.0, p99 = 0.0, p999 = 0.0, max = 0.0;
  };
  static constexpr double kGrazingSlope = 4.0;  // depth change per pixel footprint (tan 76 deg)
  DepthClass silhouette, grazing, interior;
  // The pixels of the largest depth errors, largest first (up to kWorstPixels): where to look.
  struct WorstPixel {
    int x = 0, y = 0;
    const char* where = "";  // "silhouette", "grazing" or "interior"
    double err = 0.0;        // in units of cellSize
    double depth = 0.0, refDepth = 0.0;
  };
  static constexpr size_t kWorstPixels = 5;
  std::vector<WorstPixel> worst;
  // Colour over all pixels, 8-bit premultiplied RGB: RMSE, PSNR (99 when identical), max.
  double rmse = 0.0, psnrDb = 99.0, maxAbs = 0.0;
  // Frame::value over pixels with a value in both, divided by valueRange.
  double valueRmse = 0.0, valueMaxAbs = 0.0, valueMeanAbs = 0.0;

  std::string toJson() const;
};

FrameError compareFrames(const Frame& test, const Frame& reference, const Camera& camera,
                         double cellSize, double valueRange = 1.0);

}  // namespace rs
