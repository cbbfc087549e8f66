// The server's configuration (configs/server.json; schema proto/server_config.schema.json).
// Command-line flags override it.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "encode/tile_codec.h"
#include "render/frame_budget.h"

namespace rs {

struct TokenGrant {
  std::string token;
  // Data sets this token may open: "*" everything, "gen:*" generators, "scene:NAME" a
  // scene, a path relative to the data root, or "dir/*" everything below dir.
  std::vector<std::string> datasets;
};

struct ServerConfig {
  int port = 8080;
  std::string bind = "127.0.0.1";
  std::string dataRoot = "/usr/share/mricron/templates";
  std::string webRoot = "web/dist";
  std::string scenesDir = "configs/scenes";
  // Colour tables (.lut, ImageJ / mricron) registered as named colour maps at start; "" none.
  std::string colormapsDir;
  int threads = 0;             // render threads; 0 = all cores
  uint64_t memoryBudget = 0;   // bytes for data sets + trees; 0 = 3/4 of RAM
  // Bytes of bricks each out-of-core volume keeps resident (data/bricked_volume.h); 0 = half
  // the memory budget.
  uint64_t brickCacheBytes = 0;
  bool allowGenerators = true;
  // Auth: required = "auto" (when binding to anything but loopback), "always", "never".
  std::string authRequired = "auto";
  std::vector<TokenGrant> tokens;
  // Allowed Origin headers of browser connections; empty: this server's own origins
  // (http://localhost:PORT, http://127.0.0.1:PORT, http://BIND:PORT). Clients sending no
  // Origin (scripts) are always allowed.
  std::vector<std::string> origins;
  struct Limits {
    int maxSessions = 32;
    uint64_t maxMessageBytes = 1 << 20;
    int maxWidth = 4096, maxHeight = 4096;
    double maxFps = 60.0;
    int maxPathFrames = 10000;
    int maxObjects = 16;
  } limits;
  // TLS (wss:// and https://) when both are set: PEM certificate (chain) and private key.
  struct Tls {
    std::string cert, key;
    bool enabled() const { return !cert.empty(); }
  } tls;
  StreamSettings stream;
  bool progressive = true;      // coarse frames while the camera moves
  int screenInterpolation = 0;  // thresholded screen interpolation (8-bit colour units, 0 = off)
  double refineAfterMs = 150.0; // full quality this long after the last camera change
  // Frames under a time budget (render/frame_budget.h): stream.target_fps, stream.max_error;
  // 0 = off (then moving cameras get the fixed half-resolution coarse frames).
  BudgetSettings budget;

  bool authIsRequired() const;
};

// Throws rs::Error naming the file and field.
ServerConfig loadServerConfig(const std::string& path);
ServerConfig parseServerConfig(const std::string& jsonText, const std::string& what);

}  // namespace rs
