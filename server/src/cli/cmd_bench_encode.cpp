// raystream bench-encode: tile encodings against the error they cause.
//
// Renders frames of a scene along the thesis orbit, then for every colour and depth
// encoding measures encode time on one core, bytes per frame, and the error after
// decoding: colour PSNR, depth error (in cells), and the pixels a depth merge gets wrong
// (against 16 planes of local geometry across the frame's depth range: the server pixel is
// in front of a plane after decoding but not before, or the other way round), and the same
// against local surfaces just in front of and just behind the server's surface (1/1024, 1/256
// and 1/64 of a cell along the ray): where quantization decides which one is seen.
#include <algorithm>
#include <cmath>
#include <cstdio>

#include <nlohmann/json.hpp>
#include <tbb/global_control.h>

#include "cli/commands.h"
#include "encode/tile_codec.h"
#include "render/frame_renderer.h"
#include "render/scene_builder.h"
#include "render/scene_json.h"
#include "util/args.h"
#include "util/error.h"

namespace rs {
namespace {

struct Setting {
  std::string name;
  StreamSettings s;
};

// Local surfaces this far (cells along the ray) in front of and behind each server pixel.
constexpr double kNearOffsets[] = {1.0 / 1024.0, 1.0 / 256.0, 1.0 / 64.0};
constexpr const char* kNearNames[] = {"1/1024", "1/256", "1/64"};

struct Result {
  double encodeMs = 0, bytes = 0, psnr = 99, depthErrMax = 0, depthErrP99 = 0, wrongMerge = 0, hitMismatch = 0;
  double wrongNear[3] = {0, 0, 0};
};

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace

int runBenchEncode(int argc, char** argv) {
  ArgParser args("raystream bench-encode", "raystream bench-encode [--scene S.json] [--size WxH] [--frames N] [--json]",
                 "Encode time (one core), bytes per frame and decoding error of every tile encoding, on frames\n"
                 "of a scene along the thesis orbit (default: configs/scenes/default.json, 512x512, 10 frames).");
  args.option("scene", "S.json", "scene file (default configs/scenes/default.json)");
  args.option("size", "WxH", "frame size (default 512x512)");
  args.option("frames", "N", "frames of the orbit (default 10)");
  args.option("tile", "N", "tile size (default 64)");
  args.option("jpeg-qualities", "Q,Q,...", "JPEG qualities to measure (default 50,75,85,95)");
  args.flag("json", "print one JSON object");
  if (!args.parse(argc, argv)) return 0;
  int w = 512, h = 512;
  args.getSize("size", w, h);
  const int frames = args.getInt("frames", 10, 1, 1000);
  const int tile = args.getInt("tile", 64, 8, 1024);
  SceneDesc desc = loadSceneFile(args.get("scene", "configs/scenes/default.json"));

  DataCache cache;
  AccelCache accel;
  BuiltScene scene = loadScene(desc, cache);
  makeRenderers(scene, accel);
  const double cell = scene.depthUnit();
  const std::vector<CameraDesc> cams = orbitCameras(desc.camera, Vec3d(1, 1, 0), frames);
  std::vector<Frame> rendered;
  std::vector<Camera> cameras;
  for (const CameraDesc& c : cams) {
    cameras.push_back(resolveCamera(c, scene.bounds, w, h));
    rendered.push_back(renderFrame(scene.objects(), cameras.back()));
  }

  std::vector<Setting> settings;
  const auto add = [&](std::string name, ColorEncoding c, int q, DepthEncoding d, Compression z) {
    Setting s{std::move(name), {}};
    s.s.tileSize = tile;
    s.s.color = c;
    s.s.jpegQuality = q;
    s.s.depth = d;
    s.s.depthCompression = z;
    settings.push_back(s);
  };
  add("jpeg85 + u16 deflate (default)", ColorEncoding::kJpeg, 85, DepthEncoding::kUint16, Compression::kDeflate);
  for (const int64_t q : args.getIntList("jpeg-qualities", "50,75,85,95", 1, 100))
    add("jpeg" + std::to_string(q), ColorEncoding::kJpeg, int(q), DepthEncoding::kNone, Compression::kNone);
  add("png", ColorEncoding::kPng, 0, DepthEncoding::kNone, Compression::kNone);
  add("raw", ColorEncoding::kRaw, 0, DepthEncoding::kNone, Compression::kNone);
  for (DepthEncoding d : {DepthEncoding::kUint16, DepthEncoding::kUint24, DepthEncoding::kFloat32})
    for (Compression z : {Compression::kDeflate, Compression::kZstd, Compression::kNone})
      add(std::string("depth ") + depthEncodingName(d) + " " + compressionName(z), ColorEncoding::kNone, 0, d, z);

  nlohmann::json out = nlohmann::json::array();
  tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);  // encode on one core
  for (const Setting& st : settings) {
    std::vector<double> ms;
    Result r;
    double sq = 0, n = 0;
    std::vector<double> depthErr;
    uint64_t wrong = 0, tests = 0, mismatch = 0, wrongNear[3] = {0, 0, 0}, nearTests = 0;
    for (size_t f = 0; f < rendered.size(); ++f) {
      const Frame& src = rendered[f];
      EncodedFrame e;
      for (int rep = 0; rep < 3; ++rep) {
        e = encodeFrame(src, st.s, 1, 1, 1, nullptr);
        ms.push_back(e.encodeMs);
      }
      r.bytes += double(e.bytes) / double(rendered.size());
      Frame dec;
      dec.resize(src.width, src.height);
      for (const auto& m : e.tiles) applyTile(decodeTile(m.data(), m.size()), dec);
      float lo = kInfF, hi = -kInfF;
      for (float d : src.depth)
        if (d < kInfF) lo = std::min(lo, d), hi = std::max(hi, d);
      for (int y = 0; y < src.height; ++y)
        for (int x = 0; x < src.width; ++x) {
          const size_t i = size_t(y) * size_t(src.width) + size_t(x);
          if (st.s.color != ColorEncoding::kNone)
            for (int c = 0; c < 3; ++c) {
              const double d = double(dec.rgba[i * 4 + size_t(c)]) - src.rgba[i * 4 + size_t(c)];
              sq += d * d;
              n += 1;
            }
          if (st.s.depth == DepthEncoding::kNone) continue;
          const bool a = src.depth[i] < kInfF, b = dec.depth[i] < kInfF;
          mismatch += a != b;
          const double perCell = glm::length(cameras[f].ray(x, y).dir) / cell;  // cells per unit of depth
          if (a && b) depthErr.push_back(std::abs(double(dec.depth[i]) - src.depth[i]) * perCell);
          if (a) {  // local surfaces just in front of and behind the server's
            for (int k = 0; k < 3; ++k)
              for (const double side : {-1.0, 1.0}) {
                const double local = double(src.depth[i]) + side * kNearOffsets[k] / perCell;
                wrongNear[k] += (double(src.depth[i]) < local) != (double(dec.depth[i]) < local);
              }
            nearTests += 2;
          }
          for (int p = 0; p < 16; ++p) {  // local geometry: planes across the depth range
            const float plane = lo + (hi - lo) * (float(p) + 0.5f) / 16.0f;
            wrong += (src.depth[i] < plane) != (dec.depth[i] < plane);
            ++tests;
          }
        }
    }
    r.encodeMs = median(ms);
    if (n > 0) {
      const double mse = sq / n;
      r.psnr = mse > 0 ? 10 * std::log10(255.0 * 255.0 / mse) : 99.0;
    }
    if (!depthErr.empty()) {
      std::sort(depthErr.begin(), depthErr.end());
      r.depthErrMax = depthErr.back();
      r.depthErrP99 = depthErr[size_t(0.99 * double(depthErr.size() - 1))];
    }
    r.wrongMerge = tests ? double(wrong) / double(tests) : 0.0;
    for (int k = 0; k < 3; ++k) r.wrongNear[k] = nearTests ? double(wrongNear[k]) / double(nearTests) : 0.0;
    r.hitMismatch = double(mismatch) / double(rendered.size() * size_t(w) * size_t(h));
    nlohmann::json j = {{"encoding", st.name}, {"encode_ms", r.encodeMs}, {"bytes_per_frame", r.bytes}};
    if (st.s.color != ColorEncoding::kNone) j["psnr_db"] = r.psnr;
    if (st.s.depth != DepthEncoding::kNone) {
      j["depth_err_p99_cells"] = r.depthErrP99;
      j["depth_err_max_cells"] = r.depthErrMax;
      j["wrong_merge_frac"] = r.wrongMerge;
      nlohmann::json near;
      for (int k = 0; k < 3; ++k) near[kNearNames[k]] = r.wrongNear[k];
      j["wrong_merge_near_frac"] = near;
      j["hit_mismatch_frac"] = r.hitMismatch;
    }
    out.push_back(j);
  }
  if (args.has("json")) {
    std::printf("%s\n", nlohmann::json{{"size", {w, h}}, {"frames", frames}, {"tile", tile}, {"results", out}}.dump().c_str());
    return 0;
  }
  std::printf("| encoding | encode ms / frame (1 core) | kB / frame | colour PSNR dB | depth err p99 / max (cells) | wrong after "
              "merge | wrong merge, surface 1/1024, 1/256, 1/64 cell away |\n");
  std::printf("| --- | --- | --- | --- | --- | --- | --- |\n");
  for (const auto& j : out) {
    std::string near;
    if (j.contains("wrong_merge_near_frac"))
      for (int k = 0; k < 3; ++k) {
        char buf[32];
        std::snprintf(buf, sizeof buf, "%s%.3g %%", k ? ", " : "", 100.0 * j["wrong_merge_near_frac"][kNearNames[k]].get<double>());
        near += buf;
      }
    std::printf("| %s | %.2f | %.1f | %s | %s | %s | %s |\n", j["encoding"].get<std::string>().c_str(),
                j["encode_ms"].get<double>(), j["bytes_per_frame"].get<double>() / 1000.0,
                j.contains("psnr_db") ? std::to_string(j["psnr_db"].get<double>()).substr(0, 5).c_str() : "",
                j.contains("depth_err_p99_cells")
                    ? (std::to_string(j["depth_err_p99_cells"].get<double>()).substr(0, 8) + " / " +
                       std::to_string(j["depth_err_max_cells"].get<double>()).substr(0, 8)).c_str()
                    : "",
                j.contains("wrong_merge_frac") ? (std::to_string(100 * j["wrong_merge_frac"].get<double>()).substr(0, 7) + " %").c_str()
                                                : "",
                near.c_str());
  }
  return 0;
}

}  // namespace rs
