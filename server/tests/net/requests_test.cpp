// net/requests.h: every client message parsed into its typed request, and each refusal
// with its protocol code and field as data (proto/protocol.md "Errors").
#include "net/requests.h"

#include <gtest/gtest.h>

#include "net/data_access.h"
#include "util/error.h"

namespace rs {
namespace {

using nlohmann::json;

constexpr const char* kIdentity = "[1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, -4, 1]";
constexpr const char* kPerspective = "[1.81, 0, 0, 0, 0, 2.414, 0, 0, 0, 0, -1.02, -1, 0, 0, -0.202, 0]";

ServerConfig::Limits limits() {
  ServerConfig::Limits l;
  l.maxWidth = 640;
  l.maxHeight = 480;
  l.maxPathFrames = 3;
  l.maxObjects = 2;
  return l;
}

Request parse(const std::string& text) { return parseRequest(json::parse(text), limits()); }

// The code and field of the refusal, "" if it parses. FieldErrors are invalid_field.
std::pair<std::string, std::string> refusal(const std::string& text) {
  try {
    parse(text);
  } catch (const ProtocolError& e) {
    return {e.code(), e.field()};
  } catch (const FieldError& e) {
    return {"invalid_field", e.field()};
  }
  return {"", ""};
}

std::string camera(const std::string& viewport, const std::string& modelview = kIdentity,
                   const std::string& projection = kPerspective) {
  return R"({"type": "set_camera", "seq": 3, "viewport": )" + viewport + R"(, "modelview": )" + modelview +
         R"(, "projection": )" + projection + "}";
}

TEST(Requests, TypeIsReadFirst) {
  EXPECT_EQ(parseRequestType(json::parse(R"({"type": "ping", "junk": 1})")), "ping");
  EXPECT_THROW(parseRequestType(json::parse(R"({"kind": "ping"})")), FieldError);
  EXPECT_THROW(parseRequestType(json::parse(R"({"type": 5})")), FieldError);
  EXPECT_EQ(refusal(R"({"type": "teleport"})"), std::make_pair(std::string("unknown_type"), std::string("type")));
}

TEST(Requests, HelloAndPing) {
  const Request hello = parse(R"({"type": "hello", "protocol": 1, "token": "abc", "client": "test"})");
  ASSERT_TRUE(std::holds_alternative<HelloRequest>(hello));
  EXPECT_EQ(*std::get<HelloRequest>(hello).token, "abc");
  EXPECT_EQ(refusal(R"({"type": "hello", "protocol": 0})"),
            std::make_pair(std::string("unsupported_protocol"), std::string("protocol")));
  EXPECT_EQ(std::get<PingRequest>(parse(R"({"type": "ping", "t": 12.5})")).t, 12.5);
  EXPECT_FALSE(std::get<PingRequest>(parse(R"({"type": "ping"})")).t);
  EXPECT_EQ(refusal(R"({"type": "ping", "x": 1})"), std::make_pair(std::string("invalid_field"), std::string("x")));
}

TEST(Requests, OpenNamedOrInline) {
  const auto named = std::get<OpenRequest>(parse(R"({"type": "open", "scene": "brain", "viewport": [64, 32]})"));
  EXPECT_EQ(*named.sceneName, "brain");
  EXPECT_EQ((*named.viewport)[0], 64);
  const auto inline_ =
      std::get<OpenRequest>(parse(R"({"type": "open", "scene": {"objects": [{"data": "gen:sphere:8", "mode": "mip"}]}})"));
  EXPECT_FALSE(inline_.sceneName);
  ASSERT_EQ(inline_.scene.objects.size(), 1u);
  EXPECT_EQ(inline_.scene.objects[0].mode, RenderMode::kMip);
  // Errors inside the scene keep their full path.
  EXPECT_EQ(refusal(R"({"type": "open", "scene": {"objects": [{"data": "gen:sphere:8", "mode": "glow"}]}})"),
            std::make_pair(std::string("invalid_field"), std::string("scene.objects[0].mode")));
  EXPECT_EQ(refusal(R"({"type": "open", "scene": 3})"), std::make_pair(std::string("invalid_field"), std::string("scene")));
  EXPECT_EQ(refusal(R"({"type": "open", "scene": {"objects": [{"data": "a"}, {"data": "b"}, {"data": "c"}]}})"),
            std::make_pair(std::string("limit"), std::string("scene.objects")));
  EXPECT_EQ(refusal(R"({"type": "open", "scene": "x", "viewport": [641, 10]})"),
            std::make_pair(std::string("limit"), std::string("viewport")));
}

TEST(Requests, CameraIsValidatedWithTheFieldAsData) {
  const auto c = std::get<CameraRequest>(parse(camera("[64, 48]")));
  EXPECT_EQ(c.seq, 3u);
  EXPECT_EQ(c.width, 64);
  EXPECT_EQ(c.height, 48);
  EXPECT_DOUBLE_EQ(c.projection[2][3], -1.0);
  using P = std::pair<std::string, std::string>;
  EXPECT_EQ(refusal(camera("[64.5, 48]")), P("invalid_field", "viewport"));
  EXPECT_EQ(refusal(camera("[700, 48]")), P("limit", "viewport"));
  EXPECT_EQ(refusal(camera("[64, 48]", "[0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, -4, 1]")), P("invalid_camera", "modelview"));
  EXPECT_EQ(refusal(camera("[64, 48]", kIdentity, "[1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0]")),
            P("invalid_camera", "projection"));
  EXPECT_EQ(refusal(R"({"type": "set_camera", "seq": 1, "viewport": [8, 8], "projection": )" + std::string(kPerspective) + "}"),
            P("invalid_field", "modelview"));
}

TEST(Requests, ParamsAreCheckedAtOnce) {
  const auto p = std::get<ParamsRequest>(parse(R"({"type": "set_params", "object": 1, "iso": 0.3, "mode": "mip"})"));
  EXPECT_EQ(p.object, 1);
  EXPECT_EQ(p.params, json::parse(R"({"iso": 0.3, "mode": "mip"})"));
  using P = std::pair<std::string, std::string>;
  EXPECT_EQ(refusal(R"({"type": "set_params", "mode": "glow"})"), P("invalid_field", "mode"));
  EXPECT_EQ(refusal(R"({"type": "set_params", "shine": 1})"), P("invalid_field", "shine"));
  EXPECT_EQ(refusal(R"({"type": "set_params", "object": 16})"), P("invalid_field", "object"));
}

TEST(Requests, StreamChangesOnlyTheKeysGiven) {
  const auto r = std::get<StreamRequest>(parse(R"({"type": "set_stream", "color": "png", "target_fps": 20})"));
  StreamState before;
  before.stream.depth = DepthEncoding::kUint24;
  const StreamState after = applyStream(before, r);
  EXPECT_EQ(after.stream.color, ColorEncoding::kPng);
  EXPECT_EQ(after.stream.depth, DepthEncoding::kUint24);
  EXPECT_EQ(after.budget.targetFps, 20.0);
  EXPECT_EQ(after.stream.tileSize, before.stream.tileSize);
  // JPEG without depth has no coverage: refused, naming the key that was sent.
  const auto none = std::get<StreamRequest>(parse(R"({"type": "set_stream", "depth": "none"})"));
  try {
    applyStream(StreamState{}, none);
    FAIL() << "jpeg + depth none accepted";
  } catch (const ProtocolError& e) {
    EXPECT_EQ(e.field(), "depth");
  }
  const auto jpeg = std::get<StreamRequest>(parse(R"({"type": "set_stream", "color": "jpeg"})"));
  StreamState raw;
  raw.stream.color = ColorEncoding::kRaw;
  raw.stream.depth = DepthEncoding::kNone;
  try {
    applyStream(raw, jpeg);
    FAIL() << "jpeg over depth none accepted";
  } catch (const ProtocolError& e) {
    EXPECT_EQ(e.field(), "color");
  }
  EXPECT_EQ(refusal(R"({"type": "set_stream", "color": "webp"})"),
            std::make_pair(std::string("invalid_field"), std::string("color")));
}

TEST(Requests, PathsKeepTheirIdAndLimits) {
  const auto p = std::get<PathRequest>(
      parse(R"({"type": "render_path", "id": 42, "viewport": [32, 16], "path": {"preset": "orbit", "frames": 3}})"));
  EXPECT_TRUE(p.id.is_number_integer());
  EXPECT_EQ(p.id.get<int>(), 42);
  EXPECT_EQ(p.cameras.size(), 3u);
  using P = std::pair<std::string, std::string>;
  EXPECT_EQ(refusal(R"({"type": "render_path", "id": 1, "viewport": [32, 16], "path": {"preset": "orbit", "frames": 4}})"),
            P("limit", "path"));
  EXPECT_EQ(refusal(R"({"type": "render_path", "id": 1.5, "viewport": [32, 16], "path": {"preset": "orbit", "frames": 2}})"),
            P("invalid_field", "id"));
  EXPECT_EQ(refusal(R"({"type": "render_path", "id": "a", "viewport": [32, 16],
                        "path": {"keyframes": [{"frame": -1, "eye": [0, 0, 5], "target": [0, 0, 0]}], "frames": 2}})"),
            P("invalid_field", "path.keyframes[0].frame"));
}

TEST(Requests, SummaryPlayFrameStats) {
  using P = std::pair<std::string, std::string>;
  EXPECT_EQ(std::get<SummaryRequest>(parse(R"({"type": "get_summary", "object": 1, "preview": 0})")).preview, 0);
  EXPECT_EQ(refusal(R"({"type": "get_summary", "preview": 1})"), P("invalid_field", "preview"));
  const auto play = std::get<PlayRequest>(parse(R"({"type": "play", "rate": 5, "loop": false, "from": 1, "to": 3})"));
  EXPECT_EQ(play.rate, 5.0);
  EXPECT_FALSE(play.loop);
  EXPECT_EQ(*play.to, 3);
  EXPECT_EQ(refusal(R"({"type": "play", "rate": 5, "from": 4, "to": 3})"), P("invalid_field", "from"));
  EXPECT_EQ(refusal(R"({"type": "play"})"), P("invalid_field", "rate"));
  EXPECT_TRUE(std::get<FrameRequest>(parse(R"({"type": "request_frame", "all": true})")).all);
  EXPECT_TRUE(std::holds_alternative<StatsRequest>(parse(R"({"type": "get_stats"})")));
  EXPECT_EQ(refusal(R"({"type": "get_stats", "verbose": true})"), P("invalid_field", "verbose"));
}

}  // namespace
}  // namespace rs
