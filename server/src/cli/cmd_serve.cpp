// raystream serve: the render server.
#include <csignal>
#include <cstdio>

#include <tbb/global_control.h>

#include "cli/commands.h"
#include "net/server.h"
#include "render/shading/colormap.h"
#include "util/args.h"
#include "util/error.h"

namespace rs {
namespace {

Server* gServer = nullptr;

void onSignal(int) {
  if (gServer) gServer->stop();
}

}  // namespace

int runServe(int argc, char** argv) {
  ArgParser args("raystream serve", "raystream serve [--config configs/server.json] [options]",
                 "Serves the web client over HTTP, sessions over WebSocket (/ws, proto/protocol.md),\n"
                 "/healthz and /metrics (Prometheus). Stops cleanly on SIGINT and SIGTERM.");
  args.option("config", "FILE", "server config (schema proto/server_config.schema.json); default: built-in");
  args.option("port", "N", "TCP port (0: any free port, printed at start)");
  args.option("bind", "ADDR", "interface to listen on (default 127.0.0.1; others require tokens)");
  args.option("data-root", "DIR", "folder that data sources are confined to");
  args.option("web-root", "DIR", "the built web client (default web/dist)");
  args.option("threads", "N", "render threads (default: all cores)");
  args.option("tls-cert", "FILE", "PEM certificate: serve TLS only (wss://, https://); needs --tls-key");
  args.option("tls-key", "FILE", "PEM private key of --tls-cert");
  if (!args.parse(argc, argv)) return 0;
  ServerConfig config = args.has("config") ? loadServerConfig(args.get("config")) : ServerConfig{};
  if (args.has("port")) config.port = args.getInt("port", 0, 0, 65535);
  if (args.has("bind")) config.bind = args.get("bind");
  if (args.has("data-root")) config.dataRoot = args.get("data-root");
  if (args.has("web-root")) config.webRoot = args.get("web-root");
  if (args.has("threads")) config.threads = args.getInt("threads", 0, 1, 1024);
  if (args.has("tls-cert")) config.tls.cert = args.get("tls-cert");
  if (args.has("tls-key")) config.tls.key = args.get("tls-key");
  if (config.tls.cert.empty() != config.tls.key.empty())
    throw errorf("TLS needs both a certificate and a key (--tls-cert, --tls-key or the config's tls object)");
  if (config.authIsRequired() && config.tokens.empty())
    throw errorf("binding to ", config.bind, " requires tokens in the config (auth_required is '", config.authRequired,
                 "')");
  registerColorTables(config.colormapsDir);
  std::unique_ptr<tbb::global_control> limit;
  if (config.threads > 0)
    limit = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, size_t(config.threads));
  Server server(config);
  server.start();
  gServer = &server;
  std::signal(SIGINT, onSignal);
  std::signal(SIGTERM, onSignal);
  std::printf("raystream serving on %s://%s:%d (WebSocket /ws, /healthz, /metrics), data root %s\n",
              config.tls.enabled() ? "https" : "http", config.bind.c_str(), server.port(), config.dataRoot.c_str());
  if (config.authIsRequired() && !config.tls.enabled())
    std::fprintf(stderr, "raystream: warning: tokens travel unencrypted on %s; configure tls (cert, key)\n",
                 config.bind.c_str());
  std::fflush(stdout);
  server.run();
  gServer = nullptr;
  std::printf("raystream: stopped\n");
  return 0;
}

}  // namespace rs
