#include "net/requests.h"

#include <cmath>

#include "data/summary.h"
#include "math/camera.h"
#include "net/data_access.h"
#include "render/frame_renderer.h"
#include "render/scene_json.h"
#include "util/format.h"
#include "util/json_reader.h"
#include "util/version.h"

namespace rs {
namespace {

using nlohmann::json;
using Limits = ServerConfig::Limits;

HelloRequest parseHello(JsonObject& j) {
  const int64_t protocol = j.integer("protocol", 0, 1000);
  if (protocol != kProtocolVersion)
    throw ProtocolError("unsupported_protocol",
                        "protocol " + std::to_string(protocol) + " is not supported; this server speaks " +
                            std::to_string(kProtocolVersion),
                        "protocol");
  HelloRequest r;
  r.token = j.optString("token", 256);
  j.optString("client", 256);
  return r;
}

PingRequest parsePing(JsonObject& j) {
  PingRequest r;
  if (j.has("t")) r.t = j.number("t", -1e300, 1e300);
  return r;
}

// The viewport of open, set_camera and render_path: two integers within the limits.
std::array<int, 2> parseViewport(JsonObject& j, const Limits& limits) {
  const std::vector<double> v = j.numbers("viewport", 2, 2, 1, 16384);
  if (v[0] != std::floor(v[0]) || v[1] != std::floor(v[1]))
    throw ProtocolError("invalid_field", "viewport: width and height must be integers", "viewport");
  if (v[0] > limits.maxWidth || v[1] > limits.maxHeight)
    throw ProtocolError("limit",
                        "viewport: " + formatNumber(v[0]) + "x" + formatNumber(v[1]) + " exceeds the limit of " +
                            std::to_string(limits.maxWidth) + "x" + std::to_string(limits.maxHeight),
                        "viewport");
  return {int(v[0]), int(v[1])};
}

// Errors inside a nested document keep their path below the message's key.
template <class F>
auto nested(const char* key, F&& parse) {
  try {
    return parse();
  } catch (const FieldError& e) {
    throw ProtocolError("invalid_field", std::string(key) + "." + e.what(), std::string(key) + "." + e.field());
  } catch (const ProtocolError&) {
    throw;
  } catch (const Error& e) {
    throw ProtocolError("invalid_field", std::string(key) + ": " + e.what(), key);
  }
}

OpenRequest parseOpen(JsonObject& j, const Limits& limits) {
  OpenRequest r;
  if (j.has("viewport")) r.viewport = parseViewport(j, limits);
  const json& scene = j.raw("scene");
  if (scene.is_string()) {
    r.sceneName = scene.get<std::string>();
  } else if (scene.is_object()) {
    r.scene = nested("scene", [&] { return parseScene(scene, ""); });
    if (int(r.scene.objects.size()) > limits.maxObjects)
      throw ProtocolError("limit", "scene.objects: more objects than the server allows", "scene.objects");
  } else {
    throw ProtocolError("invalid_field", "scene: expected a scene name or a scene object", "scene");
  }
  return r;
}

CameraRequest parseCamera(JsonObject& j, const Limits& limits) {
  CameraRequest c;
  c.seq = uint32_t(j.integer("seq", 0, 0xffffffffll));
  const auto mv = j.optMat4("modelview");
  const auto pr = j.optMat4("projection");
  if (!mv) throw ProtocolError("invalid_field", "modelview: is required", "modelview");
  if (!pr) throw ProtocolError("invalid_field", "projection: is required", "projection");
  const std::array<int, 2> v = parseViewport(j, limits);
  c.modelview = *mv;
  c.projection = *pr;
  c.width = v[0];
  c.height = v[1];
  try {
    Camera::fromMatrices(c.modelview, c.projection, c.width, c.height);  // validation only
  } catch (const CameraError& e) {
    throw ProtocolError("invalid_camera", e.what(), e.field());
  }
  c.at = Clock::now();
  return c;
}

ParamsRequest parseParams(JsonObject& j, const json& message) {
  ParamsRequest r;
  r.object = int(j.optInteger("object", 0, kMaxObjects - 1).value_or(0));
  r.params = message;
  r.params.erase("type");
  r.params.erase("object");
  // Checked on a copy now so the client hears about a bad field at once; the session's
  // worker applies it to the scene in order.
  ObjectDesc probe;
  JsonObject p(r.params, "");
  applyObjectParams(probe, p);
  p.finish();
  for (auto it = r.params.begin(); it != r.params.end(); ++it) j.has(it.key());
  return r;
}

LightsRequest parseLights(JsonObject& j) {
  LightsRequest r;
  for (JsonObject& l : j.objects("lights", 8)) parseLight(l);  // checked now: the client hears at once
  r.lights = j.raw("lights");
  return r;
}

StreamRequest parseStream(JsonObject& j) {
  StreamRequest r;
  const auto tile = j.optInteger("tile_size", 8, 1024);
  if (tile) r.tileSize = int(*tile);
  if (auto v = j.optString("color")) {
    ColorEncoding e;
    if (!parseColorEncoding(*v, e))
      throw ProtocolError("invalid_field", "color: '" + *v + "' is not one of jpeg, png, raw, none", "color");
    r.color = e;
  }
  if (auto v = j.optInteger("jpeg_quality", 1, 100)) r.jpegQuality = int(*v);
  if (auto v = j.optString("depth")) {
    DepthEncoding e;
    if (!parseDepthEncoding(*v, e))
      throw ProtocolError("invalid_field", "depth: '" + *v + "' is not one of u16, u24, f32, none", "depth");
    r.depth = e;
  }
  if (auto v = j.optString("depth_compression")) {
    Compression c;
    if (!parseCompression(*v, c))
      throw ProtocolError("invalid_field", "depth_compression: '" + *v + "' is not one of deflate, zstd, none",
                          "depth_compression");
    r.depthCompression = c;
  }
  r.progressive = j.optBool("progressive");
  if (auto v = j.optInteger("screen_interpolation", 0, 255)) r.screenInterpolation = int(*v);
  r.targetFps = j.optNumber("target_fps", 0, 1000);
  r.maxError = j.optNumber("max_error", 0, 1);
  return r;
}

// A request's "id": a string (up to 128 characters) or an integer, echoed in the answer.
json parseId(JsonObject& j) {
  const json& id = j.raw("id");
  if (!id.is_string() && !id.is_number_integer())
    throw ProtocolError("invalid_field", "id: expected a string or an integer", "id");
  if (id.is_string() && id.get<std::string>().size() > 128)
    throw ProtocolError("invalid_field", "id: longer than 128 characters", "id");
  return id;
}

PathRequest parsePath(JsonObject& j, const Limits& limits) {
  PathRequest r;
  r.id = parseId(j);
  const std::vector<double> v = j.numbers("viewport", 2, 2, 1, 16384);
  if (v[0] > limits.maxWidth || v[1] > limits.maxHeight)
    throw ProtocolError("limit", "viewport: exceeds the server's limit", "viewport");
  r.width = int(v[0]);
  r.height = int(v[1]);
  const json& path = j.raw("path");  // (missing: the message's own field)
  r.cameras = nested("path", [&] { return parseCameraPath(path).cameras; });
  if (int(r.cameras.size()) > limits.maxPathFrames)
    throw ProtocolError("limit", "path: " + std::to_string(r.cameras.size()) + " frames exceed the limit of " +
                                     std::to_string(limits.maxPathFrames), "path");
  r.started = Clock::now();
  return r;
}

SummaryRequest parseSummary(JsonObject& j) {
  SummaryRequest r;
  r.object = int(j.optInteger("object", 0, kMaxObjects - 1).value_or(0));
  r.preview = int(j.optInteger("preview", 0, kMaxPreview).value_or(64));
  if (r.preview == 1) throw ProtocolError("invalid_field", "preview: 0 (none) or 2..128", "preview");
  return r;
}

PlayRequest parsePlay(JsonObject& j) {
  PlayRequest r;
  r.object = int(j.optInteger("object", 0, kMaxObjects - 1).value_or(0));
  r.rate = j.number("rate", 0.0, 1000.0);
  r.loop = j.optBool("loop").value_or(true);
  r.skip = j.optBool("skip").value_or(true);
  if (auto v = j.optInteger("from", 0, 1000000)) r.from = int(*v);
  if (auto v = j.optInteger("to", 0, 1000000)) r.to = int(*v);
  if (r.from && r.to && *r.from > *r.to) throw ProtocolError("invalid_field", "from: after 'to'", "from");
  return r;
}

TraceRequest parseTrace(JsonObject& j) {
  TraceRequest r;
  if (j.has("id")) r.id = parseId(j);
  r.object = int(j.optInteger("object", 0, kMaxObjects - 1).value_or(0));
  r.vector = j.string("vector", 256);
  if (r.vector.empty()) throw ProtocolError("invalid_field", "vector: empty (a vector array's name or three field names)", "vector");
  JsonObject seeds = j.object("seeds");
  if (seeds.has("points")) {
    if (seeds.has("box") || seeds.has("count"))
      throw ProtocolError("invalid_field", "seeds: either points, or count (and box)", "seeds.points");
    const std::vector<double> v = seeds.numbers("points", 3, size_t(3) * TraceRequest::kMaxTracers);
    if (v.size() % 3 != 0) throw ProtocolError("invalid_field", "seeds.points: x, y, z per seed (a multiple of 3 numbers)", "seeds.points");
    for (size_t i = 0; i < v.size(); i += 3) r.points.push_back(Vec3d(v[i], v[i + 1], v[i + 2]));
  } else {
    r.count = int(seeds.integer("count", 1, TraceRequest::kMaxTracers));
    if (auto b = seeds.optObject("box")) {
      const auto lo = b->numbers("min", 3, 3), hi = b->numbers("max", 3, 3);
      b->finish();
      for (int a = 0; a < 3; ++a)
        if (!(lo[size_t(a)] <= hi[size_t(a)]))
          throw ProtocolError("invalid_field", "seeds.box: min must not exceed max", "seeds.box.min");
      r.box = Box3d{Vec3d(lo[0], lo[1], lo[2]), Vec3d(hi[0], hi[1], hi[2])};
    }
    r.randomSeed = int(seeds.optInteger("random_seed", 0, 1 << 30).value_or(1));
    if (auto p = seeds.optObject("plane")) {
      const auto o = p->optVec3("origin", -1e30, 1e30), n = p->optVec3("normal", -1e30, 1e30);
      if (!o) throw ProtocolError("invalid_field", "seeds.plane.origin: a point [x, y, z] is required", "seeds.plane.origin");
      if (!n || glm::length(*n) == 0.0)
        throw ProtocolError("invalid_field", "seeds.plane.normal: a non-zero vector [x, y, z] is required", "seeds.plane.normal");
      p->finish();
      r.plane = std::pair{*o, *n};
    }
    if (seeds.has("largest")) {
      r.largest = seeds.string("largest", 256);
      if (r.plane) throw ProtocolError("invalid_field", "seeds: either plane or largest", "seeds.largest");
    }
  }
  seeds.finish();
  r.options.steps = int(j.optInteger("steps", 0, 100000).value_or(200));
  r.options.stepCells = j.optNumber("step_cells", 1e-3, 64.0).value_or(0.25);
  r.options.startTime = j.optNumber("time", 0.0, 1e9).value_or(0.0);
  r.options.stepTime = j.optNumber("step_time", 1e-9, 1e9).value_or(1.0);
  r.options.keepEvery = int(j.optInteger("keep_every", 1, 100000).value_or(1));
  const int64_t tracers = r.points.empty() ? r.count : int64_t(r.points.size());
  const int64_t points = tracers * (int64_t(r.options.steps) / r.options.keepEvery + 2);
  if (points > TraceRequest::kMaxPoints)
    throw ProtocolError("limit", "trace: " + std::to_string(tracers) + " tracers x " + std::to_string(r.options.steps) +
                                     " steps keep up to " + std::to_string(points) + " points, more than " +
                                     std::to_string(TraceRequest::kMaxPoints) + " (fewer tracers or steps, or keep_every)",
                        "seeds");
  return r;
}

ParticlesRequest parseParticles(JsonObject& j) {
  ParticlesRequest r;
  if (j.has("id")) r.id = parseId(j);
  r.set = int(j.optInteger("set", 0, ParticleDesc::kMaxSets - 1).value_or(0));
  if (j.has("steps")) {
    const std::vector<double> v = j.numbers("steps", 1, ParticlesRequest::kMaxSteps, 0, PointSet::kMaxSteps - 1);
    r.steps.clear();
    for (double x : v) {
      if (x != std::floor(x)) throw ProtocolError("invalid_field", "steps: step indices are integers", "steps");
      r.steps.push_back(int(x));
    }
  }
  r.colorBy = j.optString("color_by", 256);
  r.maxCount = uint32_t(j.optInteger("max_count", 0, PointSet::kMaxCount).value_or(0));
  const std::string enc = j.optString("encoding", 16).value_or("uint16");
  if (enc != "uint16" && enc != "float32")
    throw ProtocolError("invalid_field", "encoding: '" + enc + "' is not one of uint16, float32", "encoding");
  r.float32 = enc == "float32";
  r.positions = j.optBool("positions").value_or(true);
  if (!r.positions && r.colorBy && r.colorBy->empty())
    throw ProtocolError("invalid_field", "positions: false needs values (a color_by)", "positions");
  return r;
}

PickRequest parsePick(JsonObject& j, const Limits& limits) {
  PickRequest r;
  if (j.has("id")) r.id = parseId(j);
  r.x = j.number("x", 0.0, 1e6);
  r.y = j.number("y", 0.0, 1e6);
  const bool any = j.has("modelview") || j.has("projection") || j.has("viewport");
  if (any) {
    r.modelview = j.optMat4("modelview");
    r.projection = j.optMat4("projection");
    if (!r.modelview) throw ProtocolError("invalid_field", "modelview: is required with projection and viewport", "modelview");
    if (!r.projection) throw ProtocolError("invalid_field", "projection: is required with modelview and viewport", "projection");
    if (!j.has("viewport")) throw ProtocolError("invalid_field", "viewport: is required with modelview and projection", "viewport");
    const std::array<int, 2> v = parseViewport(j, limits);
    r.width = v[0];
    r.height = v[1];
    try {
      Camera::fromMatrices(*r.modelview, *r.projection, r.width, r.height);
    } catch (const CameraError& e) {
      throw ProtocolError("invalid_camera", e.what(), e.field());
    }
  }
  return r;
}

SliceRequest parseSlice(JsonObject& j, const Limits& limits) {
  SliceRequest r;
  if (j.has("id")) r.id = parseId(j);
  r.object = int(j.optInteger("object", 0, kMaxObjects - 1).value_or(0));
  JsonObject plane = j.object("plane");
  r.plane = parseSlicePlane(plane);
  const std::array<int, 2> v = parseViewport(j, limits);
  r.width = v[0];
  r.height = v[1];
  if (j.has("rect")) {
    const std::vector<double> q = j.numbers("rect", 4, 4, -1e15, 1e15);
    if (!(q[2] > q[0]) || !(q[3] > q[1]))
      throw ProtocolError("invalid_field", "rect: needs s0 < s1 and t0 < t1 ([s0, t0, s1, t1])", "rect");
    r.rect = std::array<double, 4>{q[0], q[1], q[2], q[3]};
  }
  r.up = j.optVec3("up", -1e15, 1e15);
  if (r.up && !(glm::length(*r.up) > 0.0)) throw ProtocolError("invalid_field", "up: must not be the zero vector", "up");
  if (auto t = j.optInteger("time", 0, 1000000)) r.time = int(*t);
  r.values = j.optBool("values").value_or(true);
  return r;
}

Request parseBody(const std::string& type, JsonObject& j, const json& message, const Limits& limits) {
  if (type == "hello") return parseHello(j);
  if (type == "ping") return parsePing(j);
  if (type == "open") return parseOpen(j, limits);
  if (type == "set_camera") return parseCamera(j, limits);
  if (type == "set_params") return parseParams(j, message);
  if (type == "set_stream") return parseStream(j);
  if (type == "request_frame") return FrameRequest{j.optBool("all").value_or(false)};
  if (type == "render_path") return parsePath(j, limits);
  if (type == "get_summary") return parseSummary(j);
  if (type == "play") return parsePlay(j);
  if (type == "get_stats") return StatsRequest{};
  if (type == "trace") return parseTrace(j);
  if (type == "get_particles") return parseParticles(j);
  if (type == "pick") return parsePick(j, limits);
  if (type == "get_slice") return parseSlice(j, limits);
  if (type == "set_lights") return parseLights(j);
  throw ProtocolError("unknown_type",
                      "type: '" + type +
                          "' is not one of hello, open, set_camera, set_params, set_stream, request_frame, "
                          "render_path, get_summary, play, get_stats, trace, get_particles, pick, get_slice, set_lights, ping",
                      "type");
}

}  // namespace

std::string parseRequestType(const json& message) {
  JsonObject j(message, "");
  return j.string("type", 64);
}

Request parseRequest(const json& message, const Limits& limits) {
  JsonObject j(message, "");
  const std::string type = j.string("type", 64);
  Request r = parseBody(type, j, message, limits);
  j.finish();  // unknown keys
  return r;
}

StreamState applyStream(StreamState s, const StreamRequest& r) {
  StreamSettings& st = s.stream;
  st.tileSize = r.tileSize.value_or(st.tileSize);
  st.color = r.color.value_or(st.color);
  st.jpegQuality = r.jpegQuality.value_or(st.jpegQuality);
  st.depth = r.depth.value_or(st.depth);
  st.depthCompression = r.depthCompression.value_or(st.depthCompression);
  if (const char* why = streamSettingsProblem(st)) {
    const std::string field = r.depth ? "depth" : "color";
    throw ProtocolError("invalid_field", field + ": " + why, field);
  }
  s.progressive = r.progressive.value_or(s.progressive);
  s.screenInterpolation = r.screenInterpolation.value_or(s.screenInterpolation);
  s.budget.targetFps = r.targetFps.value_or(s.budget.targetFps);
  s.budget.maxError = r.maxError.value_or(s.budget.maxError);
  return s;
}

}  // namespace rs
