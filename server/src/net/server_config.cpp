#include "net/server_config.h"

#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "util/error.h"
#include "util/json_reader.h"

namespace rs {

bool ServerConfig::authIsRequired() const {
  if (authRequired == "always") return true;
  if (authRequired == "never") return false;
  return !(bind == "127.0.0.1" || bind == "localhost" || bind == "::1");
}

ServerConfig parseServerConfig(const std::string& text, const std::string& what) {
  nlohmann::json root;
  try {
    checkJsonNesting(text);
    root = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {  // syntax, and numbers beyond double
    throw errorf(what, " is not valid JSON: ", e.what());
  } catch (const Error& e) {
    throw errorf(what, ": ", e.what());
  }
  ServerConfig c;
  try {
    JsonObject j(root, "");
    c.port = int(j.optInteger("port", 0, 65535).value_or(c.port));
    c.bind = j.optString("bind").value_or(c.bind);
    c.dataRoot = j.optString("data_root").value_or(c.dataRoot);
    c.webRoot = j.optString("web_root").value_or(c.webRoot);
    c.scenesDir = j.optString("scenes_dir").value_or(c.scenesDir);
    c.colormapsDir = j.optString("colormaps_dir").value_or(c.colormapsDir);
    c.threads = int(j.optInteger("threads", 0, 1024).value_or(0));
    c.memoryBudget = uint64_t(j.optInteger("memory_budget_mb", 0, int64_t(1) << 30).value_or(0)) << 20;
    c.brickCacheBytes = uint64_t(j.optInteger("brick_cache_mb", 0, int64_t(1) << 30).value_or(0)) << 20;
    c.allowGenerators = j.optBool("allow_generators").value_or(true);
    if (auto a = j.optString("auth_required")) {
      if (*a != "auto" && *a != "always" && *a != "never") j.fail("auth_required", "must be auto, always or never");
      c.authRequired = *a;
    }
    if (j.has("tokens")) {
      for (JsonObject& t : j.objects("tokens", 1000)) {
        TokenGrant g;
        g.token = t.string("token", 256);
        if (g.token.size() < 8) t.fail("token", "must have at least 8 characters");
        const nlohmann::json& ds = t.raw("datasets");
        if (!ds.is_array()) t.fail("datasets", "expected an array of strings");
        for (const auto& d : ds) {
          if (!d.is_string()) t.fail("datasets", "expected an array of strings");
          g.datasets.push_back(d.get<std::string>());
        }
        t.finish();
        c.tokens.push_back(std::move(g));
      }
    }
    if (j.has("origins")) {
      const nlohmann::json& o = j.raw("origins");
      if (!o.is_array()) j.fail("origins", "expected an array of strings");
      for (const auto& s : o) {
        if (!s.is_string()) j.fail("origins", "expected an array of strings");
        c.origins.push_back(s.get<std::string>());
      }
    }
    if (auto l = j.optObject("limits")) {
      c.limits.maxSessions = int(l->optInteger("max_sessions", 1, 100000).value_or(c.limits.maxSessions));
      c.limits.maxMessageBytes = uint64_t(l->optInteger("max_message_bytes", 1024, 1 << 30).value_or(int64_t(c.limits.maxMessageBytes)));
      c.limits.maxWidth = int(l->optInteger("max_width", 1, 16384).value_or(c.limits.maxWidth));
      c.limits.maxHeight = int(l->optInteger("max_height", 1, 16384).value_or(c.limits.maxHeight));
      c.limits.maxFps = l->optNumber("max_fps", 0.1, 1000).value_or(c.limits.maxFps);
      c.limits.maxPathFrames = int(l->optInteger("max_path_frames", 1, 1000000).value_or(c.limits.maxPathFrames));
      c.limits.maxObjects = int(l->optInteger("max_objects", 1, 16).value_or(c.limits.maxObjects));
      l->finish();
    }
    if (auto t = j.optObject("tls")) {
      c.tls.cert = t->string("cert", 4096);
      c.tls.key = t->string("key", 4096);
      t->finish();
    }
    if (auto s = j.optObject("stream")) {
      c.stream.tileSize = int(s->optInteger("tile_size", 8, 1024).value_or(c.stream.tileSize));
      if (auto v = s->optString("color"); v && !parseColorEncoding(*v, c.stream.color))
        s->fail("color", "'" + *v + "' is not one of jpeg, png, raw, none");
      c.stream.jpegQuality = int(s->optInteger("jpeg_quality", 1, 100).value_or(c.stream.jpegQuality));
      if (auto v = s->optString("depth"); v && !parseDepthEncoding(*v, c.stream.depth))
        s->fail("depth", "'" + *v + "' is not one of u16, u24, f32, none");
      if (auto v = s->optString("depth_compression"); v && !parseCompression(*v, c.stream.depthCompression))
        s->fail("depth_compression", "'" + *v + "' is not one of deflate, zstd, none");
      if (const char* why = streamSettingsProblem(c.stream)) s->fail("depth", why);
      c.progressive = s->optBool("progressive").value_or(c.progressive);
      c.screenInterpolation = int(s->optInteger("screen_interpolation", 0, 255).value_or(c.screenInterpolation));
      c.refineAfterMs = s->optNumber("refine_after_ms", 0, 60000).value_or(c.refineAfterMs);
      c.budget.targetFps = s->optNumber("target_fps", 0, 1000).value_or(c.budget.targetFps);
      c.budget.maxError = s->optNumber("max_error", 0, 1).value_or(c.budget.maxError);
      s->finish();
    }
    j.finish();
  } catch (const Error& e) {
    throw errorf(what, ": ", e.what());
  }
  return c;
}

ServerConfig loadServerConfig(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw errorf("cannot open server config '", path, "'");
  std::stringstream s;
  s << in.rdbuf();
  return parseServerConfig(s.str(), "server config '" + path + "'");
}

}  // namespace rs
