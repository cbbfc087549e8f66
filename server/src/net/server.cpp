#include "net/server.h"

#include "data/bricked_volume.h"

#include <libwebsockets.h>
#include <sys/resource.h>

#include <unistd.h>

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <tbb/info.h>

#include "data/mapped_file.h"
#include "render/kernels/kernel_isa.h"
#include "util/error.h"
#include "util/version.h"

namespace rs {
namespace {

// Per-connection data, zeroed by libwebsockets; the C++ members live on the heap.
struct Pss {
  std::string* rx;         // WebSocket message being reassembled from fragments
  bool rxTooLarge;
  size_t rxBytes;
  bool rxPaused;           // not reading: the session's answers pile up (Session::kMaxQueuedTextBytes)
  std::string* httpBody;   // response of a dynamic HTTP request
  const char* httpType;
};

std::string header(lws* wsi, lws_token_indexes token) {
  const int n = lws_hdr_total_length(wsi, token);
  if (n <= 0 || n > 4096) return "";
  std::string s(size_t(n) + 1, '\0');
  if (lws_hdr_copy(wsi, s.data(), n + 1, token) < 0) return "";
  s.resize(size_t(n));
  return s;
}

uint64_t residentBytes() {
  std::ifstream in("/proc/self/statm");
  uint64_t pages = 0, resident = 0;
  in >> pages >> resident;
  return resident * uint64_t(sysconf(_SC_PAGESIZE));
}

// User + system CPU time of the process so far.
double cpuSeconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return double(u.ru_utime.tv_sec + u.ru_stime.tv_sec) + 1e-6 * double(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

lws_protocols kProtocols[] = {
    {"raystream", nullptr, sizeof(Pss), 64 * 1024, 0, nullptr, 0},
    {"raystream-http", nullptr, sizeof(Pss), 0, 0, nullptr, 0},
    {nullptr, nullptr, 0, 0, 0, nullptr, 0},
};

}  // namespace

Server::Server(ServerConfig config)
    : config_(std::move(config)),
      access_(config_),
      data_(LoadOptions{config_.memoryBudget ? config_.memoryBudget : LoadOptions{}.budget(), config_.brickCacheBytes}),
      context_{config_, access_, data_, accel_, metrics_, nullptr, nullptr, 0} {
  context_.memoryBudget = config_.memoryBudget ? config_.memoryBudget : LoadOptions{}.budget();
  context_.wakeNetwork = [this] {
    if (lws_) lws_cancel_service(lws_);
  };
  context_.wakeWorkers = [this] {
    if (scheduler_) scheduler_->notify();
  };
  std::error_code ec;
  webRoot_ = std::filesystem::absolute(config_.webRoot, ec).string();
}

Server::~Server() {
  if (scheduler_) scheduler_->stop();
  if (lws_) lws_context_destroy(lws_);
}

void Server::start() {
  lws_set_log_level(LLL_ERR, nullptr);
  for (auto& p : kProtocols)
    if (p.name) p.callback = [](lws* wsi, lws_callback_reasons reason, void* user, void* in, size_t len) {
      return Server::callback(wsi, int(reason), user, in, len);
    };
  // Mounts: dynamic /healthz and /metrics, the web client as files at "/".
  static lws_http_mount files{}, health{}, metrics{};
  files.mountpoint = "/";
  files.mountpoint_len = 1;
  files.origin = webRoot_.c_str();
  files.def = "index.html";
  files.origin_protocol = LWSMPRO_FILE;
  health.mount_next = &files;
  health.mountpoint = "/healthz";
  health.mountpoint_len = 8;
  health.origin = "raystream-http";
  health.origin_protocol = LWSMPRO_CALLBACK;
  metrics.mount_next = &health;
  metrics.mountpoint = "/metrics";
  metrics.mountpoint_len = 8;
  metrics.origin = "raystream-http";
  metrics.origin_protocol = LWSMPRO_CALLBACK;

  lws_context_creation_info info;
  std::memset(&info, 0, sizeof info);
  info.port = config_.port;
  info.iface = config_.bind.c_str();
  info.protocols = kProtocols;
  info.mounts = &metrics;
  info.user = this;
  info.vhost_name = "raystream";
  info.options = LWS_SERVER_OPTION_VALIDATE_UTF8 | LWS_SERVER_OPTION_DISABLE_IPV6;
  if (config_.tls.enabled()) {
    // libwebsockets with OpenSSL: every connection of this port is TLS (wss://, https://).
    for (const std::string* f : {&config_.tls.cert, &config_.tls.key}) {
      std::ifstream probe(*f);
      if (!probe) throw errorf("TLS: cannot read '", *f, "'");
    }
    info.options |= LWS_SERVER_OPTION_DO_SSL_GLOBAL_INIT;
    info.ssl_cert_filepath = config_.tls.cert.c_str();
    info.ssl_private_key_filepath = config_.tls.key.c_str();
  }
  info.pt_serv_buf_size = 64 * 1024;
  info.timeout_secs = 30;
  lws_ = lws_create_context(&info);
  if (!lws_ && config_.tls.enabled())
    throw errorf("cannot start TLS on ", config_.bind, ":", config_.port, " (port in use, or certificate '",
                 config_.tls.cert, "' and key '", config_.tls.key, "' are not a matching PEM pair)");
  if (!lws_)
    throw errorf("cannot listen on ", config_.bind, ":", config_.port, " (port in use or interface not available)");
  lws_vhost* vhost = lws_get_vhost_by_name(lws_, "raystream");
  port_ = vhost ? lws_get_vhost_listen_port(vhost) : config_.port;
  const int workers = std::max(2, tbb::info::default_concurrency());
  scheduler_ = std::make_unique<Scheduler>(workers);
  started_ = std::chrono::steady_clock::now();
}

void Server::run() {
  while (!stopping_.load()) lws_service(lws_, 0);
  scheduler_->stop();
}

void Server::stop() {
  stopping_.store(true);
  if (lws_) lws_cancel_service(lws_);
}

int Server::callback(lws* wsi, int reason, void* user, void* in, size_t len) {
  lws_context* ctx = lws_get_context(wsi);
  auto* server = ctx ? static_cast<Server*>(lws_context_user(ctx)) : nullptr;
  if (!server) return lws_callback_http_dummy(wsi, lws_callback_reasons(reason), user, in, len);
  try {
    return server->onCallback(wsi, reason, user, in, len);
  } catch (const std::exception&) {
    // Nothing throws through a libwebsockets callback: drop the connection instead.
    return -1;
  }
}

bool Server::webFileAllowed(const std::string& uri) const {
  if (uri.empty() || uri == "/" || uri == "/ws" || uri == "/healthz" || uri == "/metrics") return true;
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path root = fs::weakly_canonical(webRoot_, ec);
  if (ec) return false;
  const fs::path file = fs::weakly_canonical(fs::path(webRoot_) / fs::path(uri).relative_path(), ec);
  if (ec) return false;
  const auto [r, f] = std::mismatch(root.begin(), root.end(), file.begin(), file.end());
  return r == root.end();  // the file lies in the root (or does not exist: 404 follows)
}

bool Server::originAllowed(const std::string& origin) const {
  if (origin.empty()) return true;  // not a browser
  if (!config_.origins.empty())
    return std::find(config_.origins.begin(), config_.origins.end(), origin) != config_.origins.end();
  const std::string p = ":" + std::to_string(port_);
  const std::string scheme = config_.tls.enabled() ? "https://" : "http://";
  for (const std::string& host : {std::string("localhost"), std::string("127.0.0.1"), config_.bind})
    if (origin == std::string(scheme).append(host).append(p)) return true;
  return false;
}

// An HTTP/1.1 answer to a refused WebSocket upgrade (lws_return_http_status answers
// HTTP/1.0 there, which some WebSocket clients refuse to read).
static void refuseUpgrade(lws* wsi, unsigned status) {
  const char* reason = status == HTTP_STATUS_NOT_FOUND   ? "Not Found"
                       : status == HTTP_STATUS_FORBIDDEN ? "Forbidden"
                                                         : "Service Unavailable";
  unsigned char buf[LWS_PRE + 256];
  char* text = reinterpret_cast<char*>(buf + LWS_PRE);
  const int body = std::snprintf(nullptr, 0, "%u %s\n", status, reason);
  const int n = std::snprintf(text, 256,
                              "HTTP/1.1 %u %s\r\ncontent-type: text/plain\r\ncontent-length: %d\r\n"
                              "connection: close\r\n\r\n%u %s\n",
                              status, reason, body, status, reason);
  if (n > 0 && n < 256) lws_write(wsi, buf + LWS_PRE, size_t(n), LWS_WRITE_HTTP_HEADERS);
}

int Server::onCallback(lws* wsi, int reason, void* user, void* in, size_t len) {
  Pss* pss = static_cast<Pss*>(user);
  switch (reason) {
    case LWS_CALLBACK_FILTER_PROTOCOL_CONNECTION: {
      // Refused upgrades get an HTTP status (the connection is still HTTP here): 404 for
      // another path, 403 for an origin not allowed, 503 when max_sessions are open.
      const std::string uri = header(wsi, WSI_TOKEN_GET_URI);
      unsigned status = 0;
      if (uri != "/ws") status = HTTP_STATUS_NOT_FOUND;
      else if (!originAllowed(header(wsi, WSI_TOKEN_ORIGIN))) status = HTTP_STATUS_FORBIDDEN;
      else if (int(sessions_.size()) >= config_.limits.maxSessions) status = HTTP_STATUS_SERVICE_UNAVAILABLE;
      if (status == 0) return 0;
      ++metrics_.rejectedConnections;
      refuseUpgrade(wsi, status);
      return 1;  // refuse the upgrade
    }
    case LWS_CALLBACK_ESTABLISHED: {
      // Session ids are opaque random numbers (53 bits: exact in JSON): they tell nothing about
      // other sessions, and no message takes one, so guessing one gains nothing.
      uint64_t id = 0;
      while (id == 0 || sessionIds_.count(id)) id = ((uint64_t(idRandom_()) << 32) | idRandom_()) >> 11;
      sessionIds_.insert(id);
      auto session = std::make_shared<Session>(id, context_, header(wsi, WSI_TOKEN_ORIGIN));
      sessions_[wsi] = session;
      ++metrics_.sessions;
      ++metrics_.sessionsTotal;
      scheduler_->add(session);
      return 0;
    }
    case LWS_CALLBACK_RECEIVE: {
      auto it = sessions_.find(wsi);
      if (it == sessions_.end()) return -1;
      if (!pss->rx) pss->rx = new std::string();
      pss->rxBytes += len;
      if (pss->rxBytes > config_.limits.maxMessageBytes) pss->rxTooLarge = true;
      if (!pss->rxTooLarge) pss->rx->append(static_cast<const char*>(in), len);
      if (!lws_is_final_fragment(wsi) || lws_remaining_packet_payload(wsi) > 0) return 0;
      const std::shared_ptr<Session>& s = it->second;
      if (pss->rxTooLarge) s->onTooLarge(pss->rxBytes);
      else if (lws_frame_is_binary(wsi)) s->onBinary(*pss->rx);
      else s->onText(*pss->rx);
      pss->rx->clear();
      pss->rxBytes = 0;
      pss->rxTooLarge = false;
      if (!pss->rxPaused && s->queuedTextBytes() > Session::kMaxQueuedTextBytes) {
        pss->rxPaused = true;  // TCP pushes back on the sender until it reads its answers
        lws_rx_flow_control(wsi, 0);
        ++metrics_.rxPauses;
      }
      return 0;
    }
    case LWS_CALLBACK_SERVER_WRITEABLE: {
      auto it = sessions_.find(wsi);
      if (it == sessions_.end()) return 0;
      OutMessage m;
      if (!it->second->popOutgoing(m)) return 0;
      const int n = lws_write(wsi, m.bytes.data() + kWirePadding, m.size(), m.binary ? LWS_WRITE_BINARY : LWS_WRITE_TEXT);
      if (n < int(m.size())) return -1;
      it->second->onWritten(m);
      if (pss->rxPaused && it->second->queuedTextBytes() < Session::kMaxQueuedTextBytes / 4) {
        pss->rxPaused = false;
        lws_rx_flow_control(wsi, 1);
      }
      if (it->second->hasOutgoing()) lws_callback_on_writable(wsi);
      return 0;
    }
    case LWS_CALLBACK_EVENT_WAIT_CANCELLED: {
      for (auto& [w, s] : sessions_)
        if (s->hasOutgoing()) lws_callback_on_writable(w);
      return 0;
    }
    case LWS_CALLBACK_CLOSED: {
      auto it = sessions_.find(wsi);
      if (it != sessions_.end()) {
        it->second->onClosed();
        scheduler_->remove(it->second->id());
        sessionIds_.erase(it->second->id());
        sessions_.erase(it);
        --metrics_.sessions;
      }
      delete pss->rx;
      pss->rx = nullptr;
      return 0;
    }
    case LWS_CALLBACK_FILTER_HTTP_CONNECTION: {
      // libwebsockets collapses ".." in the URI; this refuses what it does not see: a
      // symlink inside the web root that leads out of it.
      const std::string uri = header(wsi, WSI_TOKEN_GET_URI);
      if (!webFileAllowed(uri)) {
        ++metrics_.rejectedConnections;
        lws_return_http_status(wsi, HTTP_STATUS_FORBIDDEN, nullptr);
        return 1;
      }
      return 0;
    }
    case LWS_CALLBACK_HTTP: {
      const std::string uri = header(wsi, WSI_TOKEN_GET_URI);
      std::string body;
      const char* type = "text/plain; version=0.0.4";
      if (uri == "/metrics") {
        body = metricsText();
      } else if (uri == "/healthz") {
        body = healthText();
        type = "application/json";
      } else {
        return lws_return_http_status(wsi, HTTP_STATUS_NOT_FOUND, nullptr) ? -1 : lws_http_transaction_completed(wsi);
      }
      uint8_t buf[LWS_PRE + 1024];
      uint8_t *start = buf + LWS_PRE, *p = start, *end = buf + sizeof(buf) - 1;
      if (lws_add_http_common_headers(wsi, HTTP_STATUS_OK, type, body.size(), &p, end)) return 1;
      if (lws_finalize_write_http_header(wsi, start, &p, end)) return 1;
      pss->httpBody = new std::string(std::string(LWS_PRE, '\0') + body);
      pss->httpType = type;
      lws_callback_on_writable(wsi);
      return 0;
    }
    case LWS_CALLBACK_HTTP_WRITEABLE: {
      if (!pss || !pss->httpBody) break;
      std::string* body = pss->httpBody;
      pss->httpBody = nullptr;
      const size_t n = body->size() - LWS_PRE;
      const int written = lws_write(wsi, reinterpret_cast<unsigned char*>(body->data()) + LWS_PRE, n, LWS_WRITE_HTTP_FINAL);
      delete body;
      if (written < int(n)) return -1;
      return lws_http_transaction_completed(wsi) ? -1 : 0;
    }
    case LWS_CALLBACK_HTTP_DROP_PROTOCOL:
    case LWS_CALLBACK_CLOSED_HTTP:
      if (pss) {
        delete pss->httpBody;
        pss->httpBody = nullptr;
      }
      break;
    default: break;
  }
  return lws_callback_http_dummy(wsi, lws_callback_reasons(reason), user, in, len);
}

std::string Server::healthText() const {
  std::ostringstream s;
  s << "{\"status\": \"ok\", \"version\": \"" << kVersion << "\", \"protocol\": " << kProtocolVersion
    << ", \"isa\": \"" << isaName(activeIsa()) << "\", \"sessions\": " << metrics_.sessions.load() << ", \"uptime_s\": "
    << std::chrono::duration<double>(std::chrono::steady_clock::now() - started_).count() << "}\n";
  return s.str();
}

std::string Server::metricsText() const {
  std::ostringstream s;
  const auto gauge = [&](const char* name, const char* help, double v) {
    s << "# HELP " << name << " " << help << "\n# TYPE " << name << " gauge\n" << name << " " << v << "\n";
  };
  const auto counter = [&](const char* name, const char* help, uint64_t v) {
    s << "# HELP " << name << " " << help << "\n# TYPE " << name << " counter\n" << name << " " << v << "\n";
  };
  gauge("raystream_sessions", "Open WebSocket sessions.", double(metrics_.sessions.load()));
  counter("raystream_sessions_total", "Sessions opened since start.", metrics_.sessionsTotal.load());
  counter("raystream_connections_rejected_total",
          "Connections refused (WebSocket path, origin, session limit; HTTP paths leaving the web root).",
          metrics_.rejectedConnections.load());
  counter("raystream_rx_pauses_total", "Times the server stopped reading a client whose answers piled up.",
          metrics_.rxPauses.load());
  s << "# HELP raystream_frames_total Frames rendered and queued, by quality.\n# TYPE raystream_frames_total counter\n"
    << "raystream_frames_total{quality=\"full\"} " << metrics_.framesFull.load() << "\n"
    << "raystream_frames_total{quality=\"coarse\"} " << metrics_.framesCoarse.load() << "\n"
    << "raystream_frames_total{quality=\"path\"} " << metrics_.framesPath.load() << "\n"
    << "# HELP raystream_frames_cancelled_total Refinement frames dropped for a newer camera.\n"
    << "# TYPE raystream_frames_cancelled_total counter\n"
    << "raystream_frames_cancelled_total " << metrics_.framesCancelled.load() << "\n";
  counter("raystream_tiles_sent_total", "Binary tile messages written.", metrics_.tilesSent.load());
  counter("raystream_bytes_sent_total", "WebSocket payload bytes written.", metrics_.bytesSent.load());
  counter("raystream_messages_received_total", "Client messages received.", metrics_.messagesReceived.load());
  counter("raystream_errors_total", "Error messages sent to clients.", metrics_.errors.load());
  s << metrics_.renderSeconds.text("raystream_frame_render_seconds", "Time to render a frame.");
  s << metrics_.encodeSeconds.text("raystream_frame_encode_seconds", "Time to encode a frame's tiles.");
  s << metrics_.latencySeconds.text("raystream_frame_latency_seconds",
                                    "From a camera message to the last tile of its frame written.");
  gauge("raystream_data_bytes", "Memory of loaded data sets.", double(data_.bytes()));
  gauge("raystream_accel_bytes", "Memory of acceleration structures.", double(accel_.bytes()));
  gauge("raystream_memory_budget_bytes", "Budget for data sets and acceleration structures.",
        double(context_.memoryBudget));
  gauge("raystream_process_resident_bytes", "Resident memory of the server process.", double(residentBytes()));
  {
    // Out-of-core volumes (data/bricked_volume.h): their brick caches, summed.
    BrickCacheStats b;
    int64_t volumes = 0;
    for (const auto& v : data_.bricked()) {
      const BrickCacheStats c = v->stats();
      ++volumes;
      b.budget += c.budget;
      b.bytes += c.bytes;
      b.resident += c.resident;
      b.loads += c.loads;
      b.evictions += c.evictions;
      b.refused += c.refused;
      b.failures += c.failures;
      b.readBytes += c.readBytes;
      b.loadSeconds += c.loadSeconds;
    }
    gauge("raystream_bricked_volumes", "Out-of-core (bricked) volumes loaded.", double(volumes));
    gauge("raystream_brick_cache_bytes", "Bricks resident (points and trees) over all out-of-core volumes.", double(b.bytes));
    gauge("raystream_brick_cache_budget_bytes", "Their budgets, summed.", double(b.budget));
    gauge("raystream_bricks_resident", "Bricks resident.", double(b.resident));
    counter("raystream_brick_loads_total", "Bricks read from disk.", b.loads);
    counter("raystream_brick_evictions_total", "Bricks dropped for others of higher priority.", b.evictions);
    counter("raystream_brick_refused_total", "Brick reads refused: no room under the budget.", b.refused);
    counter("raystream_brick_failures_total", "Bricks that could not be read (damaged files).", b.failures);
    counter("raystream_brick_read_bytes_total", "Compressed bytes of bricks read.", b.readBytes);
  }
  s << "# HELP raystream_process_cpu_seconds_total User and system CPU time of the server process.\n"
       "# TYPE raystream_process_cpu_seconds_total counter\nraystream_process_cpu_seconds_total "
    << cpuSeconds() << "\n";
  return s.str();
}

}  // namespace rs
