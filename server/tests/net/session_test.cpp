// net/session.h on a socket-less harness: the service thread's calls (onText, onBinary,
// popOutgoing, onWritten) and the worker's (needsWork, work) made in turn on this thread,
// with a real data cache, tree cache and data root. What a client would see is checked:
// the answers, their order, frames and their tiles, errors with code and field, and that
// a refused message leaves the session working.
#include "net/session.h"

#include <gtest/gtest.h>

#include "test_util.h"

namespace rs {
namespace {

using nlohmann::json;

struct Harness {
  test::TempDir dir;
  ServerConfig config;
  std::unique_ptr<DataAccess> access;
  std::unique_ptr<DataCache> data;
  AccelCache accel;
  Metrics metrics;
  std::unique_ptr<ServerContext> context;
  std::unique_ptr<Session> session;
  std::vector<json> texts;  // every text message, in order
  int tiles = 0;            // binary messages seen

  Harness() {
    std::filesystem::create_directories(dir.file("data"));
    std::filesystem::create_directories(dir.file("scenes"));
    test::writeFile(dir.file("scenes/ball.json"), R"({"objects": [{"data": "gen:sphere:12", "iso": 0.6}]})");
    config.dataRoot = dir.file("data");
    config.scenesDir = dir.file("scenes");
    config.memoryBudget = 64ull << 20;
    config.limits.maxWidth = 128;
    config.limits.maxHeight = 128;
    config.limits.maxFps = 1e6;
    config.progressive = false;
    access = std::make_unique<DataAccess>(config);
    data = std::make_unique<DataCache>(LoadOptions{config.memoryBudget});
    context = std::make_unique<ServerContext>(
        ServerContext{config, *access, *data, accel, metrics, [] {}, [] {}, config.memoryBudget});
    session = std::make_unique<Session>(1, *context, "");
  }

  // Delivers everything queued, runs the worker until it has no work, delivers again.
  void pump() {
    for (int round = 0; round < 64; ++round) {
      OutMessage m;
      while (session->popOutgoing(m)) {
        const std::string payload(reinterpret_cast<const char*>(m.bytes.data()) + kWirePadding, m.size());
        if (m.binary) ++tiles;
        else texts.push_back(json::parse(payload));
        session->onWritten(m);
      }
      auto wake = Clock::time_point::max();
      if (!session->needsWork(Clock::now(), wake)) return;
      session->work();
    }
    FAIL() << "the session still had work after 64 rounds";
  }
  void send(const std::string& text) {
    session->onText(text);
    pump();
  }
  // The text messages since the last call.
  std::vector<json> take() {
    std::vector<json> t;
    t.swap(texts);
    return t;
  }
  json last() { return texts.empty() ? json() : texts.back(); }
  // The types of the messages since the last take().
  std::vector<std::string> types() {
    std::vector<std::string> out;
    for (const json& j : take()) out.push_back(j["type"]);
    return out;
  }
  void hello() {
    send(R"({"type": "hello", "protocol": 1})");
    ASSERT_EQ(last()["type"], "welcome");
    take();
  }
  // hello, then the scenes folder's ball scene opened (its answers taken).
  void openBall() {
    hello();
    send(R"({"type": "open", "scene": "ball", "viewport": [48, 40]})");
    ASSERT_EQ(last()["type"], "opened");
    take();
  }
};

constexpr const char* kCamera =
    R"({"type": "set_camera", "seq": 5, "viewport": [48, 40],
        "modelview": [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, -4, 1],
        "projection": [1.81, 0, 0, 0, 0, 2.414, 0, 0, 0, 0, -1.02, -1, 0, 0, -0.202, 0]})";

TEST(Session, HelloComesFirst) {
  Harness h;
  h.send(R"({"type": "ping"})");
  EXPECT_EQ(h.last()["code"], "not_authenticated");
  EXPECT_EQ(h.last()["request"], "ping");
  // Before hello, even a malformed request is answered with not_authenticated.
  h.send(R"({"type": "set_camera", "bogus": true})");
  EXPECT_EQ(h.last()["code"], "not_authenticated");
  h.send(R"({"type": "hello", "protocol": 1})");
  const json w = h.last();
  EXPECT_EQ(w["type"], "welcome");
  EXPECT_EQ(w["limits"]["max_width"], 128);
  EXPECT_EQ(w["scenes"], json::array({"ball"}));
  EXPECT_EQ(w["stream"]["color"], "jpeg");
}

TEST(Session, NeedsASceneAndACamera) {
  Harness h;
  h.hello();
  h.send(R"({"type": "set_params", "iso": 0.4})");
  EXPECT_EQ(h.last()["code"], "no_scene");
  h.send(R"({"type": "request_frame"})");
  EXPECT_EQ(h.last()["code"], "no_camera");
  h.send(R"({"type": "play", "rate": 2})");
  EXPECT_EQ(h.last()["code"], "no_scene");
}

