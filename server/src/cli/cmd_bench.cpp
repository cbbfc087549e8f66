// raystream bench: the thesis' measurement protocol (3.15) on one data set and mode.
//
// 512 x 512, 45 degree vertical field of view, the data centred, the camera on +z one
// bounding-box diagonal away, 50 frames turning once about (1, 1, 0) (the camera orbits,
// which gives the views of the thesis' rotating scene). Times are medians after one
// warm-up frame; the tree build is timed separately.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <numeric>

#include <nlohmann/json.hpp>
#include <tbb/global_control.h>
#include <tbb/info.h>

#include "accel/accel_cache.h"
#include "accel/pyramid_cache.h"
#include "cli/cli_util.h"
#include "cli/commands.h"
#include "data/resample.h"
#include "data/source.h"
#include "render/frame_renderer.h"
#include "accel/tet/tet_accel.h"
#include "render/kernels/grid/grid_factory.h"
#include "accel/surface/surface_bvh.h"
#include "accel/tet/tet_locator.h"
#include "render/kernels/kernel_isa.h"
#include "render/kernels/surface/surface_kernels.h"
#include "render/kernels/tet/tet_kernels.h"
#include "render/metrics.h"
#include "render/reference/reference_renderer.h"
#include "render/reference/reference_surface.h"
#include "render/reference/reference_tets.h"
#include "render/scene_builder.h"
#include "render/scene_json.h"
#include "render/shading/colormap.h"
#include "util/args.h"
#include "util/error.h"
#include "util/format.h"
#include "util/json_reader.h"

namespace rs {
namespace {

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}


// The orbit: frame times, rays, lost rays, and the frames kept for the reference.
struct OrbitRun {
  std::vector<double> ms;
  uint64_t rays = 0, lostRays = 0, concaveExits = 0, interpolatedPixels = 0;
  double totalMs = 0.0;
  std::vector<Frame> kept;
};

// How the orbit renders: render options (screen interpolation) and the resolution scale K:
// frames at (W/K) x (H/K), enlarged to W x H for the comparisons as the client shows the
// server's coarse frames (web/src/render/server_layer.ts: each frame pixel covers K x K
// viewport pixels; colour, depth and value replicated).
struct OrbitSettings {
  RenderOptions options;
  int scale = 1;
};

// Pixel replication of a frame rendered at 1/scale: viewport pixel x shows frame pixel
// floor((x + 0.5) * w / W) (x / K where K divides W).
Frame enlarged(const Frame& small, int width, int height) {
  Frame out;
  out.resize(width, height);
  out.stats = small.stats;
  for (int y = 0; y < height; ++y) {
    const size_t sy = std::min(size_t(small.height - 1), size_t((y + 0.5) * small.height / height));
    for (int x = 0; x < width; ++x) {
      const size_t sx = std::min(size_t(small.width - 1), size_t((x + 0.5) * small.width / width));
      const size_t from = sy * size_t(small.width) + sx, to = size_t(y) * size_t(width) + size_t(x);
      out.depth[to] = small.depth[from];
      out.value[to] = small.value[from];
      std::copy_n(small.rgba.begin() + ptrdiff_t(from * 4), 4, out.rgba.begin() + ptrdiff_t(to * 4));
    }
  }
  return out;
}

Camera orbitCamera(const CameraDesc& c, const Box3d& bounds, int width, int height, int scale) {
  return resolveCamera(c, bounds, std::max(1, width / scale), std::max(1, height / scale));
}

void keepFrame(OrbitRun& run, size_t f, Frame frame, const std::vector<int>& compare, int width, int height,
               int scale) {
  run.ms.push_back(frame.stats.ms);
  run.totalMs += frame.stats.ms;
  run.rays += frame.stats.rays;
  run.lostRays += frame.stats.lostRays;
  run.concaveExits += frame.stats.concaveExits;
  run.interpolatedPixels += frame.stats.interpolatedPixels;
  if (std::find(compare.begin(), compare.end(), int(f)) != compare.end())
    run.kept[f] = scale > 1 ? enlarged(frame, width, height) : std::move(frame);
}

OrbitRun runOrbit(const std::vector<const ObjectRenderer*>& objects, const std::vector<CameraDesc>& cameras,
                  const Box3d& bounds, int width, int height, const std::vector<int>& compare,
                  const OrbitSettings& how = {}) {
  OrbitRun run;
  renderFrame(objects, orbitCamera(cameras[0], bounds, width, height, how.scale), how.options);  // warm-up
  run.kept.resize(cameras.size());
  for (size_t f = 0; f < cameras.size(); ++f) {
    const Camera cam = orbitCamera(cameras[f], bounds, width, height, how.scale);
    keepFrame(run, f, renderFrame(objects, cam, how.options), compare, width, height, how.scale);
  }
  return run;
}

// Frame f renders perStep[(first + f) mod steps]: time-series playback.
OrbitRun runOrbit(const std::vector<std::vector<const ObjectRenderer*>>& perStep, int first,
                  const std::vector<CameraDesc>& cameras, const Box3d& bounds, int width, int height,
                  const std::vector<int>& compare, const OrbitSettings& how) {
  OrbitRun run;
  const size_t steps = perStep.size();
  renderFrame(perStep[size_t(first) % steps], orbitCamera(cameras[0], bounds, width, height, how.scale),
              how.options);  // warm-up
  run.kept.resize(cameras.size());
  for (size_t f = 0; f < cameras.size(); ++f) {
    const Camera cam = orbitCamera(cameras[f], bounds, width, height, how.scale);
    keepFrame(run, f, renderFrame(perStep[(size_t(first) + f) % steps], cam, how.options), compare, width, height,
              how.scale);
  }
  return run;
}

void putTimes(nlohmann::json& out, const OrbitRun& run, int frames) {
  out["fps"] = run.totalMs > 0.0 ? 1000.0 * frames / run.totalMs : 0.0;
  out["ms_per_frame_median"] = median(run.ms);
  out["ms_per_frame_min"] = *std::min_element(run.ms.begin(), run.ms.end());
  out["ms_per_frame_max"] = *std::max_element(run.ms.begin(), run.ms.end());
  out["mrays_per_s"] = run.totalMs > 0.0 ? double(run.rays) / (run.totalMs * 1e3) : 0.0;
}

// The worst error over the compared frames against frames from `other` (the reference
// renderer, or the full-resolution fast render without screen interpolation).
nlohmann::json worstErrors(const std::function<Frame(const Camera&)>& other, const OrbitRun& run,
                           const std::vector<int>& compare, const std::vector<CameraDesc>& cameras, const Box3d& bounds,
                           int width, int height, double cellSize, double valueRange, bool valueErrors,
                           const char* msKey) {
  nlohmann::json worst = {{"hit_mismatch_frac", 0.0}, {"depth_err_p50", 0.0}, {"depth_err_p999", 0.0},
                          {"rmse", 0.0},           {"psnr_db", 99.0},      {"max_abs", 0.0},
                          {"value_mean_abs", 0.0}};
  double otherMs = 0.0;
  std::vector<nlohmann::json> worstPixels;
  for (int f : compare) {
    const Camera cam = resolveCamera(cameras[size_t(f)], bounds, width, height);
    const Frame r = other(cam);
    otherMs += r.stats.ms;
    const FrameError e = compareFrames(run.kept[size_t(f)], r, cam, cellSize, valueRange);
    worst["hit_mismatch_frac"] = std::max(worst["hit_mismatch_frac"].get<double>(), e.hitMismatchFrac);
    worst["depth_err_p50"] = std::max(worst["depth_err_p50"].get<double>(), e.depthErrP50);
    worst["depth_err_p999"] = std::max(worst["depth_err_p999"].get<double>(), e.depthErrP999);
    worst["rmse"] = std::max(worst["rmse"].get<double>(), valueErrors ? e.valueRmse : e.rmse);
    worst["max_abs"] = std::max(worst["max_abs"].get<double>(), valueErrors ? e.valueMaxAbs : e.maxAbs);
    worst["psnr_db"] = std::min(worst["psnr_db"].get<double>(), e.psnrDb);
    worst["value_mean_abs"] = std::max(worst["value_mean_abs"].get<double>(), e.valueMeanAbs);
    worst["depth_err_p99"] = std::max(worst.value("depth_err_p99", 0.0), e.depthErrP99);
    worst["depth_err_max"] = std::max(worst.value("depth_err_max", 0.0), e.depthErrMax);
    for (const FrameError::WorstPixel& w : e.worst)
      worstPixels.push_back({{"frame", f}, {"x", w.x}, {"y", w.y}, {"where", w.where}, {"err", w.err},
                             {"depth", w.depth}, {"ref_depth", w.refDepth}});
    // Where the depth errors lie (render/metrics.h): the worst frame's figures per class,
    // pixel counts summed over the frames.
    const std::pair<const char*, const FrameError::DepthClass*> classes[] = {
        {"silhouette", &e.silhouette}, {"grazing", &e.grazing}, {"interior", &e.interior}};
    for (const auto& [name, d] : classes) {
      nlohmann::json& w = worst["depth_err_by_class"][name];
      if (!w.is_object()) w = nlohmann::json::object();
      w["pixels"] = w.value("pixels", int64_t(0)) + d->pixels;
      for (const auto& [key, v] : {std::pair<const char*, double>{"p50", d->p50}, {"p99", d->p99},
                                   {"p999", d->p999}, {"max", d->max}})
        w[key] = std::max(w.value(key, 0.0), v);
    }
  }
  worst["frames_compared"] = compare;
  // The largest depth errors of all compared frames, with their frame.
  std::sort(worstPixels.begin(), worstPixels.end(),
            [](const nlohmann::json& a, const nlohmann::json& b) { return a["err"].get<double>() > b["err"].get<double>(); });
  if (worstPixels.size() > FrameError::kWorstPixels) worstPixels.resize(FrameError::kWorstPixels);
  worst["worst_pixels"] = worstPixels;
  worst[msKey] = compare.empty() ? 0.0 : otherMs / double(compare.size());
  return worst;
}

// --reference-cache: reference frames on disk, so that sweeps over settings the reference
// does not see render it once. The key is the command line without those settings.
struct ReferenceCache {
  std::string dir, key;  // dir empty: no cache

