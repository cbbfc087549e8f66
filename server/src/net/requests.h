// Client messages (proto/protocol.md) parsed into typed requests: pure functions of the
// message and the server's limits. No locks, no session state, no I/O: the session
// (net/session.h) checks what needs its state (hello first, a scene open) and applies the
// request; tests call these directly (server/tests/net/requests_test.cpp).
//
// A bad message throws ProtocolError (its code and field as data) or FieldError (code
// invalid_field, the full path of the field: "scene.objects[0].mode", "path.keyframes[1]").
#pragma once

#include <array>
#include <chrono>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include <nlohmann/json.hpp>

#include "data/advection.h"
#include "data/point_set.h"
#include "render/scene.h"
#include "encode/tile_codec.h"
#include "net/server_config.h"
#include "render/frame_budget.h"
#include "render/scene.h"

namespace rs {

using Clock = std::chrono::steady_clock;

struct HelloRequest {  // the protocol version is checked by the parse
  std::optional<std::string> token;
};

struct PingRequest {
  std::optional<double> t;  // echoed in the pong
};

struct OpenRequest {
  std::optional<std::string> sceneName;  // a scene of the scenes folder, or else
  SceneDesc scene;                       // this inline scene (its data not yet resolved)
  std::optional<std::array<int, 2>> viewport;
};

struct CameraRequest {
  Mat4d modelview{1.0}, projection{1.0};  // validated by Camera::fromMatrices
  int width = 0, height = 0;
  uint32_t seq = 0;
  Clock::time_point at;  // when it arrived
};

struct ParamsRequest {
  int object = 0;
  nlohmann::json params;  // the object keys, checked on a copy of an object (applyObjectParams)
};

// set_lights (issue 20): the scene's lights replaced (0..8, scene schema $defs/light); the
// session's worker applies it in order with set_params and answers `lights`.
struct LightsRequest {
  nlohmann::json lights;  // checked by parseLight on a copy
};

// set_stream: only the keys given change (applyStream).
struct StreamRequest {
  std::optional<int> tileSize, jpegQuality, screenInterpolation;
  std::optional<ColorEncoding> color;
  std::optional<DepthEncoding> depth;
  std::optional<Compression> depthCompression;
  std::optional<bool> progressive;
  std::optional<double> targetFps, maxError;
};

struct FrameRequest {
  bool all = false;  // every tile again, the empty ones too
};

struct PathRequest {
  nlohmann::json id;  // a string or an integer, echoed as sent
  std::vector<CameraDesc> cameras;
  int width = 512, height = 512;
  size_t next = 0;  // the next frame to render (the session's progress)
  Clock::time_point started;
};

struct SummaryRequest {
  int object = 0;
  int preview = 64;  // 0: none, else 2..kMaxPreview points per axis
};

// Time-series playback (thesis 3.14): one object's time steps at `rate` steps per second.
struct PlayRequest {
  int object = 0;
  double rate = 0.0;  // 0: stop
  bool loop = true;
  bool skip = true;  // real time: steps are dropped when frames take longer than 1 / rate
  std::optional<int> from, to;
};

struct StatsRequest {};

// Tracers through an object's vector field (data/advection.h): answered by `traced` and one
// binary tracks message (proto/protocol.md, "Tracks").
struct TraceRequest {
  nlohmann::json id;  // echoed as sent (a string or an integer), or null
  int object = 0;
  std::string vector;
  std::vector<Vec3d> points;  // the seeds given, or `count` spread at random in `box`
  std::optional<Box3d> box;   // unset with a count: the object's grid box
  // With a count, instead of random seeds: a lattice on a plane (in the box), or the grid
  // points where a value is largest ("speed" or a field's name).
  std::optional<std::pair<Vec3d, Vec3d>> plane;  // origin, normal
  std::optional<std::string> largest;
  int count = 0;
  int randomSeed = 1;
  AdvectOptions options;
  static constexpr int kMaxTracers = 1000000;
  static constexpr int64_t kMaxPoints = 20000000;  // over all tracks (80 MB of positions)
};

// A scene's particles (data/point_set.h) for the page: answered per step by `particles` and
// one binary particles message (proto/protocol.md, "Particles").
struct ParticlesRequest {
  nlohmann::json id;
  int set = 0;
  std::vector<int> steps{0};
  std::optional<std::string> colorBy;  // unset: the scene's; "" = no values
  uint32_t maxCount = 0;               // 0: all; else the first max_count (a uniform subsample)
  bool float32 = false;                // positions and values as float32 instead of 16-bit quantized
  bool positions = true;               // false: the values only (a new color_by for steps the client has)
  static constexpr int kMaxSteps = 64;  // per request
};

// Pick and probe (issue 20): what lies at a pixel, by the reference renderer (exact):
// answered by `picked`. The camera: the one given (modelview, projection, viewport), else
// the session's last set_camera.
struct PickRequest {
  nlohmann::json id;
  double x = 0.0, y = 0.0;  // pixel coordinates, rows from the top; the centre of pixel (i, j) is (i + 0.5, j + 0.5)
  std::optional<Mat4d> modelview, projection;
  int width = 0, height = 0;
};

// A slice plane of an object as a 2D image (issue 20; render/slice_image.h): answered by
// `slice` and one binary slice message (proto/protocol.md, "Slices").
struct SliceRequest {
  nlohmann::json id;
  int object = 0;
  SlicePlane plane;
  int width = 0, height = 0;
  std::optional<std::array<double, 4>> rect;  // s0, t0, s1, t1 in plane coordinates
  std::optional<Vec3d> up;
  std::optional<int> time;  // unset: the object's time step
  bool values = true;       // the float32 values after the colours
};

using Request = std::variant<HelloRequest, PingRequest, OpenRequest, CameraRequest, ParamsRequest, StreamRequest,
                             FrameRequest, PathRequest, SummaryRequest, PlayRequest, StatsRequest, TraceRequest,
                             ParticlesRequest, PickRequest, SliceRequest, LightsRequest>;

// The message's "type" (the session checks it against its state, e.g. hello first, before
// the rest of the message is read), then the whole request.
std::string parseRequestType(const nlohmann::json& message);
Request parseRequest(const nlohmann::json& message, const ServerConfig::Limits& limits);

// What set_stream changes, as one value.
struct StreamState {
  StreamSettings stream;
  bool progressive = true;
  int screenInterpolation = 0;
  BudgetSettings budget;
};
// current with the request's keys applied; throws ProtocolError (invalid_field, naming the
// key that makes it unstreamable) when the result cannot be streamed.
StreamState applyStream(StreamState current, const StreamRequest& r);

}  // namespace rs
