// Direct volume rendering and x-ray of grids against the double-precision reference at an
// 8x finer step (render/reference/reference_renderer.cpp, RefGrid::integrate).
//
// Stated tolerances (colour of the 8-bit frame): volume and x-ray PSNR >= 40 dB at the
// default step (half a cell), hit mismatch (alpha > 0 in one frame only) <= 5 % of the
// pixels (faint rims: a sample of the fine reference sees a value the coarse one steps
// over); skipping by the max tree changes nothing beyond float rounding (PSNR >= 55 dB
// against the same sampler visiting every cell); a transfer-function change needs no
// rebuild (the tree cache holds one tree). Label volumes (label colours, coverage-weighted
// label_opacity or intensity opacity) meet the same PSNR; bitmask skipping is exact
// against entering every node; toggling labels builds nothing.
#include <gtest/gtest.h>

#include "data/source.h"
#include "render/kernels/grid/grid_factory.h"
#include "render/kernels/grid/grid_volume_simd.h"
#include "render/render_test_util.h"
#include "test_util.h"

namespace rs {
namespace {

Camera orbit(double azimuth, double elevation, double distance, int size = 96) {
  const Vec3d eye = distance * Vec3d(std::cos(elevation) * std::cos(azimuth), std::cos(elevation) * std::sin(azimuth),
                                     std::sin(elevation));
  return Camera::lookAt(eye, Vec3d(0.0), Vec3d(0, 0, 1), 40.0, 0.05 * distance, 3.0 * distance, size, size);
}

ObjectDesc volumeObject(const std::string& data, RenderMode mode, AccelKind accel = AccelKind::kAuto) {
  ObjectDesc o = test::object(data, mode);
  o.accel = accel;
  return o;
}

TransferFunction mostlyTransparent() {
  TransferFunction tf;
  tf.points = {{0.0, Vec3d(0.0), 0.0}, {0.5, Vec3d(0.9, 0.5, 0.2), 0.0}, {0.8, Vec3d(1.0, 0.9, 0.6), 0.6},
               {1.0, Vec3d(1.0), 0.9}};
  return tf;
}

void expectClose(const test::Rendered& r, const std::string& what, double psnr = 40.0) {
  EXPECT_GE(r.error.psnrDb, psnr) << what << " " << r.error.toJson();
  EXPECT_LE(r.error.hitMismatchFrac, 0.05) << what << " " << r.error.toJson();
  size_t hits = 0;
  for (size_t i = 0; i < r.reference.pixelCount(); ++i) hits += r.reference.rgba[i * 4 + 3] > 8;
  EXPECT_GT(hits, r.reference.pixelCount() / 20) << what << ": nothing in view";
}

TEST(GridVolume, MatchesTheReference) {
  for (RenderMode mode : {RenderMode::kVolume, RenderMode::kXray, RenderMode::kAverage}) {
    ObjectDesc o = volumeObject("gen:marschner-lobb:41", mode);
    expectClose(test::renderBoth(o, orbit(0.4, 0.5, 3.5)), std::string(renderModeName(mode)) + " default tf");
    o.volume.transferFunction = mostlyTransparent();
    expectClose(test::renderBoth(o, orbit(2.1, -0.3, 3.5)), std::string(renderModeName(mode)) + " transparent tf");
  }
  // Integer data, a non-uniform grid, a clip box, no early termination.
  ObjectDesc u8 = volumeObject("gen:marschner-lobb:33:type=uint8", RenderMode::kVolume);
  u8.volume.transferFunction = mostlyTransparent();
  expectClose(test::renderBoth(u8, orbit(0.9, 0.2, 3.5)), "uint8");
  for (const char* type : {"uint16", "int16"}) {  // the SIMD gathers of 16-bit types
    ObjectDesc o = volumeObject(std::string("gen:marschner-lobb:29:type=") + type, RenderMode::kVolume);
    o.volume.transferFunction = mostlyTransparent();
    expectClose(test::renderBoth(o, orbit(2.5, 0.5, 3.5)), type);
  }
  ObjectDesc nu = volumeObject("gen:marschner-lobb:30:grid=nonuniform", RenderMode::kVolume);
  nu.clipBox = Box3d{Vec3d(-0.8, -1, -1), Vec3d(0.6, 0.5, 1)};
  nu.volume.earlyTermination = false;
  expectClose(test::renderBoth(nu, orbit(0.7, 0.4, 3.2)), "nonuniform clipped");
}

// The eight-lane pair gathers read each type exactly, at the first and last elements too
// (narrow types read the 32-bit word ending at the second element, or starting at element 0,
// so the last pair of a storage exactly 4 bytes long stays inside it).
template <typename T>
void checkGather() {
  for (size_t n : {size_t(37), 4 / sizeof(T) < 2 ? size_t(2) : 4 / sizeof(T)}) {
    std::vector<T> v(n);
    for (size_t i = 0; i < v.size(); ++i)
      v[i] = T(std::is_signed_v<T> ? int(i * 977) % 2000 - 1000 : int(i * 131) % 251 + 1);
    for (int start : {0, 1, 2, 29}) {
      alignas(32) int32_t idx[8];
      for (int k = 0; k < 8; ++k) idx[k] = std::min(start + k, int(v.size()) - 2);
      alignas(32) float got[8], next[8];
      __m256 a, b;
      volume_simd::gatherPair(v.data(), _mm256_load_si256(reinterpret_cast<const __m256i*>(idx)), a, b);
      _mm256_store_ps(got, a);
      _mm256_store_ps(next, b);
      for (int k = 0; k < 8; ++k) {
        EXPECT_EQ(got[k], float(v[size_t(idx[k])])) << typeid(T).name() << " at " << idx[k] << " of " << n;
        EXPECT_EQ(next[k], float(v[size_t(idx[k]) + 1])) << typeid(T).name() << " after " << idx[k] << " of " << n;
      }
    }
  }
}

TEST(GridVolume, SimdGathersAndExp) {
  checkGather<uint8_t>();
  checkGather<uint16_t>();
  checkGather<int16_t>();
  checkGather<float>();
  // slabOpacity8 against the scalar slabOpacity (both sides of its 0.125 switch).
  alignas(32) float x[8] = {0.0f, 1e-6f, 0.05f, 0.1249f, 0.125f, 0.7f, 5.0f, 90.0f}, y[8];
  _mm256_store_ps(y, volume_simd::slabOpacity8(_mm256_load_ps(x)));
  for (int k = 0; k < 8; ++k) EXPECT_NEAR(y[k], slabOpacity(x[k]), 1e-6f * std::max(1.0f, slabOpacity(x[k]))) << x[k];
}

// A narrow opacity peak: thinner than a cell in value, where the sampled midpoint rule
// misses what lies between samples and pre-integration does not.
TransferFunction sharpPeak() {
  TransferFunction tf;
  tf.points = {{0.0, Vec3d(0.0), 0.0}, {0.60, Vec3d(1.0, 0.8, 0.5), 0.0}, {0.62, Vec3d(1.0, 0.9, 0.7), 0.9},
               {0.64, Vec3d(1.0, 0.8, 0.5), 0.0}, {1.0, Vec3d(0.0), 0.0}};
  return tf;
}

TEST(GridVolume, PreintegrationPaysOnSharpTransferFunctions) {
  // Uniform float and uint8 (SIMD path) and a non-uniform grid (scalar path), one cell step.
  // Distance fields (smooth along rays): the peak is a thin shell that one-cell samples
  // step over.
  for (const char* data : {"gen:sphere:41", "gen:sphere:41:type=uint16", "gen:sphere:33:grid=nonuniform"}) {
    ObjectDesc o = volumeObject(data, RenderMode::kVolume);
    o.volume.transferFunction = sharpPeak();
    if (std::string(data).find("uint16") == std::string::npos) o.windowLo = 0.0, o.windowHi = 1.0;  // shell r = 0.62
    o.volume.sampleStep = 1.0;
    const Camera cam = orbit(0.6, 0.4, 3.5);
    const auto sampled = test::renderBoth(o, cam);
    o.volume.preintegrated = true;
    const auto pre = test::renderBoth(o, cam);
    expectClose(pre, std::string(data) + " preintegrated", 40.0);
    EXPECT_GE(pre.error.psnrDb, sampled.error.psnrDb + 3.0)
        << data << ": sampled " << sampled.error.toJson() << " preintegrated " << pre.error.toJson();
  }
  // A smooth transfer function: pre-integration keeps the accuracy.
  ObjectDesc o = volumeObject("gen:marschner-lobb:41", RenderMode::kVolume);
  o.volume.transferFunction = mostlyTransparent();
  o.volume.preintegrated = true;
  expectClose(test::renderBoth(o, orbit(2.1, -0.3, 3.5)), "preintegrated, smooth tf");
}

TEST(GridVolume, SkippingChangesNothing) {
  for (RenderMode mode : {RenderMode::kVolume, RenderMode::kXray, RenderMode::kAverage}) {
    ObjectDesc skip = volumeObject("gen:marschner-lobb:41:type=uint8", mode);
    skip.volume.transferFunction = mostlyTransparent();
    skip.windowLo = 100.0;  // x-ray: values at or below 100 add nothing
    ObjectDesc every = skip;
    every.accel = AccelKind::kNone;
    const Camera cam = orbit(1.3, 0.6, 3.5);
    for (AccelKind accel : {AccelKind::kMaxOpt, AccelKind::kMinMaxOpt, AccelKind::kMinMax}) {
      skip.accel = accel;
      const auto a = test::renderBoth(skip, cam), b = test::renderBoth(every, cam);
      const FrameError e = compareFrames(a.fast, b.fast, cam, 1.0);
      EXPECT_GE(e.psnrDb, 55.0) << renderModeName(mode) << " " << accelName(accel) << " " << e.toJson();
      EXPECT_NE(a.fast.stats.rays, 0u);
    }
  }
}

TEST(GridVolume, TransferFunctionChangeNeedsNoRebuild) {
  DataCache data;
  AccelCache accel;
  SceneDesc desc;
  desc.objects = {volumeObject("gen:sphere:24", RenderMode::kVolume)};
  BuiltScene scene = loadScene(desc, data);
  makeRenderers(scene, accel);
  const size_t trees = accel.entries().size();
  for (int k = 0; k < 3; ++k) {
    scene.desc.objects[0].volume.transferFunction = mostlyTransparent();
    scene.desc.objects[0].volume.transferFunction.points[2].opacity = 0.2 * k;
    makeRenderers(scene, accel);
  }
  EXPECT_EQ(accel.entries().size(), trees);
}

TEST(GridVolume, DefaultTransferFunctionFromTheHistogram) {
  // Half the values 0, half 200: Otsu's threshold lies between; opacity 0 below it.
  Volume v = *openData("gen:sphere:16:type=uint8").volume;
  const FieldData& f = v.fieldStep("", 0);
  const double t = otsuThreshold(f, f.range().min, f.range().max);
  EXPECT_GT(t, f.range().min);
  EXPECT_LT(t, f.range().max);
  ObjectDesc o = volumeObject("x", RenderMode::kVolume);
  const TransferFunction tf = defaultGridTransferFunction(f, o);
  ASSERT_GE(tf.points.size(), 3u);
  EXPECT_EQ(tf.points.front().opacity, 0.0);
  EXPECT_NEAR(tf.points.back().opacity, 0.5, 1e-12);
}

TEST(GridVolume, BadOptionsAreClearErrors) {
  AccelCache cache;
  auto vol = openData("gen:sphere:8").volume;
  ObjectDesc o = volumeObject("x", RenderMode::kVolume, AccelKind::kBit);
  EXPECT_NE(test::errorOf([&] { makeGridRenderer(vol, o, {}, cache); }).find("does not serve"), std::string::npos);
  o = volumeObject("x", RenderMode::kXray);
  o.labels = {1};
  EXPECT_NE(test::errorOf([&] { makeGridRenderer(vol, o, {}, cache); }).find("labels"), std::string::npos);
}

ObjectDesc labelVolume(const std::string& labels, std::vector<int64_t> shown, const std::string& intensity = "") {
  ObjectDesc o = volumeObject(intensity.empty() ? labels : intensity, RenderMode::kVolume);
  o.labels = std::move(shown);
  if (!intensity.empty()) o.labelData = labels;
  return o;
}

TEST(GridVolume, LabelVolumesMatchTheReference) {
  // Labels alone: shells of gen:labels, three of eight shown.
  ObjectDesc lab = labelVolume("gen:labels:40", {2, 3, 5});
  lab.volume.labelOpacity = 0.3;
  expectClose(test::renderBoth(lab, orbit(0.4, 0.5, 3.5)), "labels");
  lab.volume.earlyTermination = false;
  expectClose(test::renderBoth(lab, orbit(2.0, -0.6, 3.0)), "labels, no early termination");
  // Label + intensity: opacity by Marschner-Lobb through the default and a sparse TF.
  ObjectDesc li = labelVolume("gen:labels:40", {1, 2, 4, 7}, "gen:marschner-lobb:40");
  expectClose(test::renderBoth(li, orbit(0.9, 0.3, 3.5)), "labels + intensity, default tf");
  li.volume.transferFunction = mostlyTransparent();
  expectClose(test::renderBoth(li, orbit(-1.2, 0.7, 3.5)), "labels + intensity, transparent tf");
  // uint8 intensity on a uint16 label field, clipped.
  ObjectDesc u = labelVolume("gen:labels:33:type=uint16", {3, 4, 5, 6}, "gen:marschner-lobb:33:type=uint8");
  u.clipBox = Box3d{Vec3d(-1, -0.7, -1), Vec3d(0.5, 1, 1)};
  expectClose(test::renderBoth(u, orbit(0.3, 0.2, 3.5)), "uint16 labels, uint8 intensity, clipped");
}

TEST(GridVolume, LabelSkippingIsExactAndTogglingBuildsNothing) {
  const Camera cam = orbit(1.1, 0.4, 3.5);
  for (const std::string intensity : {"", "gen:marschner-lobb:36"}) {
    ObjectDesc skip = labelVolume("gen:labels:36", {4, 6}, intensity);
    ObjectDesc every = skip;
    every.accel = AccelKind::kNone;
    const auto a = test::renderBoth(skip, cam), b = test::renderBoth(every, cam);
    for (size_t i = 0; i < a.fast.pixelCount() * 4; ++i)
      ASSERT_EQ(a.fast.rgba[i], b.fast.rgba[i]) << "pixel " << i / 4 << " '" << intensity << "'";
  }
  DataCache data;
  AccelCache accel;
  SceneDesc desc;
  desc.objects = {labelVolume("gen:labels:32", {1}, "gen:sphere:32")};
  desc.objects[0].volume.transferFunction.points = {{0.0, Vec3d(1.0), 0.4}, {1.0, Vec3d(1.0), 0.4}};
  BuiltScene scene = loadScene(desc, data);
  makeRenderers(scene, accel);
  const size_t trees = accel.entries().size();
  std::vector<size_t> hits;
  for (const std::vector<int64_t>& shown : {std::vector<int64_t>{1}, {1, 2, 3}, {8}}) {
    scene.desc.objects[0].labels = shown;
    makeRenderers(scene, accel);
    const Frame f = renderFrame(scene.objects(), cam, {});
    size_t n = 0;
    for (size_t i = 0; i < f.pixelCount(); ++i) n += f.rgba[i * 4 + 3] > 0.01f;
    hits.push_back(n);
  }
  EXPECT_EQ(accel.entries().size(), trees);
  EXPECT_LT(hits[0], hits[1]);  // more shells shown cover more pixels
  EXPECT_GT(hits[2], 0u);
}

TEST(GridVolume, LabelDataErrors) {
  AccelCache cache;
  DataCache data;
  SceneDesc desc;
  desc.objects = {labelVolume("gen:labels:20", {1}, "gen:sphere:24")};
  EXPECT_NE(test::errorOf([&] { loadScene(desc, data); }).find("same grid"), std::string::npos);
  desc.objects = {labelVolume("gen:sphere:24", {1}, "gen:sphere:24")};
  EXPECT_NE(test::errorOf([&] { loadScene(desc, data); }).find("integer"), std::string::npos);
  desc.objects = {labelVolume("gen:labels:24", {1}, "gen:sphere:24")};
  desc.objects[0].mode = RenderMode::kIso;
  BuiltScene scene = loadScene(desc, data);
  EXPECT_NE(test::errorOf([&] { makeRenderers(scene, cache); }).find("mode volume"), std::string::npos);
  scene.desc.objects[0].mode = RenderMode::kVolume;
  scene.desc.objects[0].labels.clear();
  EXPECT_NE(test::errorOf([&] { makeRenderers(scene, cache); }).find("needs 'labels'"), std::string::npos);
  scene.desc.objects[0].labels = {1};
  scene.desc.objects[0].accel = AccelKind::kMaxOpt;
  EXPECT_NE(test::errorOf([&] { makeRenderers(scene, cache); }).find("bitmask"), std::string::npos);
  // Labels on a float field in volume mode without label_data.
  auto vol = openData("gen:sphere:8").volume;
  ObjectDesc f = labelVolume("gen:sphere:8", {1});
  EXPECT_NE(test::errorOf([&] { makeGridRenderer(vol, f, {}, cache); }).find("integer"), std::string::npos);
}

}  // namespace
}  // namespace rs
