// libFuzzer target: the session protocol as a client speaks it (net/session.cpp).
//
// Input: one flag byte, then messages separated by '\n' (text frames), or with flag bit 4
// the rest as one binary frame (the depth bound "RSDB"). Flag bits 0-3 prepend a valid
// hello, an open of a small grid or tet scene and a camera, so that the fuzzer reaches the
// requests that need a scene. After every message the session's work runs to completion
// (loads, tree builds, frames, paths, summaries) on this thread, and everything it sends
// is checked: text is JSON with a type, a frame announces exactly the tiles that follow, and
// traced, particles and slice are each followed by one binary message.
// One Session per input; the data, tree caches and metrics live across inputs, as in a
// server.
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "fuzz_util.h"
#include "net/session.h"

namespace {

using rs::fuzz::scratch;
using rs::fuzz::writeFile;

constexpr uint64_t kBudget = 16ull << 20;

struct World {
  rs::ServerConfig config;
  std::unique_ptr<rs::DataAccess> access;
  std::unique_ptr<rs::DataCache> data;
  rs::AccelCache accel;
  rs::Metrics metrics;
  std::unique_ptr<rs::ServerContext> context;
  uint64_t nextId = 1;

  World() {
    namespace fs = std::filesystem;
    const fs::path root = scratch() / "data", scenes = scratch() / "scenes";
    fs::create_directories(root / "sub");
    fs::create_directories(scenes);
    // A tiny raw volume, a symlink leaving the root, and two scenes.
    std::string bytes(5 * 4 * 3, '\0');
    for (size_t i = 0; i < bytes.size(); ++i) bytes[i] = char(i * 37 % 251);
    writeFile("data/sub/tiny.raw", bytes);
    writeFile("data/sub/tiny.raw.json", R"({"dims": [5, 4, 3], "type": "uint8", "spacing": [1, 2, 0.5]})");
    std::error_code ec;
    fs::create_symlink("/etc", root / "escape", ec);
    writeFile("scenes/grid.json", R"({"objects": [{"data": "gen:sphere:12", "iso": 0.6}]})");
    writeFile("scenes/tets.json", R"({"objects": [{"data": "gen:tetcube:2", "mode": "volume"}]})");
    config.dataRoot = root.string();
    config.scenesDir = scenes.string();
    config.webRoot = (scratch() / "web").string();
    config.memoryBudget = kBudget;
    config.limits.maxWidth = 96;
    config.limits.maxHeight = 96;
    config.limits.maxPathFrames = 4;
    config.limits.maxObjects = 4;
    config.limits.maxFps = 1e6;
    config.limits.maxMessageBytes = 1 << 16;
    config.progressive = false;
    access = std::make_unique<rs::DataAccess>(config);
    data = std::make_unique<rs::DataCache>(rs::LoadOptions{kBudget});
    context = std::make_unique<rs::ServerContext>(
        rs::ServerContext{config, *access, *data, accel, metrics, [] {}, [] {}, kBudget});
  }
};

World& world() {
  static World* w = new World();
  return *w;
}

// Runs the session's work until it has none, checking what it sends.
void pump(rs::Session& s) {
  int tilesExpected = 0;
  for (int round = 0; round < 64; ++round) {
    rs::OutMessage m;
    while (s.popOutgoing(m)) {
      RS_FUZZ_CHECK(m.bytes.size() >= rs::kWirePadding);
      const std::string_view payload(reinterpret_cast<const char*>(m.bytes.data()) + rs::kWirePadding, m.size());
      if (m.binary) {
        RS_FUZZ_CHECK(tilesExpected > 0);
        --tilesExpected;
      } else {
        RS_FUZZ_CHECK(tilesExpected == 0);  // nothing between a frame and its tiles
        const nlohmann::json j = nlohmann::json::parse(payload, nullptr, false);
        RS_FUZZ_CHECK(!j.is_discarded() && j.is_object() && j.contains("type") && j["type"].is_string());
        if (j["type"] == "frame") {
          RS_FUZZ_CHECK(j.contains("tiles") && j["tiles"].is_number_integer());
          tilesExpected = j["tiles"].get<int>();
          RS_FUZZ_CHECK(tilesExpected >= 0);
        }
        // One binary message follows each of these (tracks, particles, a slice image).
        if (j["type"] == "traced" || j["type"] == "particles" || j["type"] == "slice") tilesExpected = 1;
        if (j["type"] == "error") RS_FUZZ_CHECK(j["code"] != "internal" && j["code"] != "render_failed");
      }
      s.onWritten(m);
    }
    auto wake = rs::Clock::time_point::max();
    if (!s.needsWork(rs::Clock::now(), wake)) break;
    s.work();
  }
}

void message(rs::Session& s, std::string_view text, bool binary) {
  World& w = world();
  if (text.size() > w.config.limits.maxMessageBytes) s.onTooLarge(text.size());
  else if (binary) s.onBinary(std::string(text));
  else s.onText(std::string(text));
  pump(s);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  World& w = world();
  const uint8_t flags = data[0];
  const std::string_view rest(reinterpret_cast<const char*>(data) + 1, size - 1);
  rs::Session s(w.nextId++, *w.context, (flags & 32) ? "http://evil.example" : "");
  if (flags & 1) message(s, R"({"type": "hello", "protocol": 1})", false);
  if (flags & 2) message(s, R"({"type": "open", "scene": "grid", "viewport": [48, 40]})", false);
  else if (flags & 4) message(s, R"({"type": "open", "scene": "tets", "viewport": [48, 40]})", false);
  if (flags & 8)
    message(s,
            R"({"type": "set_camera", "seq": 7, "viewport": [48, 40],
                "modelview": [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, -4, 1],
                "projection": [1.81, 0, 0, 0, 0, 2.414, 0, 0, 0, 0, -1.02, -1, 0, 0, -0.202, 0]})",
            false);
  if (flags & 16) {
    message(s, rest, true);
  } else {
    size_t start = 0;
    for (int n = 0; n < 16 && start <= rest.size(); ++n) {
      size_t end = rest.find('\n', start);
      if (end == std::string_view::npos) end = rest.size();
      message(s, rest.substr(start, end - start), false);
      start = end + 1;
    }
  }
  s.onClosed();
  return 0;
}