TEST(Session, OpensRendersAndAnswersInOrder) {
  Harness h;
  h.hello();
  h.send(R"({"type": "open", "scene": "ball", "viewport": [48, 40]})");
  const std::vector<json> opened = h.take();
  ASSERT_FALSE(opened.empty());
  EXPECT_EQ(opened.back()["type"], "opened");
  EXPECT_EQ(opened.back()["objects"][0]["kind"], "grid");
  h.send(kCamera);
  std::vector<json> frames = h.take();
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0]["type"], "frame");
  EXPECT_EQ(frames[0]["seq"], 5);
  EXPECT_GT(frames[0]["tiles"].get<int>(), 0);
  EXPECT_EQ(h.tiles, frames[0]["tiles"].get<int>());
  // The same camera again: nothing new to send. request_frame all: every tile, empty ones too.
  h.send(R"({"type": "request_frame", "all": true})");
  frames = h.take();
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0]["tiles"].get<int>(), 1 * ((48 + 63) / 64) * ((40 + 63) / 64));
  // A parameter change renders again; its answer comes before the frame it causes.
  h.send(R"({"type": "set_params", "iso": 0.4})");
  std::vector<std::string> answers;
  for (const std::string& t : h.types())
    if (t != "progress") answers.push_back(t);  // the new iso value's tree
  EXPECT_EQ(answers, (std::vector<std::string>{"params", "frame"}));
}

TEST(Session, RefusalsNameTheirFieldAndKeepTheSession) {
  Harness h;
  h.hello();
  h.send(R"({"type": "open", "scene": {"objects": [{"data": "gen:sphere:8", "mode": "glow"}]}})");
  json e = h.last();
  EXPECT_EQ(e["code"], "invalid_field");
  EXPECT_EQ(e["field"], "scene.objects[0].mode");
  EXPECT_EQ(e["request"], "open");
  h.send(R"({"type": "open", "scene": {"objects": [{"data": "/etc/passwd"}]}})");
  e = h.last();
  EXPECT_EQ(e["type"], "error");
  EXPECT_EQ(e["message"].get<std::string>().find(h.dir.file("")), std::string::npos) << "reveals the data root";
  h.send("{not json");
  EXPECT_EQ(h.last()["code"], "bad_json");
  h.session->onBinary("XXXX");
  h.pump();
  EXPECT_EQ(h.last()["code"], "bad_message");
  h.send(R"({"type": "set_stream", "depth": "none"})");
  EXPECT_EQ(h.last()["field"], "depth");
  h.send(R"({"type": "ping", "t": 7})");
  EXPECT_EQ(h.last(), json::parse(R"({"type": "pong", "t": 7.0})"));
  // Still a working session: it opens and renders.
  h.send(R"({"type": "open", "scene": "ball", "viewport": [48, 40]})");
  h.send(kCamera);
  EXPECT_EQ(h.last()["type"], "frame");
}

TEST(Session, StreamSettingsApplyToTheNextFrames) {
  Harness h;
  h.hello();
  h.send(R"({"type": "set_stream", "color": "png", "tile_size": 32})");
  const json s = h.last();
  ASSERT_EQ(s["type"], "stream") << s.dump();
  EXPECT_EQ(s["color"], "png");
  EXPECT_EQ(s["tile_size"], 32);
  EXPECT_EQ(s["depth"], "u16");  // unchanged
  h.send(R"({"type": "open", "scene": "ball", "viewport": [48, 40]})");
  h.take();
  h.send(kCamera);
  const json f = h.last();
  EXPECT_EQ(f["type"], "frame");
  EXPECT_EQ(f["tile_size"], 32);
}

// Summary, stats and play on the open scene (a grid without time steps cannot play).
TEST(Session, SummaryStatsAndPlay) {
  Harness h;
  h.openBall();
  h.send(R"({"type": "play", "rate": 4})");
  EXPECT_EQ(h.last()["code"], "invalid_params");
  EXPECT_EQ(h.last()["field"], "object");
  h.send(R"({"type": "get_summary", "preview": 4})");
  const json s = h.last();
  EXPECT_EQ(s["type"], "summary");
  h.send(R"({"type": "get_stats"})");
  const json st = h.last();
  EXPECT_EQ(st["type"], "stats");
  EXPECT_GT(st["data_bytes"].get<uint64_t>(), 0u);
  EXPECT_FALSE(st["structures"].empty());
}

TEST(Playback, StepsDueByTheClockOrOneByOne) {
  Playback p;
  p.first = 2;
  p.last = 4;
  p.startStep = 3;
  p.rate = 10.0;  // a step per 100 ms
  const auto t0 = Clock::now();
  p.started = t0;
  Clock::time_point next;
  EXPECT_EQ(p.due(t0, &next, nullptr), 3);  // nothing shown yet: the start step at once
  p.shown = 3;
  EXPECT_EQ(p.due(t0 + std::chrono::milliseconds(150), &next, nullptr), 4);
  EXPECT_EQ(next, t0 + std::chrono::milliseconds(200));
  EXPECT_EQ(p.due(t0 + std::chrono::milliseconds(250), nullptr, nullptr), 2);  // loops
  p.loop = false;
  bool ended = false;
  EXPECT_EQ(p.due(t0 + std::chrono::milliseconds(250), nullptr, &ended), 4);
  EXPECT_TRUE(ended);
  // skip off: the next step only after the one shown was up for a period.
  p.loop = true;
  p.skip = false;
  p.shownAt = t0;
  EXPECT_EQ(p.due(t0 + std::chrono::milliseconds(50), &next, nullptr), 3);
  EXPECT_EQ(next, t0 + std::chrono::milliseconds(100));
  EXPECT_EQ(p.due(t0 + std::chrono::milliseconds(900), nullptr, nullptr), 4);  // never skips
}

}  // namespace
}  // namespace rs