  static ReferenceCache make(const std::string& dir, int argc, char** argv) {
    // Options the reference renderer ignores (it has no trees, packets, grey levels, early
    // termination or pre-integration, and renders at full size without interpolation).
    static const char* const kValueOptions[] = {"threads", "packet", "screen-interpolation", "scale", "accel",
                                                "mip-levels", "reference-cache", "reference-frames", "pyramid-level"};
    static const char* const kFlags[] = {"json", "no-early-termination", "preintegrated", "reference"};
    ReferenceCache c;
    c.dir = dir;
    uint64_t h = 1469598103934665603ull;  // FNV-1a over the kept arguments
    for (int i = 0; i < argc; ++i) {
      std::string a = argv[i];
      if (a.rfind("--", 0) == 0) {
        const std::string name = a.substr(2, a.find('=') == std::string::npos ? std::string::npos : a.find('=') - 2);
        const bool inlineValue = a.find('=') != std::string::npos;
        if (std::find(std::begin(kFlags), std::end(kFlags), name) != std::end(kFlags)) continue;
        if (std::find(std::begin(kValueOptions), std::end(kValueOptions), name) != std::end(kValueOptions)) {
          if (!inlineValue) ++i;
          continue;
        }
      }
      for (char ch : a + '\0') h = (h ^ uint8_t(ch)) * 1099511628211ull;
    }
    char buf[32];
    std::snprintf(buf, sizeof buf, "%016llx", (unsigned long long)h);
    c.key = buf;
    return c;
  }

