// The frame budget controller (render/frame_budget.h): rung choice against a budget and an
// error bound, refinement, and the error model against the error it predicts.
#include "render/frame_budget.h"

#include <gtest/gtest.h>

#include <cmath>

namespace rs {
namespace {

// A w x h frame whose red channel is a ramp of `slope` 8-bit units per pixel along x
// (sampled at pixel centres of a viewport `scale` times larger), all pixels hit.
Frame rampFrame(int w, int h, double slope, double scale) {
  Frame f;
  f.resize(w, h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      const size_t i = size_t(y) * size_t(w) + size_t(x);
      const double centre = (double(x) + 0.5) * scale - 0.5;  // viewport pixel units
      f.rgba[4 * i] = uint8_t(std::lround(std::clamp(10.0 + slope * centre, 0.0, 255.0)));
      f.rgba[4 * i + 3] = 255;
      f.depth[i] = 1.0f;
    }
  return f;
}

// The first rung (from 1) rendering at `scale`.
int rungOf(double scale) {
  return int(std::find(kBudgetScales.begin() + 1, kBudgetScales.end(), scale) - kBudgetScales.begin());
}

TEST(FrameBudget, ScaledSizesCoverTheViewport) {
  EXPECT_EQ(scaledSize(512, 1.0), 512);
  EXPECT_EQ(scaledSize(512, 1.5), 342);
  EXPECT_EQ(scaledSize(512, 3.0), 171);
  EXPECT_EQ(scaledSize(511, 2.0), 256);
  EXPECT_EQ(scaledSize(1, 8.0), 1);
}

TEST(FrameBudget, ChoosesTheBestRungWithinTheBudget) {
  FrameBudget b;
  FrameBudget::Scene scene;
  BudgetSettings s;
  s.targetFps = 25.0;  // 40 ms
  // Nothing measured: the guess (0.1 us per pixel) says full quality fits.
  EXPECT_EQ(b.choose(s, 512, 512, scene), 0);
  const Frame f = rampFrame(8, 8, 1.0, 1.0);
  b.observe(0, 512 * 512, 200.0, f, 1.0);  // full quality: 200 ms
  // Rungs not measured take the nearest measured cost per pixel: 200 / s^2 ms.
  EXPECT_NEAR(b.predictMs(rungOf(3.0), 512, 512), 200.0 * (171.0 * 171.0) / (512.0 * 512.0), 1e-9);
  EXPECT_EQ(b.choose(s, 512, 512, scene), rungOf(2.5));  // scale 2.5: 32 ms; scale 2: 50 ms
  b.observe(rungOf(2.5), 205 * 205, 60.0, f, 2.5);  // coarse frames cost more per pixel than guessed
  // Scale 3 takes scale 2.5's cost per pixel (42 ms), scale 3.5 too (31 ms).
  EXPECT_EQ(b.choose(s, 512, 512, scene), rungOf(3.5));
  // Rung 1 is full resolution with the cheap knobs: it fits where full quality does.
  b.observe(1, 512 * 512, 30.0, f, 1.0);
  EXPECT_EQ(b.choose(s, 512, 512, scene), 1);
  s.targetFps = 1.0;
  EXPECT_EQ(b.choose(s, 512, 512, scene), 0);
  s.targetFps = 1000.0;  // nothing fits: the cheapest rung
  EXPECT_EQ(b.choose(s, 512, 512, scene), kBudgetRungs - 1);
}

TEST(FrameBudget, MaxErrorBoundsTheChoiceAndAloneGivesTheFastestWithinIt) {
  FrameBudget b;
  FrameBudget::Scene scene;
  const Frame f = rampFrame(64, 64, 4.0, 1.0);  // slope 4 / 255 per pixel
  b.observe(0, 512 * 512, 200.0, f, 1.0);
  EXPECT_NEAR(b.slope(), 4.0 / 255.0 / std::sqrt(3.0), 0.2 / 255.0);  // red only: RMS over channels
  BudgetSettings s;
  s.maxError = b.priorError(3, scene) * 1.001;  // rungs 0..3 qualify
  EXPECT_EQ(b.choose(s, 512, 512, scene), 3);
  s.targetFps = 1000.0;  // over budget at every rung: the cheapest within the error
  EXPECT_EQ(b.choose(s, 512, 512, scene), 3);
  s.targetFps = 1.0;
  EXPECT_EQ(b.choose(s, 512, 512, scene), 0);
  // Measured errors replace the prior.
  b.calibrate(3, 1.0);
  EXPECT_TRUE(b.calibrated(3));
  EXPECT_EQ(b.estimatedError(3, scene), 1.0);
  s.targetFps = 0.0;
  EXPECT_EQ(b.choose(s, 512, 512, scene), 2);
  // Grey levels add their bound for exact MIP.
  scene.exactMip = true;
  EXPECT_NEAR(b.priorError(2, scene),
              std::hypot(b.priorError(2, FrameBudget::Scene{}), 1.0 / (kBudgetMipLevels * std::sqrt(3.0))), 1e-12);
  EXPECT_EQ(b.priorError(1, FrameBudget::Scene{}), 0.0);  // full resolution: no scale term
  EXPECT_EQ(b.rungQuality(1, scene).mipLevels, kBudgetMipLevels);
  EXPECT_EQ(b.rungQuality(0, scene).mipLevels, 0);
}

TEST(FrameBudget, RefinementStepsFitTheRestThenFullQuality) {
  FrameBudget b;
  const Frame f = rampFrame(8, 8, 1.0, 1.0);
  b.observe(0, 512 * 512, 400.0, f, 1.0);
  // From scale 4 with 140 ms left: scale 1.75 (131 ms) fits, scale 1.5 (178 ms) does not.
  EXPECT_EQ(b.refineStep(rungOf(4.0), 512, 512, 140.0), rungOf(1.75));
  EXPECT_EQ(b.refineStep(rungOf(2.0), 512, 512, 40.0), 0);
  EXPECT_EQ(b.refineStep(1, 512, 512, 1e9), 0);
}

// The prior's scale term is exact for a linear ramp reconstructed by nearest neighbour:
// rendering at scale s and upsampling gives RMS g sqrt((s^2 - 1) / 12); bilinear
// reconstruction does better on ramps.
TEST(FrameBudget, ScalePriorMatchesTheMeasuredUpsamplingErrorOfARamp) {
  // 8-bit units per viewport pixel: steep enough for rounding to matter little (2 %), no
  // clamping over 96 pixels.
  const double slope = 2.5;
  const Frame full = rampFrame(96, 24, slope, 1.0);
  for (double s : {2.0, 3.0, 4.0, 6.0}) {
    const Frame coarse = rampFrame(int(96 / s), int(24 / s), slope, s);
    FrameBudget b;
    b.observe(0, 96 * 24, 10.0, full, 1.0);
    const int rung = rungOf(s);
    const double prior = b.priorError(rung, FrameBudget::Scene{});
    const double measured = upsampledError(coarse, full, Upsampling::kNearest);
    // Both are RMS over the three channels; rounding to 8 bits moves the measured error
    // by up to one unit of the red channel.
    EXPECT_NEAR(measured, prior, 0.05 * prior + 1.0 / (255.0 * std::sqrt(3.0))) << "scale " << s;
    // Bilinear reconstruction (the client's) reproduces the ramp but for rounding and the
    // half texel at the borders, where it holds the edge texel.
    EXPECT_LT(upsampledError(coarse, full), 0.3 * prior + 1.0 / (255.0 * std::sqrt(3.0))) << "scale " << s;
    EXPECT_NEAR(frameSlope(coarse, s), frameSlope(full, 1.0), 0.05 * frameSlope(full, 1.0));
  }
  Frame empty;
  empty.resize(4, 4);
  EXPECT_EQ(upsampledError(empty, empty), 0.0);
  EXPECT_EQ(frameSlope(empty, 1.0), 0.0);
}

}  // namespace
}  // namespace rs
