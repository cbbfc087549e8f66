#include "net/replies.h"

#include "accel/accel_cache.h"
#include "data/data_cache.h"
#include "net/metrics.h"
#include "render/shading/colormap.h"
#include "util/version.h"

namespace rs {

using nlohmann::json;

json matrixJson(const Mat4d& m) {
  json a = json::array();
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r) a.push_back(m[c][r]);
  return a;
}

json errorJson(const std::string& code, const std::string& message, const std::string& field,
               const std::string& request) {
  json e = {{"type", "error"}, {"code", code}, {"message", message}};
  if (!field.empty()) e["field"] = field;
  if (!request.empty()) e["request"] = request;
  return e;
}

json streamJson(const StreamState& s) {
  return {{"tile_size", s.stream.tileSize},
          {"color", colorEncodingName(s.stream.color)},
          {"jpeg_quality", s.stream.jpegQuality},
          {"depth", depthEncodingName(s.stream.depth)},
          {"depth_compression", compressionName(s.stream.depthCompression)},
          {"progressive", s.progressive},
          {"screen_interpolation", s.screenInterpolation},
          {"target_fps", s.budget.targetFps},
          {"max_error", s.budget.maxError}};
}

json welcomeJson(const ServerConfig& cfg, uint64_t session, const std::vector<std::string>& scenes,
                 const std::vector<std::string>& datasets, const StreamState& stream) {
  return {{"type", "welcome"},
          {"protocol", kProtocolVersion},
          {"server", std::string("raystream ") + kVersion},
          {"session", session},
          {"scenes", scenes},
          {"datasets", datasets},
          {"generators", cfg.allowGenerators},
          {"limits",
           {{"max_width", cfg.limits.maxWidth},
            {"max_height", cfg.limits.maxHeight},
            {"max_message_bytes", cfg.limits.maxMessageBytes},
            {"max_fps", cfg.limits.maxFps},
            {"max_path_frames", cfg.limits.maxPathFrames},
            {"max_sessions", cfg.limits.maxSessions},
            {"max_objects", cfg.limits.maxObjects}}},
          {"stream", streamJson(stream)},
          {"colormaps", colormapsJson()}};
}

json colormapsJson() {
  // The page draws colour bars and transfer functions with the server's maps: 256 samples
  // each, "rrggbb" per sample. Made once (the registry is fixed once the server serves).
  static const json maps = [] {
    json out = json::array();
    for (const std::string& n : ColorMap::names())
      if (auto m = ColorMap::preset(n)) out.push_back({{"name", n}, {"colors", m->hexSamples(256)}});
    return out;
  }();
  return maps;
}

json pongJson(std::optional<double> t) {
  json pong = {{"type", "pong"}};
  if (t) pong["t"] = *t;
  return pong;
}

json statsJson(const Metrics& m, const AccelCache& accel, const DataCache& data) {
  json structures = json::array();  // trees and pyramid levels, shared by all sessions
  for (const AccelInfo& a : accel.entries())
    structures.push_back({{"name", a.name}, {"build_seconds", a.buildSeconds}, {"bytes", a.bytes}});
  return {{"type", "stats"},
          {"structures", structures},
          {"frames_full", m.framesFull.load()},
          {"frames_coarse", m.framesCoarse.load()},
          {"bytes_sent", m.bytesSent.load()},
          {"render_ms_p50", 1000 * m.renderSeconds.quantile(0.5)},
          {"latency_ms_p50", 1000 * m.latencySeconds.quantile(0.5)},
          {"latency_ms_p95", 1000 * m.latencySeconds.quantile(0.95)},
          {"data_bytes", data.bytes()},
          {"accel_bytes", accel.bytes()}};
}

}  // namespace rs