  Frame get(int frame, const std::function<Frame()>& render) const {
    if (dir.empty()) return render();
    const std::string path = dir + "/ref_" + key + "_" + std::to_string(frame) + ".bin";
    Frame f;
    if (std::ifstream in{path, std::ios::binary}) {
      int32_t wh[2] = {0, 0};
      in.read(reinterpret_cast<char*>(wh), sizeof wh);
      f.resize(wh[0], wh[1]);
      in.read(reinterpret_cast<char*>(f.rgba.data()), std::streamsize(f.rgba.size()));
      in.read(reinterpret_cast<char*>(f.depth.data()), std::streamsize(f.depth.size() * sizeof(float)));
      in.read(reinterpret_cast<char*>(f.value.data()), std::streamsize(f.value.size() * sizeof(float)));
      in.read(reinterpret_cast<char*>(&f.stats.ms), sizeof f.stats.ms);
      if (in) return f;
    }
    f = render();
    const std::string tmp = path + ".tmp";
    {
      std::ofstream out(tmp, std::ios::binary);
      const int32_t wh[2] = {f.width, f.height};
      out.write(reinterpret_cast<const char*>(wh), sizeof wh);
      out.write(reinterpret_cast<const char*>(f.rgba.data()), std::streamsize(f.rgba.size()));
      out.write(reinterpret_cast<const char*>(f.depth.data()), std::streamsize(f.depth.size() * sizeof(float)));
      out.write(reinterpret_cast<const char*>(f.value.data()), std::streamsize(f.value.size() * sizeof(float)));
      out.write(reinterpret_cast<const char*>(&f.stats.ms), sizeof f.stats.ms);
      if (!out) throw errorf("raystream bench: cannot write the reference cache file '", tmp, "'");
    }
    std::rename(tmp.c_str(), path.c_str());
    return f;
  }
};

nlohmann::json referenceErrors(const ReferenceObject& ref, const OrbitRun& run, const std::vector<int>& compare,
                               const std::vector<CameraDesc>& cameras, const Box3d& bounds, int width, int height,
                               double cellSize, double valueRange, bool valueErrors, const ReferenceCache& cache) {
  size_t k = 0;
  return worstErrors(
      [&](const Camera& cam) { return cache.get(compare[k++], [&] { return renderReference({&ref}, cam); }); }, run,
      compare, cameras, bounds, width, height, cellSize, valueRange, valueErrors, "reference_ms_per_frame");
}

// A large deformation for the benchmark (thesis 4.8.2.1): a quarter turn of twist about
// the z axis through the centre over the height, and a bend in x.
std::vector<Vec3d> twisted(const std::vector<Vec3d>& points, const Box3d& box) {
  const Vec3d c = box.center(), size = box.size();
  std::vector<Vec3d> out(points.size());
  for (size_t i = 0; i < points.size(); ++i) {
    const Vec3d p = points[i] - c;
    const double a = 0.5 * M_PI * (size.z > 0.0 ? p.z / size.z : 0.0);
    const double bend = 0.15 * size.x * std::sin(M_PI * (size.z > 0.0 ? p.z / size.z : 0.0));
    out[i] = c + Vec3d(p.x * std::cos(a) - p.y * std::sin(a) + bend, p.x * std::sin(a) + p.y * std::cos(a), p.z);
  }
  return out;
}

// The thesis protocol's cameras (3.15): on +z one diagonal away, 45 degrees, orbiting once
// about (1, 1, 0) over the frames; still (--still): the first camera for every frame (the
// thesis' 4D animation runs while the camera stands; 5.6.5).
std::vector<CameraDesc> protocolCameras(int frames, bool still = false) {
  CameraDesc base;
  base.viewDirection = Vec3d(0, 0, 1);
  base.up = Vec3d(0, 1, 0);
  base.fovYDeg = 45.0;
  std::vector<CameraDesc> cameras = orbitCameras(base, Vec3d(1, 1, 0), frames);
  if (still) cameras.assign(size_t(frames), cameras[0]);
  return cameras;
}

// With --reference: the frames compared, --reference-frames of them evenly spread.
std::vector<int> comparedFrames(const ArgParser& args, int frames) {
  const int n = args.has("reference") ? std::min(frames, args.getInt("reference-frames", 5, 1, 100000)) : 0;
  std::vector<int> compare;
  for (int i = 0; i < n; ++i) compare.push_back(int(int64_t(i) * frames / n));
  return compare;
}

// The benchmark's lights: a headlight, and with shadows a directional light from the upper left.
std::vector<Light> benchLights(bool shadows) {
  std::vector<Light> lights{Light{}};
  if (shadows) {
    Light sun;
    sun.type = Light::Type::kDirectional;
    sun.direction = Vec3d(-0.4, -0.7, -0.6);
    sun.intensity = 0.6;
    lights[0].intensity = 0.5;
    lights.push_back(sun);
  }
  return lights;
}

// Triangle surfaces (issue 18): the BVH build timed, the orbit, and with --reference the
// error against the double-precision reference in units of the scene diagonal.
int benchSurface(const ArgParser& args, int argc, char** argv, const std::shared_ptr<const TriMesh>& mesh,
                 const ObjectDesc& object, int width, int height, int frames, int usedThreads,
                 const OrbitSettings& how) {
  std::shared_ptr<const Volume> colorVolume;
  std::shared_ptr<const TetMesh> colorMesh;
  std::shared_ptr<const TetLocator> colorLocator;
  if (!object.surface.colorData.empty()) {
    const DataSet c = openData(object.surface.colorData);
    colorVolume = c.volume;
    colorMesh = c.mesh;
    if (!colorVolume && !colorMesh)
      throw errorf("raystream bench: --color-data '", object.surface.colorData, "' is not a grid or a tet mesh");
  }
  checkSurfaceObject(*mesh, object, colorVolume.get(), colorMesh.get());
  double locatorS = 0.0;
  if (colorMesh) {
    const auto t = std::chrono::steady_clock::now();
    colorLocator = std::make_shared<const TetLocator>(TetLocator::build(colorMesh));
    locatorS = std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
  }
  const std::vector<Light> lights = benchLights(object.shadows);
  const auto buildStart = std::chrono::steady_clock::now();
  auto bvh = std::make_shared<const SurfaceBvh>(SurfaceBvh::build(*mesh, mesh->bounds().lo));
  const double buildS = std::chrono::duration<double>(std::chrono::steady_clock::now() - buildStart).count();
  auto renderer = makeSurfaceRenderer(mesh, object, lights, bvh, colorVolume, nullptr, colorLocator);
  // --play: color_data's next time step every frame, a renderer per step (casting: the cell
  // masks and float fields of each step; the BVH is shared).
  const bool play = args.has("play");
  if (play && (!colorVolume || colorVolume->timeSteps() < 2))
    throw Error("raystream bench: --play needs --color-data with time steps");
  std::vector<std::unique_ptr<ObjectRenderer>> stepRenderers;
  double stepBuildS = 0.0;
  // Mode casting's steps share the mold's first pass (5.6.5) unless --no-pass-cache.
  std::shared_ptr<StepShare> share;
  if (play && object.mode == RenderMode::kCasting && !args.has("no-pass-cache")) share = makeCastingPassCache();
  if (play) {
    const auto t = std::chrono::steady_clock::now();
    for (int k = 0; k < colorVolume->timeSteps(); ++k) {
      ObjectDesc o = object;
      o.timeStep = k;
      stepRenderers.push_back(makeSurfaceRenderer(mesh, o, lights, bvh, colorVolume, share));
    }
    stepBuildS = std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
  }

  const std::vector<CameraDesc> cameras = protocolCameras(frames, args.has("still"));
  const Box3d bounds = renderer->worldBounds();
  const std::vector<int> compare = comparedFrames(args, frames);
  const int refFrames = int(compare.size());
  OrbitRun run;
  if (play) {
    std::vector<std::vector<const ObjectRenderer*>> perStep;
    for (const auto& r : stepRenderers) perStep.push_back({r.get()});
    run = runOrbit(perStep, object.timeStep, cameras, bounds, width, height, compare, how);
  } else {
    run = runOrbit({renderer.get()}, cameras, bounds, width, height, compare, how);
  }

  nlohmann::json out;
  out["data"] = mesh->source;
  if (colorVolume) {
    out["color_data"] = colorVolume->source;
    out["time_steps"] = colorVolume->timeSteps();
  }
  if (play) {
    out["play"] = true;
    out["step_renderers_s"] = stepBuildS;
    out["pass_cache"] = share != nullptr;
    if (share) {
      out["pass_cache_bytes"] = share->bytes();
      out["pass_cache_reused_rays_per_frame"] = double(share->reusedRays()) / double(frames);
    }
  }
  out["still"] = args.has("still");
  if (colorMesh) {
    out["color_data"] = colorMesh->source;
    out["color_data_tets"] = colorMesh->tetCount();
    out["tet_locator_s"] = locatorS;
    out["tet_locator_bytes"] = colorLocator->bytes();
  }
  out["kind"] = "surface";
  out["triangles"] = mesh->triangleCount();
  out["points"] = mesh->points.size();
  out["degenerate_triangles"] = mesh->degenerateCount();
  if (!mesh->fields.empty()) out["field"] = mesh->field(object.field).name;
  out["mode"] = renderModeName(object.mode);
  out["accel"] = SurfaceBvh::kName;
  out["renderer"] = renderer->describe();
  out["packet"] = object.packet;
  out["shadows"] = object.shadows;
  out["width"] = width;
  out["height"] = height;
  out["frames"] = frames;
  out["threads"] = usedThreads;
  out["screen_interpolation"] = how.options.screenInterpolation;
  out["scale"] = how.scale;
  putTimes(out, run, frames);
  out["rays_per_frame"] = double(run.rays) / double(frames);
  out["build_s"] = buildS;
  const SurfaceBvhStats& st = bvh->stats();
  out["bvh"] = {{"quality", st.quality},
                {"normals_s", st.normalsSeconds},
                {"bvh_s", st.bvhSeconds},
                {"bvh_bytes", st.bvhBytes},
                {"s_per_million_triangles", st.triangles ? buildS * 1e6 / double(st.triangles) : 0.0}};
  const uint64_t dataBytes = mesh->memory().ownedBytes;
  out["data_bytes"] = dataBytes;
  out["accel_bytes"] = bvh->bytes();
  out["accel_to_data"] = dataBytes ? double(bvh->bytes()) / double(dataBytes) : 0.0;
  out["accel_bytes_per_triangle"] = double(bvh->bytes()) / double(std::max<size_t>(1, mesh->triangleCount()));
  out["cpu"] = cpuModel();
  out["isa"] = isaName(activeIsa());
  const double diagonal = std::max(1e-300, mesh->bounds().diagonal());
  out["depth_unit"] = "scene diagonal";
  if (refFrames > 0) {
    if (play) throw Error("raystream bench: --reference compares one time step; leave out --play");
    const ReferenceCache refCache = ReferenceCache::make(args.get("reference-cache"), argc, argv);
    auto ref = makeReferenceSurface(mesh, object, lights, colorVolume, colorMesh);
    double valueRange = 1.0;
    if (colorMesh) {
      const ValueRange r = colorMesh->field(object.tet.colorField).range();
      if (r.valid() && r.max > r.min) valueRange = r.max - r.min;
    } else if (colorVolume) {
      const ValueRange r = colorVolume->fieldStep(object.tet.colorField, object.timeStep).range();
      if (r.valid() && r.max > r.min) valueRange = r.max - r.min;
    } else if (!mesh->fields.empty()) {
      const ValueRange r = mesh->field(object.field).range();
      if (r.valid() && r.max > r.min) valueRange = r.max - r.min;
    }
    out["error"] = referenceErrors(*ref, run, compare, cameras, bounds, width, height, diagonal, valueRange,
                                   /*valueErrors=*/false, refCache);
  }
  if (args.has("json")) {
    std::printf("%s\n", out.dump().c_str());
    return 0;
  }
  std::printf("%s  %s  %zu triangles, %zu points\n", out["renderer"].get<std::string>().c_str(), mesh->source.c_str(),
              mesh->triangleCount(), mesh->points.size());
  std::printf("%d frames %dx%d, %d threads: %.2f fps, median %.2f ms/frame (min %.2f, max %.2f), %.2f Mrays/s\n",
              frames, width, height, usedThreads, out["fps"].get<double>(), out["ms_per_frame_median"].get<double>(),
              out["ms_per_frame_min"].get<double>(), out["ms_per_frame_max"].get<double>(),
              out["mrays_per_s"].get<double>());
  std::printf("build %.3f s (normals %.3f s, BVH %.3f s, %.2f s per million triangles); data %s, accel %s\n", buildS,
              st.normalsSeconds, st.bvhSeconds, out["bvh"]["s_per_million_triangles"].get<double>(),
              formatBytes(dataBytes).c_str(), formatBytes(bvh->bytes()).c_str());
  if (out.contains("error")) std::printf("error (depth in scene diagonals): %s\n", out["error"].dump().c_str());
  std::printf("cpu: %s, kernels %s\n", out["cpu"].get<std::string>().c_str(), out["isa"].get<std::string>().c_str());
  return 0;
}

uint64_t meshBytes(const TetMesh& m) {
  return m.points.size() * sizeof(Vec3d) + m.tets.size() * 16 + m.neighbors.size() * 16 + m.regions.size() * 4 +
         m.fields.size() * m.points.size() * sizeof(float);
}

}  // namespace

