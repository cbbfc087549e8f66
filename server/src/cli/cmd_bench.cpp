// raystream bench: the thesis' measurement protocol (3.15) on one data set and mode.
//
// 512 x 512, 45 degree vertical field of view, the data centred, the camera on +z one
// bounding-box diagonal away, 50 frames turning once about (1, 1, 0) (the camera orbits,
// which gives the views of the thesis' rotating scene). Times are medians after one
// warm-up frame; the tree build is timed separately.
#include <algorithm>
#include <cstdio>
#include <fstream>
#include <numeric>
#include <sstream>

#include <nlohmann/json.hpp>
#include <tbb/global_control.h>
#include <tbb/info.h>

#include "accel/accel_cache.h"
#include "cli/commands.h"
#include "data/resample.h"
#include "data/source.h"
#include "render/frame_renderer.h"
#include "render/kernels/grid_kernels.h"
#include "render/metrics.h"
#include "render/reference/reference_renderer.h"
#include "render/scene_builder.h"
#include "render/scene_json.h"
#include "util/args.h"
#include "util/error.h"
#include "util/format.h"

namespace rs {
namespace {

std::string cpuModel() {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("model name", 0) == 0) return line.substr(line.find(':') + 2);
  return "unknown";
}

double parseNumber(const ArgParser& args, const std::string& name) {
  const std::string v = args.get(name);
  size_t used = 0;
  double x = 0;
  try {
    x = std::stod(v, &used);
  } catch (...) {
    used = 0;
  }
  if (used != v.size() || !std::isfinite(x)) throw errorf("raystream bench: --", name, " '", v, "' is not a number");
  return x;
}

std::vector<int64_t> parseLabels(const std::string& text) {
  std::vector<int64_t> out;
  std::stringstream s(text);
  std::string item;
  while (std::getline(s, item, ',')) {
    size_t used = 0;
    long long v = 0;
    try {
      v = std::stoll(item, &used);
    } catch (...) {
      used = 0;
    }
    if (used != item.size() || item.empty()) throw errorf("raystream bench: --labels: '", item, "' is not an integer");
    out.push_back(v);
  }
  return out;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

}  // namespace

int runBench(int argc, char** argv) {
  ArgParser args("raystream bench",
                 "raystream bench --data FILE|gen:... --mode MODE [options]",
                 "Renders the thesis protocol (3.15): 512x512, 45 degrees, camera on +z one bounding-box\n"
                 "diagonal from the centre, 50 frames orbiting once about (1, 1, 0). Prints frame times\n"
                 "(medians after a warm-up frame), tree build time and memory, and with --reference the\n"
                 "error against the double-precision reference renderer (worst over the compared frames).\n"
                 "Error keys: hit_mismatch_frac, depth_err_p50/p999 (cell units); for iso/semi-iso rmse,\n"
                 "psnr_db, max_abs are of the 8-bit colour; for mip they are of the value, normalised by\n"
                 "the value range (psnr_db of the colour).");
  args.option("data", "FILE|gen:...", "data set (required)");
  args.option("field", "NAME", "field (default: the first)");
  args.option("time", "T", "time step (default 0)");
  args.option("mode", "MODE", "iso | semi-iso-above | semi-iso-below | mip (required)");
  args.option("iso", "V", "iso value (default: the middle of the value range)");
  args.option("mip-levels", "N", "MIP grey levels (0 = exact, default)");
  args.option("mip-threshold", "V", "MIP background-noise threshold (values at or below are not shown)");
  args.option("labels", "L,L,...", "label values to show (label fields, bitmask tree)");
  args.option("accel", "KIND", std::string("acceleration: ") + kAccelNames + " (default auto)");
  args.option("size", "WxH", "viewport (default 512x512)");
  args.option("frames", "N", "frames of the orbit (default 50)");
  args.option("threads", "N", "render and build threads (default: all cores)");
  args.option("packet", "N", "rays per packet: 1 (single), 4 (2x2), 8 (4x2; default)");
  args.flag("shadows", "hard shadows from a directional light by shadow rays");
  args.option("upsample", "K", "upsample the field K times per axis first (trilinear)");
  args.flag("reference", "also compute the error against the reference renderer");
  args.option("reference-frames", "N", "frames compared with --reference, evenly spread (default 5)");
  args.flag("json", "print one JSON object");
  if (!args.parse(argc, argv)) return 0;
  if (!args.has("data")) throw Error("raystream bench: --data is required");
  if (!args.has("mode")) throw Error("raystream bench: --mode is required");

  const int threads = args.getInt("threads", 0, 1, 1024);
  std::unique_ptr<tbb::global_control> limit;
  if (threads > 0)
    limit = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, size_t(threads));
  const int usedThreads = threads > 0 ? threads : tbb::info::default_concurrency();

