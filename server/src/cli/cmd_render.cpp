// raystream render: a scene (and optionally a camera path) to image files.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <optional>

#include <tbb/global_control.h>

#include <nlohmann/json.hpp>

#include "cli/commands.h"
#include "encode/image_io.h"
#include "render/bricked_renderer.h"
#include "render/frame_renderer.h"
#include "render/metrics.h"
#include "render/reference/reference_renderer.h"
#include "render/scene_builder.h"
#include "render/scene_json.h"
#include "render/shading/colormap.h"
#include "util/args.h"
#include "util/error.h"
#include "util/format.h"

namespace rs {
namespace {

// "x.png" + frame 3 -> "x_0003.png"; a printf pattern ("f%03d.png") is used as given.
std::string numberedPath(const std::string& pattern, int frame, bool numbered) {
  if (!numbered) return pattern;
  char buf[4096];
  if (const size_t at = pattern.find('%'); at != std::string::npos) {
    // One %d or %0Nd, nothing else: the pattern goes to snprintf.
    size_t end = at + 1;
    while (end < pattern.size() && std::isdigit(static_cast<unsigned char>(pattern[end]))) ++end;
    if (end >= pattern.size() || pattern[end] != 'd' || end - at > 4 || pattern.find('%', end) != std::string::npos)
      throw errorf("'", pattern, "': a numbered output takes one %d or %0Nd (N < 100)");
    std::snprintf(buf, sizeof buf, pattern.c_str(), frame);
    return buf;
  }
  const std::filesystem::path p(pattern);
  std::snprintf(buf, sizeof buf, "_%04d", frame);
  return (p.parent_path() / (p.stem().string() + buf + p.extension().string())).string();
}

// The cell size that depth errors are measured in, and the value range for value errors.
void errorUnits(const BuiltScene& scene, double& cellSize, double& valueRange) {
  cellSize = scene.depthUnit();
  valueRange = 1.0;
  if (scene.data.empty()) return;
  const DataSet& d = scene.data[0];
  const ObjectDesc& o = scene.desc.objects[0];
  ValueRange r{0.0, 1.0};
  if (d.volume) r = d.volume->fieldStep(o.field, o.timeStep).range();
  else if (d.mesh) r = d.mesh->field(o.field).range();
  else if (!d.surface->fields.empty()) r = d.surface->field(o.field).range();
  valueRange = std::max(1e-30, o.windowHi.value_or(r.max) - o.windowLo.value_or(r.min));
}

}  // namespace

int runRender(int argc, char** argv) {
  ArgParser args(
      "raystream render",
      "raystream render --scene S.json [--camera-path P.json] [--size WxH] --out PATH [options]",
      "Renders a scene file (schema: proto/scene.schema.json) to an image, or every camera of\n"
      "a camera path (proto/camera_path.schema.json) to numbered images: x.png becomes\n"
      "x_0000.png, x_0001.png, ... (or give a printf pattern such as frames/f%04d.png).");
  args.option("scene", "S.json", "scene file (required)");
  args.option("camera-path", "P.json", "render every camera of this path instead of the scene's camera");
  args.option("size", "WxH", "image size (default: the scene's size, else 512x512)");
  args.option("out", "PATH", "colour image (PNG, JPEG, TIFF, EXR by extension; required)");
  args.option("depth-out", "PATH", "also write linear depth as a float image (EXR, channel Z)");
  args.flag("transparent", "keep alpha in the colour image instead of compositing over the background");
  args.flag("reference", "render with the double-precision reference renderer (slow)");
  args.flag("compare-reference", "also render the reference and print the error against it");
  args.option("threads", "N", "render threads (default: all cores)");
  args.option("brick-cache-mb", "N", "out-of-core (bricked) volumes: bricks kept resident (default: half the memory budget)");
  args.option("tile", "N", "tile size in pixels (default 32)");
  args.option("repeat", "N", "render each frame N times and report the median time (default 1)");
  args.option("screen-interpolation", "T", "thresholded screen interpolation at T (8-bit colour units, 0 = off; "
                                          "default: the scene's \"screen_interpolation\")");
  args.flag("stats", "print one JSON line of statistics per frame");
  args.option("pick", "X,Y", "also print what lies at pixel (X, Y) from the top left (pixel centres at +0.5), by "
                             "the reference renderer: one JSON line per frame");
  args.option("colormaps-dir", "DIR", "register the .lut colour tables of DIR as colour maps (as serve's "
                                      "colormaps_dir)");
  args.flag("play", "time series: frame f shows time step (time + f) mod steps of every object with time steps "
                    "(one frame per step, or per camera of --camera-path); one tree per step");
  if (!args.parse(argc, argv)) return 0;
  if (!args.has("scene")) throw Error("raystream render: --scene is required");
  if (!args.has("out")) throw Error("raystream render: --out is required");

  const int threads = args.getInt("threads", 0, 1, 1024);
  std::unique_ptr<tbb::global_control> limit;
  if (threads > 0)
    limit = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, size_t(threads));
  RenderOptions options;
  options.tileSize = args.getInt("tile", 32, 4, 1024);
  const int repeat = args.getInt("repeat", 1, 1, 1000);

