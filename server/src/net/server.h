// The render server: one libwebsockets context whose service thread does all network I/O:
// HTTP serves the built web client (web_root), /healthz and /metrics (Prometheus text);
// /ws carries sessions (subprotocol "raystream", proto/protocol.md). Render workers
// (Scheduler) do the slow work and wake the service thread with lws_cancel_service.
#pragma once

#include <atomic>
#include <map>
#include <memory>
#include <mutex>
#include <random>
#include <set>
#include <string>

#include "accel/accel_cache.h"
#include "data/data_cache.h"
#include "net/data_access.h"
#include "net/metrics.h"
#include "net/scheduler.h"
#include "net/server_config.h"
#include "net/session.h"

struct lws;
struct lws_context;

namespace rs {

class Server {
 public:
  explicit Server(ServerConfig config);
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  // Binds and listens; throws rs::Error when it cannot (port in use, bad interface).
  void start();
  // Serves until stop(). Call from one thread.
  void run();
  // Safe from signal handlers and other threads.
  void stop();
  int port() const { return port_; }

  // libwebsockets' callback for every protocol (public for the C callback table).
  static int callback(lws* wsi, int reason, void* user, void* in, size_t len);

 private:
  int onCallback(lws* wsi, int reason, void* user, void* in, size_t len);
  std::string metricsText() const;
  std::string healthText() const;
  bool originAllowed(const std::string& origin) const;
  bool webFileAllowed(const std::string& uri) const;

  ServerConfig config_;
  DataAccess access_;
  DataCache data_;
  AccelCache accel_;
  Metrics metrics_;
  ServerContext context_;
  std::unique_ptr<Scheduler> scheduler_;
  lws_context* lws_ = nullptr;
  std::atomic<bool> stopping_{false};
  int port_ = 0;
  std::string webRoot_;
  std::chrono::steady_clock::time_point started_;

  // Service thread only.
  std::map<lws*, std::shared_ptr<Session>> sessions_;
  std::random_device idRandom_;     // the kernel's entropy (/dev/urandom or RDRAND)
  std::set<uint64_t> sessionIds_;  // of the open sessions
};

}  // namespace rs