  ObjectDesc object;
  object.data = args.get("data");
  object.field = args.get("field");
  object.timeStep = args.getInt("time", 0, 0, 1000000);
  const auto mode = parseRenderMode(args.get("mode"));
  if (!mode || *mode == RenderMode::kOpaque)
    throw errorf("raystream bench: --mode '", args.get("mode"), "' is not one of iso, semi-iso-above, semi-iso-below, mip");
  object.mode = *mode;
  const auto accel = parseAccel(args.get("accel", "auto"));
  if (!accel) throw errorf("raystream bench: --accel '", args.get("accel"), "' is not one of ", kAccelNames);
  object.accel = *accel;
  object.packet = args.getInt("packet", 8, 1, 8);
  object.shadows = args.has("shadows");
  object.mipLevels = args.getInt("mip-levels", 0, 0, 65536);
  if (args.has("mip-threshold")) object.mipThreshold = parseNumber(args, "mip-threshold");
  if (args.has("labels")) object.labels = parseLabels(args.get("labels"));
  int width = 512, height = 512;
  args.getSize("size", width, height);
  const int frames = args.getInt("frames", 50, 1, 100000);
  const int upsampleFactor = args.getInt("upsample", 1, 1, 16);

  // Data (optionally upsampled; the upsampled volume replaces the source).
  DataSet data = openData(object.data);
  if (!data.volume) throw Error("raystream bench measures grids; tetrahedral meshes arrive with the tet issue");
  std::shared_ptr<const Volume> volume = data.volume;
  if (upsampleFactor > 1) {
    volume = upsample(*volume, object.field, object.timeStep, upsampleFactor, LoadOptions{}.budget());
    object.timeStep = 0;
  }
  const FieldData& field = volume->fieldStep(object.field, object.timeStep);
  const ValueRange& range = field.range();
  object.iso = args.has("iso") ? parseNumber(args, "iso") : 0.5 * (range.min + range.max);

  SceneDesc scene;
  scene.objects = {object};
  scene.lights = {Light{}};
  if (object.shadows) {
    Light sun;
    sun.type = Light::Type::kDirectional;
    sun.direction = Vec3d(-0.4, -0.7, -0.6);
    sun.intensity = 0.6;
    scene.lights[0].intensity = 0.5;
    scene.lights.push_back(sun);
  }
  AccelCache cache;
  const auto buildStart = std::chrono::steady_clock::now();
  std::unique_ptr<ObjectRenderer> renderer = makeGridRenderer(volume, object, scene.lights, cache);
  const double buildS = std::chrono::duration<double>(std::chrono::steady_clock::now() - buildStart).count();
  const std::vector<const ObjectRenderer*> objects{renderer.get()};

  // The protocol's cameras.
  CameraDesc base;
  base.viewDirection = Vec3d(0, 0, 1);
  base.up = Vec3d(0, 1, 0);
  base.fovYDeg = 45.0;
  const std::vector<CameraDesc> cameras = orbitCameras(base, Vec3d(1, 1, 0), frames);
  const Box3d bounds = renderer->worldBounds();

  renderFrame(objects, resolveCamera(cameras[0], bounds, width, height));  // warm-up
  std::vector<double> ms;
  uint64_t rays = 0;
  double totalMs = 0.0;
  std::vector<Frame> kept(static_cast<size_t>(frames));
  const int refFrames = args.has("reference") ? std::min(frames, args.getInt("reference-frames", 5, 1, 100000)) : 0;
  std::vector<int> compare;
  for (int i = 0; i < refFrames; ++i) compare.push_back(int(int64_t(i) * frames / refFrames));
  for (int f = 0; f < frames; ++f) {
    const Camera cam = resolveCamera(cameras[size_t(f)], bounds, width, height);
    Frame frame = renderFrame(objects, cam);
    ms.push_back(frame.stats.ms);
    totalMs += frame.stats.ms;
    rays += frame.stats.rays;
    if (std::find(compare.begin(), compare.end(), f) != compare.end()) kept[size_t(f)] = std::move(frame);
  }
  const double medianMs = median(ms);