int runBench(int argc, char** argv) {
  ArgParser args("raystream bench",
                 "raystream bench --data FILE|gen:... --mode MODE [options]",
                 "Renders the thesis protocol (3.15): 512x512, 45 degrees, camera on +z one bounding-box\n"
                 "diagonal from the centre, 50 frames orbiting once about (1, 1, 0). Prints frame times\n"
                 "(medians after a warm-up frame), tree build time and memory, and with --reference the\n"
                 "error against the double-precision reference renderer (worst over the compared frames).\n"
                 "Error keys: hit_mismatch_frac, depth_err_p50/p999 (cell units; tets: mean-edge units);\n"
                 "for surfaces and volume rendering rmse, psnr_db, max_abs are of the 8-bit colour; for\n"
                 "mip they are of the value, normalised by the value range (psnr_db of the colour).\n"
                 "Grids take " + renderModeNames(DataKind::kGrid) + "; tet meshes (gen:tetcube:Q,\n"
                 ".vtu/.vtk files) " + renderModeNames(DataKind::kTetMesh) + "; triangle surfaces (.stl,\n"
                 ".obj, .ply, .vtp, legacy .vtk POLYDATA) " + renderModeNames(DataKind::kSurface) +
                 " (`raystream modes`); surface depth errors are in\n"
                 "units of the scene diagonal.\n" +
                 "Volume mode without --tf: tets the colour map with opacity 0.5 x^2 over the field's\n"
                 "range (x in [0, 1]) per unit distance of a 32nd of the bounding-box diagonal; grids\n"
                 "opacity 0 up to the histogram's Otsu threshold, then a ramp to 0.5 at the top.\n"
                 "Grid volume errors are against the reference at an 8x finer step in double.");
  args.option("data", "FILE|gen:...", "data set (required)");
  args.option("field", "NAME", "field (default: the first)");
  args.option("time", "T", "time step (default 0)");
  args.option("mode", "MODE", renderModeNames() + "; dvr = volume (required)");
  args.option("iso", "V", "iso value (default: the middle of the value range)");
  args.option("mip-levels", "N", "MIP grey levels (0 = exact, default)");
  args.option("mip-threshold", "V", "MIP background-noise threshold (values at or below are not shown)");
  args.option("labels", "L,L,...", "label values to show (grids: label fields, bitmask tree; tets: regions)");
  args.option("label-data", "FILE|gen:...", "grids, volume mode with --labels: labels from this data set on the same "
                                           "grid; colour by label, opacity by --data through the transfer function");
  args.option("label-opacity", "A", "volume mode with --labels and no --label-data: opacity per unit distance "
                                    "(default 0.5)");
  args.option("accel", "KIND", std::string("grid acceleration: ") + kAccelNames + " (default auto)");
  args.option("size", "WxH", "viewport (default 512x512)");
  args.option("frames", "N", "frames of the orbit (default 50)");
  args.option("threads", "N", "render and build threads (default: all cores)");
  args.option("packet", "N", "rays per packet: 1 (single), 4 (2x2), 8 (4x2; default)");
  args.flag("shadows", "hard shadows from a directional light by shadow rays");
  args.option("upsample", "K", "grids: upsample the field K times per axis first (trilinear)");
  args.option("tf", "FILE|PRESET", "volume mode: transfer function (a scene file's transfer_function object "
                                   "as JSON, or a colour map preset name; default: tets the colour map with "
                                   "opacity 0.5 x^2, grids from the histogram, see defaultGridTransferFunction)");
  args.flag("no-early-termination", "volume mode: every ray to its end (no stop at opacity 0.995)");
  args.option("step", "H", "grids, volume / x-ray: sample spacing in smallest cell edges (default 0.5)");
  args.flag("preintegrated", "grids, volume mode: pre-integrated segments between samples (scene key "
                             "\"integration\": \"preintegrated\") instead of the sampled midpoint rule");
  args.option("color-field", "NAME", "tets: colour surfaces by this field; surfaces: the field of --color-data");
  args.option("color-data", "FILE|gen:...", "surfaces: colour by this grid's or tet mesh's --color-field at the hit "
                                            "(mode opaque), or the filling simulation (a grid) of mode casting");
  args.option("color-interpolation", "linear|nearest", "surfaces with --color-data: trilinear / P1 (default) or nearest");
  args.option("metal-field", "NAME", "mode casting: the field of --color-data where the metal is (default: the first)");
  args.option("metal-iso", "V", "mode casting: metal where --metal-field >= V (default: the middle of its range)");
  args.option("mold-opacity", "A", "mode casting: the mold's opacity (default 0.25)");
  args.option("value-regions", "B,B,...", "mode casting: the result bins shown (0..31 over the window; default all)");
  args.option("window", "LO,HI", "colour window (default: the field's range)");
  args.option("iso-lines", "N", "tets: iso lines of the coloured field at N steps");
  args.flag("mesh-edges", "tets: draw the tet edges on surfaces");
  args.flag("deform", "tets: then twist the mesh (a quarter turn and a bend), update the tree in O(n) and "
                      "render the orbit again: update time and speed after the deformation");
  args.flag("play", "grids with time steps: the next time step every frame (thesis 3.15 variant); one tree per "
                    "step, all built first, memory per step reported");
  args.flag("still", "every frame from the protocol's first camera (with --play: the thesis' 4D animation, "
                     "camera standing)");
  args.flag("no-pass-cache", "mode casting with --play: both ray casting passes every step (no cached first "
                             "pass shared by the steps; thesis 5.6.5)");
  args.option("screen-interpolation", "T", "thresholded screen interpolation (thesis 5.7.4.2) at T in 8-bit colour "
                                          "units: corner rays of 4x4 blocks first, the rest interpolated where the "
                                          "corners differ by less (0 = off, default)");
  args.option("scale", "K", "render at (W/K)x(H/K) and enlarge K times by pixel replication, as the client shows "
                            "the server's coarse frames (default 1); errors at full size");
  args.option("pyramid-level", "L", "grids: render pyramid level L of the data (average of 3x3x3 points per level, "
                                    "as the server's budget frames do; default 0: the data)");
  args.flag("reference", "also compute the error against the reference renderer (with --screen-interpolation, "
                         "--scale or --pyramid-level also against the full fast render: error_vs_full)");
  args.option("reference-frames", "N", "frames compared with --reference, evenly spread (default 5)");
  args.option("reference-cache", "DIR", "keep reference frames in DIR and reuse them when only settings the reference "
                                        "ignores differ (threads, packet, accel, mip-levels, screen-interpolation, "
                                        "scale, early termination, pre-integration); reference_ms is the first render's");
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
  const auto mode = parseRenderMode(args.get("mode"), /*allowAlias=*/true);
  if (!mode) throw errorf("raystream bench: --mode '", args.get("mode"), "' is not one of ", renderModeNames());
  object.mode = *mode;
  const auto accel = parseAccel(args.get("accel", "auto"));
  if (!accel) throw errorf("raystream bench: --accel '", args.get("accel"), "' is not one of ", kAccelNames);
  object.accel = *accel;
  object.packet = args.getInt("packet", 8, 1, 8);
  object.shadows = args.has("shadows");
  object.mip.levels = args.getInt("mip-levels", 0, 0, 65536);
  if (args.has("mip-threshold")) object.mip.threshold = parseNumber(args, "mip-threshold");
  if (args.has("labels")) object.labels = args.getIntList("labels", "", INT64_MIN, INT64_MAX);
  object.labelData = args.get("label-data");
  if (args.has("label-opacity")) {
    object.volume.labelOpacity = parseNumber(args, "label-opacity");
    if (!(object.volume.labelOpacity >= 0.0 && object.volume.labelOpacity <= 1.0))
      throw Error("raystream bench: --label-opacity must be in [0, 1]");
  }
  object.volume.earlyTermination = !args.has("no-early-termination");
  object.volume.preintegrated = args.has("preintegrated");
  object.tet.colorField = args.get("color-field");
  object.tet.isoLines = args.getInt("iso-lines", 0, 0, 1000);
  object.tet.meshEdges = args.has("mesh-edges");
  object.surface.colorData = args.get("color-data");
  if (args.has("color-interpolation")) {
    const std::string ci = args.get("color-interpolation");
    if (ci != "linear" && ci != "nearest")
      throw errorf("raystream bench: --color-interpolation '", ci, "' is not one of linear, nearest");
    object.surface.nearest = ci == "nearest";
  }
  object.casting.metalField = args.get("metal-field");
  if (args.has("metal-iso")) object.casting.metalIso = parseNumber(args, "metal-iso");
  if (args.has("mold-opacity")) {
    object.casting.moldOpacity = parseNumber(args, "mold-opacity");
    if (!(object.casting.moldOpacity >= 0.0 && object.casting.moldOpacity <= 1.0))
      throw Error("raystream bench: --mold-opacity must be in [0, 1]");
  }
  if (args.has("value-regions")) {
    object.casting.regionMask = 0;
    for (int64_t b : args.getIntList("value-regions", "", 0, CastingOptions::kBins - 1))
      object.casting.regionMask |= 1u << unsigned(b);
  }
  if (args.has("window")) {
    const std::string w = args.get("window");
    const size_t comma = w.find(',');
    double lo = 0, hi = 0;
    size_t u1 = 0, u2 = 0;
    try {
      lo = std::stod(w.substr(0, comma), &u1);
      hi = std::stod(w.substr(comma == std::string::npos ? w.size() : comma + 1), &u2);
    } catch (...) {
      u1 = 0;
    }
    if (comma == std::string::npos || u1 != comma || u2 != w.size() - comma - 1 || !(hi > lo))
      throw errorf("raystream bench: --window '", w, "' is not LO,HI with LO < HI");
    object.windowLo = lo;
    object.windowHi = hi;
  }
  if (args.has("tf")) {
    const std::string tf = args.get("tf");
    nlohmann::json j;
    if (ColorMap::preset(tf)) {
      j = {{"transfer_function", {{"preset", tf}}}};
    } else {
      j = {{"transfer_function", readJsonFile(tf, "transfer function")}};
    }
    JsonObject jo(j, "--tf");
    applyObjectParams(object, jo);
  }
  int width = 512, height = 512;
  args.getSize("size", width, height);
  const int frames = args.getInt("frames", 50, 1, 100000);
  const int upsampleFactor = args.getInt("upsample", 1, 1, 16);
  OrbitSettings how;
  how.options.screenInterpolation = args.getInt("screen-interpolation", 0, 0, 255);
  how.scale = args.getInt("scale", 1, 1, 64);
  if (how.scale > std::min(width, height)) throw errorf("raystream bench: --scale ", how.scale, " exceeds the viewport");

  DataSet data = openData(object.data);
  if (data.bricked)
    throw errorf("raystream bench: '", object.data, "' is out of core (bricked): bench measures volumes in memory; "
                 "tests/bench/out_of_core_bench.py measures these through the server (open, first image, orbit, rest)");
  const bool mesh = data.mesh != nullptr;
  const bool surface = data.surface != nullptr;
  if ((mesh || surface) && upsampleFactor > 1) throw Error("raystream bench: --upsample is for grids");
  try {
    requireModeFor(object.mode, mesh ? DataKind::kTetMesh : surface ? DataKind::kSurface : DataKind::kGrid);
  } catch (const Error& e) {
    throw errorf("raystream bench: --", e.what());
  }
  if (surface) {
    for (const char* o : {"deform", "step", "label-data", "pyramid-level", "upsample", "labels", "iso-lines",
                          "mesh-edges"})
      if (args.has(o)) throw errorf("raystream bench: --", o, " is not for surfaces");
    return benchSurface(args, argc, argv, data.surface, object, width, height, frames, usedThreads, how);
  }
  for (const char* o : {"color-data", "color-interpolation", "metal-field", "metal-iso", "mold-opacity", "value-regions"})
    if (args.has(o)) throw errorf("raystream bench: --", o, " is for triangle surfaces");
  if (!mesh && (args.has("deform") || !object.tet.colorField.empty() || object.tet.isoLines || object.tet.meshEdges))
    throw Error("raystream bench: --deform, --color-field, --iso-lines and --mesh-edges are for tet meshes");
  if (args.has("step")) {
    if (mesh) throw Error("raystream bench: --step is for grids (tets integrate per tet)");
    object.volume.sampleStep = parseNumber(args, "step");
    if (!(object.volume.sampleStep >= 1.0 / 64.0 && object.volume.sampleStep <= 16.0))
      throw Error("raystream bench: --step must be in [1/64, 16] cell edges");
  }

  // Data (grids optionally upsampled; the upsampled volume replaces the source).
  std::shared_ptr<const Volume> volume = data.volume;
  if (volume && upsampleFactor > 1) {
    volume = upsample(*volume, object.field, object.timeStep, upsampleFactor, LoadOptions{}.budget());
    object.timeStep = 0;
  }
  std::shared_ptr<const Volume> labelVolume;
  if (!object.labelData.empty()) {
    if (mesh) throw Error("raystream bench: --label-data is for grids");
    if (upsampleFactor > 1) throw Error("raystream bench: --label-data and --upsample do not combine");
    labelVolume = openData(object.labelData).volume;
    if (!labelVolume) throw errorf("raystream bench: --label-data '", object.labelData, "' is not a grid");
    checkLabelData(*volume, *labelVolume, object);
  }
  const ValueRange range = mesh ? data.mesh->field(object.field).range()
                                : volume->fieldStep(object.field, object.timeStep).range();
  object.iso.value = args.has("iso") ? parseNumber(args, "iso") : 0.5 * (range.min + range.max);

  SceneDesc scene;
  scene.objects = {object};
  scene.lights = benchLights(object.shadows);
  AccelCache cache;
  std::shared_ptr<TetAccel> tetAccel;
  const auto buildStart = std::chrono::steady_clock::now();
  std::unique_ptr<ObjectRenderer> renderer;
  std::unique_ptr<ObjectRenderer> fullRenderer;  // --pyramid-level: the data itself, for error_vs_full
  if (mesh) {
    const MeshField& f = data.mesh->field(object.field);
    tetAccel = std::make_shared<TetAccel>(TetAccel::build(*data.mesh, f, data.mesh->bounds().center()));
    renderer = makeTetRenderer(data.mesh, object, scene.lights, tetAccel);
  } else {
    const int level = args.getInt("pyramid-level", 0, 0, kMaxPyramidLevel);
    if (level > pyramidLevels(*volume))
      throw errorf("raystream bench: --pyramid-level ", level, ": the data has ", pyramidLevels(*volume),
                   " pyramid levels");
    renderer = level > 0 ? makeGridLevelRenderer(volume, object, scene.lights, cache, level)
                         : makeGridRenderer(volume, object, scene.lights, cache, labelVolume);
    if (level > 0) fullRenderer = makeGridRenderer(volume, object, scene.lights, cache, labelVolume);
  }
  // --play: a renderer (and tree) per time step, frame f shows step (time + f) mod steps.
  const bool play = args.has("play");
  if (play && (mesh || volume->timeSteps() < 2)) throw Error("raystream bench: --play needs a grid with time steps");
  std::vector<std::unique_ptr<ObjectRenderer>> stepRenderers;
  if (play) {
    for (int k = 0; k < volume->timeSteps(); ++k) {
      ObjectDesc o = object;
      o.timeStep = k;
      stepRenderers.push_back(makeGridRenderer(volume, o, scene.lights, cache, labelVolume));
    }
  }
  const double buildS = std::chrono::duration<double>(std::chrono::steady_clock::now() - buildStart).count();
  const std::vector<const ObjectRenderer*> objects{renderer.get()};

  // The protocol's cameras.
  const std::vector<CameraDesc> cameras = protocolCameras(frames, args.has("still"));
  const Box3d bounds = renderer->worldBounds();
  const std::vector<int> compare = comparedFrames(args, frames);
  const int refFrames = int(compare.size());
  OrbitRun run;
  if (play) {
    std::vector<std::vector<const ObjectRenderer*>> perStep;
    for (const auto& r : stepRenderers) perStep.push_back({r.get()});
    run = runOrbit(perStep, object.timeStep, cameras, bounds, width, height, compare, how);
  } else {
    run = runOrbit(objects, cameras, bounds, width, height, compare, how);
  }

  nlohmann::json out;
  if (mesh) {
    out["data"] = data.mesh->source;
    out["tets"] = data.mesh->tets.size();
    out["points"] = data.mesh->points.size();
    out["field"] = data.mesh->field(object.field).name;
  } else {
    out["data"] = volume->source;
    out["dims"] = {volume->dims[0], volume->dims[1], volume->dims[2]};
    out["type"] = scalarName(volume->fieldStep(object.field, object.timeStep).type());
  }
  out["mode"] = renderModeName(object.mode);
  out["accel"] = mesh ? std::string(TetAccel::kName) : std::string(accelName(resolveGridAccel(object)));
  out["renderer"] = renderer->describe();
  out["iso"] = object.iso.value;
  out["mip_levels"] = object.mip.levels;
  out["packet"] = object.packet;
  out["shadows"] = object.shadows;
  out["width"] = width;
  out["height"] = height;
  out["frames"] = frames;
  out["threads"] = usedThreads;
  out["screen_interpolation"] = how.options.screenInterpolation;
  out["scale"] = how.scale;
  out["pyramid_level"] = mesh ? 0 : args.getInt("pyramid-level", 0, 0, kMaxPyramidLevel);
  if (how.scale > 1) out["render_size"] = {std::max(1, width / how.scale), std::max(1, height / how.scale)};
  putTimes(out, run, frames);
  out["rays_per_frame"] = double(run.rays) / double(frames);
  if (how.options.screenInterpolation > 0)
    out["interpolated_pixels_per_frame"] = double(run.interpolatedPixels) / double(frames);
  out["build_s"] = buildS;
  uint64_t dataBytes = mesh ? meshBytes(*data.mesh) : volume->fieldStep(object.field, object.timeStep).bytes();
  if (play) dataBytes *= uint64_t(volume->timeSteps());  // every step is rendered
  const uint64_t accelBytes = mesh ? tetAccel->bytes() : cache.bytes();
  out["data_bytes"] = dataBytes;
  out["accel_bytes"] = accelBytes;
  out["accel_to_data"] = dataBytes ? double(accelBytes) / double(dataBytes) : 0.0;
  if (mesh) {
    const double n = double(std::max<size_t>(1, data.mesh->tets.size()));
    const TetAccelStats& st = tetAccel->stats();
    out["accel_bytes_per_tet"] = double(accelBytes) / n;
    // What rendering needs: tree + records + ids, plus the mesh's tets (colour fields,
    // values) and fields; points and neighbours are input only (kept for deformation).
    out["render_bytes_per_tet"] =
        (double(accelBytes) + double(data.mesh->tets.size()) * 16 +
         double(data.mesh->fields.size() * data.mesh->points.size()) * 4) / n;
    out["total_bytes_per_tet"] = double(accelBytes + dataBytes) / n;
    out["tree"] = {{"nodes", st.nodes},          {"leaves", st.leaves},
                   {"max_depth", st.maxDepth},   {"max_leaf_tets", st.maxLeafTets},
                   {"degenerate", st.degenerate}, {"inverted", st.inverted},
                   {"tree_s", st.buildSeconds},  {"records_s", st.recordsSeconds}};
    out["tree"]["tets_per_s"] = st.buildSeconds > 0 ? double(data.mesh->tets.size()) / st.buildSeconds : 0.0;
    out["early_termination"] = object.volume.earlyTermination;
    if (isSemiTransparent(object.mode)) {
      out["lost_rays"] = run.lostRays;
      out["concave_exits"] = run.concaveExits;
    }
  }
  if (!mesh) {  // every structure built, with its speed in grid points (voxels) per second
    const double voxels = double(volume->dims[0]) * double(volume->dims[1]) * double(volume->dims[2]);
    out["trees"] = nlohmann::json::array();
    for (const AccelInfo& e : cache.entries())
      out["trees"].push_back({{"name", e.name},
                              {"build_s", e.buildSeconds},
                              {"bytes", e.bytes},
                              {"voxels_per_s", e.buildSeconds > 0 ? voxels / e.buildSeconds : 0.0}});
  }
  if (play) {
    out["play"] = true;
    out["time_steps"] = volume->timeSteps();
    out["data_bytes_per_step"] = volume->fieldStep(object.field, 0).bytes();
    out["accel_bytes_per_step"] = double(accelBytes) / double(volume->timeSteps());
  }
  out["still"] = args.has("still");
  out["cpu"] = cpuModel();
  out["isa"] = isaName(activeIsa());  // the kernels' path (render/kernels/kernel_isa.h)

  if (refFrames > 0) {
    if (play) throw Error("raystream bench: --reference compares one time step; leave out --play");
    const bool valueErrors = object.mode == RenderMode::kMip;
    const ReferenceCache refCache = ReferenceCache::make(args.get("reference-cache"), argc, argv);
    if (!mesh) out["sample_step"] = object.volume.sampleStep;
    if (mesh) {
      auto ref = makeReferenceTets(data.mesh, object, scene.lights);
      out["error"] = referenceErrors(*ref, run, compare, cameras, bounds, width, height, tetAccel->meanEdge(),
                                     std::max(1e-30, double(range.max - range.min)), valueErrors, refCache);
    } else {
      auto ref = makeReferenceObject(DataSet{volume, nullptr, nullptr}, object, scene.lights, labelVolume);
      out["error"] = referenceErrors(*ref, run, compare, cameras, bounds, width, height, volume->minCellSize(),
                                     std::max(1e-30, range.max - range.min), valueErrors, refCache);
    }
    const std::vector<const ObjectRenderer*> fullObjects{fullRenderer ? fullRenderer.get() : renderer.get()};
    if (how.options.screenInterpolation > 0 || how.scale > 1 || fullRenderer)
      out["error_vs_full"] = worstErrors([&](const Camera& cam) { return renderFrame(fullObjects, cam); }, run, compare,
                                         cameras, bounds, width, height,
                                         mesh ? tetAccel->meanEdge() : volume->minCellSize(),
                                         std::max(1e-30, double(range.max - range.min)), valueErrors, "full_ms_per_frame");
  }

  if (mesh && args.has("deform")) {
    auto moved = std::make_shared<TetMesh>(*data.mesh);
    moved->points = twisted(data.mesh->points, data.mesh->bounds());
    std::vector<double> updates;
    for (int k = 0; k < 3; ++k) {  // there and back, then there: the median of three updates
      updates.push_back(tetAccel->deform(*data.mesh, k % 2 == 0 ? moved->points : data.mesh->points));
    }
    auto deformedRenderer = makeTetRenderer(moved, object, scene.lights, tetAccel);
    const OrbitRun drun = runOrbit({deformedRenderer.get()}, cameras, deformedRenderer->worldBounds(), width, height, {});
    nlohmann::json d;
    d["update_s"] = median(updates);
    d["update_ns_per_tet"] = 1e9 * median(updates) / double(std::max<size_t>(1, data.mesh->tets.size()));
    putTimes(d, drun, frames);
    d["slowdown"] = run.totalMs > 0.0 ? drun.totalMs / run.totalMs : 0.0;
    d["rebuild_s"] = buildS;
    if (isSemiTransparent(object.mode)) {
      d["lost_rays"] = drun.lostRays;
      d["concave_exits"] = drun.concaveExits;
    }
    out["deform"] = d;
  }

  if (args.has("json")) {
    std::printf("%s\n", out.dump().c_str());
  } else {
    if (mesh)
      std::printf("%s  %s  %zu tets, %zu points\n", out["renderer"].get<std::string>().c_str(),
                  data.mesh->source.c_str(), data.mesh->tets.size(), data.mesh->points.size());
    else
      std::printf("%s  %s  %lld x %lld x %lld %s\n", out["renderer"].get<std::string>().c_str(),
                  volume->source.c_str(), (long long)volume->dims[0], (long long)volume->dims[1],
                  (long long)volume->dims[2], out["type"].get<std::string>().c_str());
    std::printf("%d frames %dx%d, %d threads: %.2f fps, median %.2f ms/frame (min %.2f, max %.2f), %.2f Mrays/s\n",
                frames, width, height, usedThreads, out["fps"].get<double>(), out["ms_per_frame_median"].get<double>(),
                out["ms_per_frame_min"].get<double>(), out["ms_per_frame_max"].get<double>(),
                out["mrays_per_s"].get<double>());
    std::printf("build %.3f s; data %s, accel %s (%.2fx)\n", buildS, formatBytes(dataBytes).c_str(),
                formatBytes(accelBytes).c_str(), out["accel_to_data"].get<double>());
    if (!mesh)
      for (const auto& t : out["trees"])
        std::printf("  tree %s: %.3f s, %.0f M voxels/s\n", t["name"].get<std::string>().c_str(),
                    t["build_s"].get<double>(), t["voxels_per_s"].get<double>() / 1e6);
    if (mesh)
      std::printf("bytes per tet: accel %.1f, rendering %.1f, total %.1f\n", out["accel_bytes_per_tet"].get<double>(),
                  out["render_bytes_per_tet"].get<double>(), out["total_bytes_per_tet"].get<double>());
    if (how.options.screenInterpolation > 0 || how.scale > 1)
      std::printf("rays per frame %.0f (%dx%d pixels)%s\n", out["rays_per_frame"].get<double>(), width, height,
                  how.options.screenInterpolation > 0
                      ? (", interpolated pixels per frame " +
                         std::to_string(std::llround(out["interpolated_pixels_per_frame"].get<double>())))
                            .c_str()
                      : "");
    if (out.contains("error_vs_full")) std::printf("error vs full render: %s\n", out["error_vs_full"].dump().c_str());
    if (out.contains("lost_rays"))
      std::printf("lost rays: %llu (and %llu real exits at concave edges)\n",
                  (unsigned long long)out["lost_rays"].get<uint64_t>(),
                  (unsigned long long)out["concave_exits"].get<uint64_t>());
    if (out.contains("deform")) std::printf("deform: %s\n", out["deform"].dump().c_str());
    if (out.contains("error")) std::printf("error: %s\n", out["error"].dump().c_str());
    std::printf("cpu: %s, kernels %s\n", out["cpu"].get<std::string>().c_str(), out["isa"].get<std::string>().c_str());
  }
  return 0;
}

}  // namespace rs
