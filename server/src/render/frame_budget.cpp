#include "render/frame_budget.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace rs {

namespace {

constexpr double kCostAlpha = 0.3;         // moving average of a rung's cost per pixel
constexpr double kErrorAlpha = 0.5;        // of a rung's measured error
constexpr double kSlopeAlpha = 0.3;        // of the frames' colour slope
constexpr double kGuessMsPerPixel = 1e-4;  // before any frame: 26 ms for 512 x 512

int rungPixels(int rung, int w, int h) {
  const double s = kBudgetScales[size_t(rung)];
  return scaledSize(w, s) * scaledSize(h, s);
}

}  // namespace

FrameQuality FrameBudget::rungQuality(int rung, const Scene& scene) const {
  FrameQuality q;
  q.rung = std::clamp(rung, 0, kBudgetRungs - 1);
  q.scale = kBudgetScales[size_t(q.rung)];
  if (q.rung > 0) {
    q.mipLevels = scene.exactMip ? kBudgetMipLevels : 0;
    q.pyramidLevel = scene.pyramidLevel[size_t(q.rung)];
  }
  return q;
}

double FrameBudget::predictMs(int rung, int w, int h) const {
  double perPixel = costPerPixelMs_[size_t(rung)];
  if (perPixel <= 0.0) {  // the nearest rung measured, else the guess
    perPixel = kGuessMsPerPixel;
    for (int d = 1; d < kBudgetRungs; ++d) {
      const int lo = rung - d, hi = rung + d;
      if (lo >= 0 && costPerPixelMs_[size_t(lo)] > 0.0) { perPixel = costPerPixelMs_[size_t(lo)]; break; }
      if (hi < kBudgetRungs && costPerPixelMs_[size_t(hi)] > 0.0) { perPixel = costPerPixelMs_[size_t(hi)]; break; }
    }
  }
  return perPixel * double(rungPixels(rung, w, h));
}

double FrameBudget::priorError(int rung, const Scene& scene) const {
  if (rung <= 0) return 0.0;
  const double s = kBudgetScales[size_t(rung)];
  const double g = std::max(0.0, slope_);
  const double eScale = g * std::sqrt((s * s - 1.0) / 12.0);
  const double eLevels = scene.exactMip ? 1.0 / (double(kBudgetMipLevels) * std::sqrt(3.0)) : 0.0;
  return std::sqrt(eScale * eScale + eLevels * eLevels);
}

double FrameBudget::estimatedError(int rung, const Scene& scene) const {
  if (rung <= 0) return 0.0;
  if (calibrated(rung)) return calibratedError_[size_t(rung)];
  return priorError(rung, scene);
}

int FrameBudget::choose(const BudgetSettings& settings, int w, int h, const Scene& scene) const {
  std::vector<int> eligible;
  for (int r = 0; r < kBudgetRungs; ++r)
    if (settings.maxError <= 0.0 || estimatedError(r, scene) <= settings.maxError) eligible.push_back(r);
  // Rung 0 has no error, so eligible is never empty.
  if (settings.targetFps > 0.0) {
    const double budgetMs = 1000.0 / settings.targetFps;
    for (int r : eligible)
      if (predictMs(r, w, h) <= budgetMs) return r;
  }
  return eligible.back();
}

int FrameBudget::refineStep(int rung, int w, int h, double availableMs) const {
  for (int r = 1; r < rung; ++r)
    if (predictMs(r, w, h) <= availableMs) return r;
  return 0;
}

void FrameBudget::observeCost(int rung, int pixels, double ms) {
  if (pixels <= 0 || !(ms >= 0.0)) return;
  double& c = costPerPixelMs_[size_t(rung)];
  const double perPixel = std::max(ms, 1e-3) / double(pixels);
  c = c > 0.0 ? c + kCostAlpha * (perPixel - c) : perPixel;
}

void FrameBudget::observeFrame(const Frame& frame, double scale) {
  bool anyHit = false;
  for (size_t i = 0; i < frame.pixelCount() && !anyHit; ++i) anyHit = frame.hit(i);
  if (!anyHit) return;
  const double g = frameSlope(frame, scale);
  slope_ = slope_ >= 0.0 ? slope_ + kSlopeAlpha * (g - slope_) : g;
}

void FrameBudget::calibrate(int rung, double measuredError) {
  if (rung <= 0 || !(measuredError >= 0.0)) return;
  double& e = calibratedError_[size_t(rung)];
  e = e >= 0.0 ? e + kErrorAlpha * (measuredError - e) : measuredError;
}