  if (args.has("colormaps-dir") && registerColorTables(args.get("colormaps-dir")).empty())
    throw errorf("raystream render: --colormaps-dir '", args.get("colormaps-dir"), "' holds no .lut colour tables");
  std::optional<std::pair<double, double>> pickAt;
  if (args.has("pick")) {
    const std::string p = args.get("pick");
    double x = 0.0, y = 0.0;
    char comma = 0, rest = 0;
    if (std::sscanf(p.c_str(), "%lf%c%lf%c", &x, &comma, &y, &rest) != 3 || comma != ',' || !(x >= 0.0) || !(y >= 0.0))
      throw errorf("raystream render: --pick '", p, "' is not X,Y (pixel coordinates >= 0)");
    pickAt = std::make_pair(x, y);
  }
  SceneDesc desc = loadSceneFile(args.get("scene"));
  args.getSize("size", desc.width, desc.height);
  options.screenInterpolation = args.getInt("screen-interpolation", desc.screenInterpolation.value_or(0), 0, 255);
  std::vector<CameraDesc> cameras{desc.camera};
  const bool path = args.has("camera-path");
  if (path) cameras = loadCameraPathFile(args.get("camera-path")).cameras;

  LoadOptions loadOptions;
  if (args.has("brick-cache-mb")) loadOptions.brickCacheBytes = uint64_t(args.getInt("brick-cache-mb", 0, 1, 1 << 30)) << 20;
  DataCache cache(loadOptions);
  BuiltScene scene = loadScene(desc, cache);
  const bool play = args.has("play");
  std::vector<int> firstStep(scene.data.size(), 0), stepCount(scene.data.size(), 1);
  if (play) {
    int most = 1;
    for (size_t i = 0; i < scene.data.size(); ++i)
      if (scene.data[i].volume) {
        firstStep[i] = scene.desc.objects[i].timeStep;
        stepCount[i] = scene.data[i].volume->timeSteps();
        most = std::max(most, stepCount[i]);
      }
    if (most < 2) throw Error("raystream render: --play needs an object with time steps");
    if (!path) cameras.assign(size_t(most), desc.camera);
  }
  const bool numbered = path || play;
  const bool useReference = args.has("reference");
  const bool compare = args.has("compare-reference");
  AccelCache accel;
  if (!useReference) makeRenderers(scene, accel);
  std::vector<std::unique_ptr<ReferenceObject>> refObjects;
  std::vector<const ReferenceObject*> refs;
  if (useReference || compare || pickAt) {
    refObjects = makeReferenceObjects(scene);
    for (const auto& r : refObjects) refs.push_back(r.get());
  }
  double cellSize = 1.0, valueRange = 1.0;
  errorUnits(scene, cellSize, valueRange);