  nlohmann::json out;
  out["data"] = volume->source;
  out["dims"] = {volume->dims[0], volume->dims[1], volume->dims[2]};
  out["type"] = scalarName(field.type());
  out["mode"] = renderModeName(object.mode);
  out["accel"] = accelName(resolveGridAccel(object));
  out["renderer"] = renderer->describe();
  out["iso"] = object.iso;
  out["mip_levels"] = object.mipLevels;
  out["packet"] = object.packet;
  out["shadows"] = object.shadows;
  out["width"] = width;
  out["height"] = height;
  out["frames"] = frames;
  out["threads"] = usedThreads;
  out["fps"] = totalMs > 0.0 ? 1000.0 * frames / totalMs : 0.0;
  out["ms_per_frame_median"] = medianMs;
  out["ms_per_frame_min"] = *std::min_element(ms.begin(), ms.end());
  out["ms_per_frame_max"] = *std::max_element(ms.begin(), ms.end());
  out["mrays_per_s"] = totalMs > 0.0 ? double(rays) / (totalMs * 1e3) : 0.0;
  out["build_s"] = buildS;
  out["data_bytes"] = field.bytes();
  out["accel_bytes"] = cache.bytes();
  out["accel_to_data"] = field.bytes() ? double(cache.bytes()) / double(field.bytes()) : 0.0;
  out["cpu"] = cpuModel();

  if (refFrames > 0) {
    auto ref = makeReferenceObject(DataSet{volume, nullptr}, object, scene.lights);
    const double valueRange = std::max(1e-30, range.max - range.min);
    nlohmann::json worst = {{"hit_mismatch_frac", 0.0}, {"depth_err_p50", 0.0}, {"depth_err_p999", 0.0},
                            {"rmse", 0.0},           {"psnr_db", 99.0},      {"max_abs", 0.0},
                            {"value_mean_abs", 0.0}};
    for (int f : compare) {
      const Camera cam = resolveCamera(cameras[size_t(f)], bounds, width, height);
      const Frame r = renderReference({ref.get()}, cam);
      const FrameError e = compareFrames(kept[size_t(f)], r, cam, volume->minCellSize(), valueRange);
      const bool mip = object.mode == RenderMode::kMip;
      worst["hit_mismatch_frac"] = std::max(worst["hit_mismatch_frac"].get<double>(), e.hitMismatchFrac);
      worst["depth_err_p50"] = std::max(worst["depth_err_p50"].get<double>(), e.depthErrP50);
      worst["depth_err_p999"] = std::max(worst["depth_err_p999"].get<double>(), e.depthErrP999);
      worst["rmse"] = std::max(worst["rmse"].get<double>(), mip ? e.valueRmse : e.rmse);
      worst["max_abs"] = std::max(worst["max_abs"].get<double>(), mip ? e.valueMaxAbs : e.maxAbs);
      worst["psnr_db"] = std::min(worst["psnr_db"].get<double>(), e.psnrDb);
      worst["value_mean_abs"] = std::max(worst["value_mean_abs"].get<double>(), e.valueMeanAbs);
    }
    worst["frames_compared"] = compare;
    out["error"] = worst;
  }

  if (args.has("json")) {
    std::printf("%s\n", out.dump().c_str());
  } else {
    std::printf("%s  %s  %lld x %lld x %lld %s\n", out["renderer"].get<std::string>().c_str(),
                volume->source.c_str(), (long long)volume->dims[0], (long long)volume->dims[1],
                (long long)volume->dims[2], scalarName(field.type()));
    std::printf("%d frames %dx%d, %d threads: %.2f fps, median %.2f ms/frame (min %.2f, max %.2f), %.2f Mrays/s\n",
                frames, width, height, usedThreads, out["fps"].get<double>(), medianMs,
                out["ms_per_frame_min"].get<double>(), out["ms_per_frame_max"].get<double>(),
                out["mrays_per_s"].get<double>());
    std::printf("build %.3f s; data %s, accel %s (%.2fx)\n", buildS, formatBytes(field.bytes()).c_str(),
                formatBytes(cache.bytes()).c_str(), out["accel_to_data"].get<double>());
    if (out.contains("error")) std::printf("error: %s\n", out["error"].dump().c_str());
    std::printf("cpu: %s\n", out["cpu"].get<std::string>().c_str());
  }
  return 0;
}

}  // namespace rs