double frameSlope(const Frame& frame, double scale) {
  const int w = frame.width, h = frame.height;
  double sumX = 0.0, sumY = 0.0;
  uint64_t nX = 0, nY = 0;
  auto diff2 = [&](size_t a, size_t b) {
    double s = 0.0;
    for (int c = 0; c < 3; ++c) {
      const double d = double(frame.rgba[4 * a + size_t(c)]) - double(frame.rgba[4 * b + size_t(c)]);
      s += d * d;
    }
    return s / 3.0;
  };
  // At most about 128 rows: a statistic, not an image (0.8 ms instead of 3 ms at 512^2).
  const int rowStep = std::max(1, h / 128);
  for (int y = 0; y < h; y += rowStep)
    for (int x = 0; x < w; ++x) {
      const size_t i = size_t(y) * size_t(w) + size_t(x);
      // Pairs with at least one hit: silhouettes step to the background's colour 0, as
      // the error metric counts them.
      const bool hit = frame.hit(i);
      if (x + 1 < w && (hit || frame.hit(i + 1))) { sumX += diff2(i, i + 1); ++nX; }
      if (y + 1 < h && (hit || frame.hit(i + size_t(w)))) { sumY += diff2(i, i + size_t(w)); ++nY; }
    }
  if (nX == 0 && nY == 0) return 0.0;
  const double mx = nX ? sumX / double(nX) : 0.0, my = nY ? sumY / double(nY) : 0.0;
  return std::sqrt(mx + my) / 255.0 / std::max(1.0, scale);
}

namespace {

// Bilinear weights of a viewport pixel centre between texel centres of an axis: texels
// i0, i1 = i0 + 1 (clamped) and the weight of i1.
struct Tap {
  int i0, i1;
  float f;
};

std::vector<Tap> bilinearTaps(int viewport, int texels) {
  std::vector<Tap> taps(static_cast<size_t>(viewport));
  for (int x = 0; x < viewport; ++x) {
    const double u = (double(x) + 0.5) * double(texels) / double(viewport) - 0.5;
    const double fl = std::floor(u);
    const int i0 = int(fl);
    taps[size_t(x)] = {std::clamp(i0, 0, texels - 1), std::clamp(i0 + 1, 0, texels - 1), float(u - fl)};
  }
  return taps;
}

}  // namespace

double upsampledError(const Frame& coarse, const Frame& full, Upsampling upsampling) {
  const int W = full.width, H = full.height, cw = coarse.width, ch = coarse.height;
  if (W <= 0 || H <= 0 || cw <= 0 || ch <= 0) return 0.0;
  const std::vector<Tap> tx = bilinearTaps(W, cw), ty = bilinearTaps(H, ch);
  double sum = 0.0;
  uint64_t n = 0;
  for (int y = 0; y < H; ++y) {
    const Tap& b = ty[size_t(y)];
    const int cy = std::min(ch - 1, int((2 * int64_t(y) + 1) * ch / (2 * int64_t(H))));  // nearest: hit or not
    for (int x = 0; x < W; ++x) {
      const Tap& a = tx[size_t(x)];
      const int cx = std::min(cw - 1, int((2 * int64_t(x) + 1) * cw / (2 * int64_t(W))));
      const size_t i = size_t(y) * size_t(W) + size_t(x);
      if (!full.hit(i) && !coarse.hit(size_t(cy) * size_t(cw) + size_t(cx))) continue;
      if (upsampling == Upsampling::kNearest) {
        const size_t j = size_t(cy) * size_t(cw) + size_t(cx);
        for (int c = 0; c < 3; ++c) {
          const double d = double(full.rgba[4 * i + size_t(c)]) - double(coarse.rgba[4 * j + size_t(c)]);
          sum += d * d;
        }
        ++n;
        continue;
      }
      const uint8_t* p00 = &coarse.rgba[4 * (size_t(b.i0) * size_t(cw) + size_t(a.i0))];
      const uint8_t* p01 = &coarse.rgba[4 * (size_t(b.i0) * size_t(cw) + size_t(a.i1))];
      const uint8_t* p10 = &coarse.rgba[4 * (size_t(b.i1) * size_t(cw) + size_t(a.i0))];
      const uint8_t* p11 = &coarse.rgba[4 * (size_t(b.i1) * size_t(cw) + size_t(a.i1))];
      for (int c = 0; c < 3; ++c) {
        const double top = double(p00[c]) + (double(p01[c]) - double(p00[c])) * a.f;
        const double bottom = double(p10[c]) + (double(p11[c]) - double(p10[c])) * a.f;
        const double d = double(full.rgba[4 * i + size_t(c)]) - (top + (bottom - top) * b.f);
        sum += d * d;
      }
      ++n;
    }
  }
  return n ? std::sqrt(sum / (3.0 * double(n))) / 255.0 : 0.0;
}

}  // namespace rs