  for (size_t f = 0; f < cameras.size(); ++f) {
    if (play && f > 0) {  // the next step of each time series; trees stay cached per step
      for (size_t i = 0; i < scene.data.size(); ++i)
        scene.desc.objects[i].timeStep = (firstStep[i] + int(f)) % stepCount[i];
      if (!useReference) makeRenderers(scene, accel);
      if (useReference || compare || pickAt) {
        refObjects = makeReferenceObjects(scene);
        refs.clear();
        for (const auto& r : refObjects) refs.push_back(r.get());
      }
    }
    const Camera camera = resolveCamera(cameras[f], scene.bounds, desc.width, desc.height);
    Frame frame;
    std::vector<double> times;
    for (int r = 0; r < repeat; ++r) {
      frame = useReference ? renderReference(refs, camera) : renderFrameWithBricks(scene.objects(), camera, options);
      times.push_back(frame.stats.ms);
    }
    std::sort(times.begin(), times.end());
    const double median = times[times.size() / 2];
    if (const int missing = useReference ? 0 : missingBricks(scene.objects()))
      std::fprintf(stderr,
                   "raystream render: %d brick(s) of out-of-core volumes did not fit in the brick cache; their regions "
                   "are drawn from coarser levels (raise --brick-cache-mb)\n",
                   missing);
    const std::string out = numberedPath(args.get("out"), int(f), numbered);
    writeColorImage(out, frame, desc.background, !args.has("transparent"));
    if (args.has("depth-out")) writeDepthImage(numberedPath(args.get("depth-out"), int(f), numbered), frame);

    size_t hitPixels = 0;
    for (size_t i = 0; i < frame.pixelCount(); ++i) hitPixels += frame.hit(i);
    std::string errorJson;
    double refMs = 0.0;
    if (compare) {
      const Frame ref = renderReference(refs, camera);
      refMs = ref.stats.ms;
      errorJson = compareFrames(frame, ref, camera, cellSize, valueRange).toJson();
    }
    if (args.has("stats") || compare) {
      std::printf(
          "{\"frame\": %zu, \"out\": \"%s\", \"width\": %d, \"height\": %d, \"renderer\": \"%s\", "
          "\"ms_median\": %s, \"ms_min\": %s, \"repeat\": %d, \"rays\": %llu, \"mrays_per_s\": %s, "
          "\"tiles_rendered\": %d, \"tiles_total\": %d, \"hit_pixels\": %zu",
          f, out.c_str(), desc.width, desc.height,
          useReference ? "reference" : scene.renderers.front()->describe().c_str(),
          formatNumber(median).c_str(), formatNumber(times.front()).c_str(), repeat,
          (unsigned long long)frame.stats.rays,
          formatNumber(double(frame.stats.rays) / (median * 1e3)).c_str(), frame.stats.tilesRendered,
          frame.stats.tilesTotal, hitPixels);
      if (options.screenInterpolation > 0 && !useReference)
        std::printf(", \"screen_interpolation\": %d, \"interpolated_pixels\": %llu", options.screenInterpolation,
                    (unsigned long long)frame.stats.interpolatedPixels);
      if (play) {
        std::printf(", \"time\": [");
        for (size_t i = 0; i < scene.desc.objects.size(); ++i)
          std::printf("%s%d", i ? ", " : "", scene.desc.objects[i].timeStep);
        std::printf("]");
      }
      if (compare)
        std::printf(", \"reference_ms\": %s, \"cell_size\": %s, \"error\": %s", formatNumber(refMs).c_str(),
                    formatNumber(cellSize).c_str(), errorJson.c_str());
      std::printf("}\n");
      std::fflush(stdout);
    }
    if (pickAt) {
      if (pickAt->first > camera.width() || pickAt->second > camera.height())
        throw errorf("raystream render: --pick ", pickAt->first, ",", pickAt->second, " lies outside the ",
                     camera.width(), " x ", camera.height(), " image");
      // As the protocol's pick: the reference's merge of the objects at the pixel.
      const RefPick hit = pickReference(refs, camera, pickAt->first - 0.5, pickAt->second - 0.5);
      nlohmann::json j = {{"frame", f}, {"x", pickAt->first}, {"y", pickAt->second}, {"hit", hit.object >= 0}};
      if (hit.object >= 0) {
        const size_t n = scene.desc.objects.size();
        const size_t o = size_t(hit.object) >= n ? scene.sliceOwners()[size_t(hit.object) - n] : size_t(hit.object);
        j["object"] = o;
        j["slice"] = size_t(hit.object) >= n || scene.desc.objects[o].mode == RenderMode::kSlice;
        j["world"] = {hit.world.x, hit.world.y, hit.world.z};
        j["depth"] = hit.linearDepth;
        j["value"] = std::isfinite(hit.fragment.value) ? nlohmann::json(hit.fragment.value) : nlohmann::json(nullptr);
      }
      std::printf("%s\n", nlohmann::json{{"pick", j}}.dump().c_str());
      std::fflush(stdout);
    }
  }
  return 0;
}

}  // namespace rs
