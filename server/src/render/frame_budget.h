// Frames under a time budget (issue 16): what a session renders while the camera moves.
//
// A frame's quality is one rung of a ladder, from full quality (rung 0) down: each rung
// renders at 1 / scale of the viewport per axis (kBudgetScales) and, from rung 1 on, exact
// MIP with 32 grey levels (thesis 3.17) and grids from the coarsest pyramid level whose
// cells are still smaller than the frame's pixels (volume modes step through that level's
// cells, so their step grows with it). Rung 1 keeps the full resolution: it differs from
// full quality only where the data holds more than the frame needs (cells smaller than
// half a pixel) or MIP is exact; elsewhere it is full quality and rendered as rung 0. The controller (FrameBudget) learns each rung's
// cost from the frames it rendered (ms per frame pixel, exponential moving average) and
// picks, per frame:
//   - with target_fps F: the best rung predicted to take at most 1000 / F ms;
//   - with max_error E: only rungs whose estimated error is at most E (with F too: the best
//     of those within the budget, else the cheapest of them; without F: the cheapest);
// and at rest refines: intermediate rungs that fit in the rest before full quality is due
// (refine_after_ms after the camera stopped), then full quality.
//
// Estimated error: the RMS over object pixels (hit in either frame) of the RGB difference
// between the frame, as the client shows it (colour upsampled bilinearly between texel
// centres, hit or miss by the nearest texel), and the full quality frame of the same
// camera, as a fraction of 255. Before a rung was measured, it is the bound-derived prior:
// sqrt(e_scale^2 + e_levels^2) with
//   e_scale  = g * sqrt((s^2 - 1) / 12)  (the error of keeping one sample per s x s pixels
//              of a surface of RMS slope g per viewport pixel, g measured on the frames:
//              exact for nearest reconstruction of a ramp, which bilinear reconstruction
//              reproduces exactly; silhouettes and texture make both larger), and
//   e_levels = 1 / (L * sqrt(3))         (MIP rounded down to one of L grey levels);
// once the session refined a camera from a budget frame to full quality, the measured error
// of that rung (moving average) replaces the prior. tests/bench/RESULTS.md compares the two.
//
// Thread contract: a FrameBudget belongs to one session's worker (no locking).
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <vector>

#include "render/frame.h"

namespace rs {

// Steps of about 1.2x in frame pixels per axis up to 4, so a frame can come close to its
// budget (each rung costs about 1.3-1.6x the next).
inline constexpr std::array<double, 13> kBudgetScales = {1.0, 1.0, 1.25, 1.5, 1.75, 2.0, 2.5,
                                                         3.0, 3.5, 4.0, 5.0, 6.0, 8.0};
inline constexpr int kBudgetRungs = int(kBudgetScales.size());
// MIP grey levels of budget frames for objects with exact MIP.
inline constexpr int kBudgetMipLevels = 32;

// What a frame was rendered with.
struct FrameQuality {
  int rung = 0;
  double scale = 1.0;     // the frame is ceil(viewport / scale) pixels per axis
  int mipLevels = 0;      // 0: each object's own; else exact-MIP grid objects use this
  int pyramidLevel = 0;   // grids: the pyramid level (0: the data itself)
  bool full() const { return rung == 0; }
  // Rendered exactly as full quality (rung 1 where neither grey levels nor levels apply).
  bool sameAsFull() const { return scale == 1.0 && mipLevels == 0 && pyramidLevel == 0; }
};

// The frame size for a viewport at a scale (at least 1 x 1).
inline int scaledSize(int viewport, double scale) {
  const double v = double(viewport) / scale;
  const int n = int(v);
  return std::max(1, double(n) < v ? n + 1 : n);
}

struct BudgetSettings {
  double targetFps = 0.0;  // 0: off
  double maxError = 0.0;   // 0: off
  bool active() const { return targetFps > 0.0 || maxError > 0.0; }
};

class FrameBudget {
 public:
  // What the scene offers: exact-MIP objects (grey levels help), and the pyramid level the
  // frame would need at each rung (computed by the caller from the camera and the grids).
  struct Scene {
    bool exactMip = false;
    std::array<int, kBudgetRungs> pyramidLevel{};  // per rung
  };

  FrameQuality rungQuality(int rung, const Scene& scene) const;

  // The rung for a new camera (settings active).
  int choose(const BudgetSettings& settings, int viewportW, int viewportH, const Scene& scene) const;
  // The next refinement rung after `rung` (> 0) of a resting camera: the best rung better
  // than `rung` predicted to finish within availableMs (what is left until full quality is
  // due), else 0: full quality, once the camera has rested refine_after_ms.
  int refineStep(int rung, int viewportW, int viewportH, double availableMs) const;

  // Predicted ms of a rung (render + encode), from the rung's measured cost per pixel or,
  // before that, from the nearest measured rung; a guess of 0.1 us per pixel before any.
  double predictMs(int rung, int viewportW, int viewportH) const;
  double estimatedError(int rung, const Scene& scene) const;
  double priorError(int rung, const Scene& scene) const;
  bool measured(int rung) const { return costPerPixelMs_[size_t(rung)] > 0.0; }
  bool calibrated(int rung) const { return calibratedError_[size_t(rung)] >= 0.0; }

  // After a frame: its colour slope (before its error is estimated), then its cost (render
  // + encode ms for its pixels).
  void observeFrame(const Frame& frame, double scale);
  void observeCost(int rung, int pixels, double ms);
  void observe(int rung, int pixels, double ms, const Frame& frame, double scale) {
    observeFrame(frame, scale);
    observeCost(rung, pixels, ms);
  }
  // A budget frame of a camera and the full frame of the same camera: the rung's error.
  void calibrate(int rung, double measuredError);

  double slope() const { return slope_; }

 private:
  std::array<double, kBudgetRungs> costPerPixelMs_{};  // 0: not measured
  std::array<double, kBudgetRungs> calibratedError_ = filled(-1.0);
  static std::array<double, kBudgetRungs> filled(double v) {
    std::array<double, kBudgetRungs> a;
    a.fill(v);
    return a;
  }
  double slope_ = -1.0;  // RMS colour slope per viewport pixel (fraction of 255); < 0: none yet
};

// RMS over neighbour pairs with a hit of the RGB step to the right and down (the background
// is colour 0, so silhouettes count), as a fraction of
// 255, divided by `scale` (per viewport pixel); over about 128 evenly spaced rows of large
// frames. 0 for frames without two adjacent hits.
double frameSlope(const Frame& frame, double scale);

// The estimated-error metric measured: `coarse` (rendered at viewport / scale, shown upsampled
// bilinearly between texel centres, as the web client's linear filter does) against `full`
// (viewport size). Returns the RMS as a fraction of 255 over pixels where either frame has
// a hit (the coarse frame's nearest texel); 0 when none does.
// kNearest: the nearest texel instead (the model of the prior's scale term).
enum class Upsampling { kBilinear, kNearest };
double upsampledError(const Frame& coarse, const Frame& full, Upsampling upsampling = Upsampling::kBilinear);

}  // namespace rs
