#include "net/session.h"


#include <variant>

#include <algorithm>
#include <condition_variable>
#include <thread>
#include <cmath>

#include "accel/pyramid_cache.h"
#include "accel/tree_store.h"
#include "data/data_set.h"
#include "data/summary.h"
#include "data/bricked_volume.h"
#include "render/bricked_renderer.h"
#include "render/frame_renderer.h"
#include "render/kernels/grid/grid_factory.h"
#include "render/scene_json.h"
#include "util/base64.h"
#include "util/format.h"
#include "net/replies.h"
#include "util/json_reader.h"

namespace rs {
namespace {

using nlohmann::json;

std::vector<uint8_t> wireBytes(const void* data, size_t n) {
  std::vector<uint8_t> b(kWirePadding + n);
  std::memcpy(b.data() + kWirePadding, data, n);
  return b;
}

}  // namespace

Session::Session(uint64_t id, ServerContext& ctx, std::string origin)
    : id_(id), ctx_(ctx), origin_(std::move(origin)) {
  stream_ = {ctx.config.stream, ctx.config.progressive, ctx.config.screenInterpolation, ctx.config.budget};
}

// ---- service thread ----------------------------------------------------------------------

void Session::queueJsonLocked(const json& j) {
  const std::string s = j.dump(-1, ' ', false, json::error_handler_t::replace);
  OutMessage m;
  m.bytes = wireBytes(s.data(), s.size());
  textBytes_ += m.size();
  out_.push_back(std::move(m));
}

void Session::sendJson(const json& j) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (closed_) return;
    queueJsonLocked(j);
  }
  ctx_.wakeNetwork();
}


void Session::sendError(const std::string& code, const std::string& message, const std::string& field,
                        const std::string& request) {
  std::lock_guard<std::mutex> lock(mutex_);
  sendErrorLocked(code, message, field, request);
}

void Session::sendErrorLocked(const std::string& code, const std::string& message, const std::string& field,
                              const std::string& request) {
  ++ctx_.metrics.errors;
  if (!closed_) queueJsonLocked(errorJson(code, ctx_.access.hidePaths(message), field, request));
  ctx_.wakeNetwork();
}

void Session::onBinary(const std::string& bytes) {
  ++ctx_.metrics.messagesReceived;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!helloDone_) {
      sendErrorLocked("not_authenticated", "send 'hello' first", "type", "depth_bound");
      return;
    }
  }
  if (bytes.size() < 4 || std::memcmp(bytes.data(), "RSDB", 4) != 0)
    return sendError("bad_message", "the only binary client message is a depth bound, starting with \"RSDB\"", "",
                     "");
  auto bound = std::make_shared<DepthBound>();
  DepthBoundError err;
  const size_t maxPixels = size_t(ctx_.config.limits.maxWidth) * size_t(ctx_.config.limits.maxHeight);
  if (!decodeDepthBound(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size(), maxPixels, *bound, err))
    return sendError("invalid_field", err.message, err.field, "depth_bound");
  {
    std::lock_guard<std::mutex> lock(mutex_);
    // A new bound for the camera already shown at full quality (particles moved): render it
    // again. A camera shown at a budget rung is refined anyway, then with this bound.
    // (While a frame of it renders, the worker checks the bound afterwards.)
    if (camera_ && camera_->seq == bound->seq && shownSeq_ == bound->seq && shownRung_ == 0 && !renderingCamera_)
      fullRequested_ = true;
    if (bound->width == 0) bound_.reset();
    else bound_ = std::move(bound);
  }
  ctx_.wakeWorkers();
}

void Session::onTooLarge(size_t bytes) {
  sendError("too_large",
            "message of " + std::to_string(bytes) + " bytes exceeds the limit of " +
                std::to_string(ctx_.config.limits.maxMessageBytes),
            "", "");
}

void Session::onText(const std::string& text) {
  ++ctx_.metrics.messagesReceived;
  json raw;
  try {
    checkJsonNesting(text);
    raw = json::parse(text);
  } catch (const json::exception& e) {  // syntax errors, and numbers beyond double (1e999)
    return sendError("bad_json", std::string("message is not valid JSON: ") + e.what(), "", "");
  } catch (const Error& e) {
    return sendError("bad_json", std::string("message refused: ") + e.what(), "", "");
  }
  std::string type;
  try {
    type = parseRequestType(raw);
    if (type != "hello") {
      std::lock_guard<std::mutex> lock(mutex_);
      if (!helloDone_) throw ProtocolError("not_authenticated", "send 'hello' first", "type");
    }
    Request request = parseRequest(raw, ctx_.config.limits);
    std::visit([&](auto& r) { handle(r); }, request);
  } catch (const ProtocolError& e) {
    sendError(e.code(), e.what(), e.field(), type);
  } catch (const FieldError& e) {  // the JSON readers' errors name their field
    sendError("invalid_field", e.what(), e.field(), type);
  } catch (const Error& e) {
    sendError("invalid_field", e.what(), "", type);
  } catch (const std::exception& e) {
    // Nothing may throw through the libwebsockets callback: report it, keep the session.
    sendError("internal", std::string("internal error: ") + e.what(), "", type);
  }
}

// ---- requests (service thread; parsed by net/requests.h) ---------------------------------

template <class Change>
void Session::changeState(StateNeeded needed, Change&& change) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (needed == StateNeeded::kScene && !sceneReady_ && !pendingOpen_ && !opening_)
      throw ProtocolError("no_scene", "open a scene first", "type");
    if (needed == StateNeeded::kCamera && !camera_) throw ProtocolError("no_camera", "send 'set_camera' first", "type");
    change();
  }
  ctx_.wakeWorkers();
}

void Session::handle(HelloRequest& r) {
  const ServerConfig& cfg = ctx_.config;
  const TokenGrant* grant = nullptr;
  if (r.token) {
    for (const TokenGrant& g : cfg.tokens)
      if (g.token == *r.token) grant = &g;
    if (!grant) throw ProtocolError("not_authenticated", "token: not a valid token", "token");
  } else if (cfg.authIsRequired()) {
    throw ProtocolError("not_authenticated", "token: this server requires a token", "token");
  }
  StreamState stream;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    helloDone_ = true;
    grant_ = grant;
    stream = stream_;
  }
  sendJson(welcomeJson(cfg, id_, ctx_.access.scenes(grant), ctx_.access.datasets(grant), stream));
}

void Session::handle(PingRequest& r) { sendJson(pongJson(r.t)); }

void Session::handle(OpenRequest& r) {
  const TokenGrant* grant;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    grant = grant_;
  }
  if (r.sceneName) {
    r.scene = ctx_.access.scene(*r.sceneName, grant);
    if (int(r.scene.objects.size()) > ctx_.config.limits.maxObjects)
      throw ProtocolError("limit", "scene.objects: more objects than the server allows", "scene.objects");
  } else {
    ctx_.access.resolveScene(r.scene, grant);
  }
  changeState(StateNeeded::kNothing, [&] {
    pendingOpen_ = std::make_pair(std::move(r.scene), r.viewport);
    pendingParams_.clear();
    path_.reset();
  });
}

void Session::handle(CameraRequest& r) {
  changeState(StateNeeded::kNothing, [&] {
    if (camera_) previousCameraAt_ = camera_->at;
    camera_ = r;
    // A refinement of the camera before is being rendered: drop it, this one goes first.
    if (refining_) cancelRender_.store(true);
  });
}

void Session::handle(ParamsRequest& r) {
  changeState(StateNeeded::kScene,
              [&] { pendingParams_.push_back({{"object", r.object}, {"params", std::move(r.params)}}); });
}

void Session::handle(StreamRequest& r) {
  StreamState before;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    before = stream_;
  }
  const StreamState s = applyStream(before, r);
  const bool newImage = s.screenInterpolation != before.screenInterpolation;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stream_ = s;
    if (newImage) fullRequested_ = true;  // a new image of the current camera
    resendAll_ = true;  // the client's tiles were in another encoding
  }
  json answer = streamJson(s);
  answer["type"] = "stream";
  sendJson(answer);
  if (newImage) ctx_.wakeWorkers();
}

void Session::handle(FrameRequest& r) {
  changeState(StateNeeded::kCamera, [&] {
    fullRequested_ = true;
    if (r.all) resendAll_ = resendEmpty_ = true;
  });
}

void Session::handle(PathRequest& r) {
  changeState(StateNeeded::kScene, [&] { path_ = std::move(r); });
}

void Session::handle(SummaryRequest& r) {
  changeState(StateNeeded::kScene, [&] { pendingSummaries_.push_back(r); });
}

void Session::handle(PlayRequest& r) {
  changeState(StateNeeded::kScene, [&] { pendingPlay_ = r; });
}

void Session::handle(StatsRequest&) { sendJson(statsJson(ctx_.metrics, ctx_.accel, ctx_.data)); }

void Session::handle(TraceRequest& r) {
  changeState(StateNeeded::kScene, [&] { pendingTraces_.push_back(std::move(r)); });
}

void Session::handle(ParticlesRequest& r) {
  changeState(StateNeeded::kScene, [&] { pendingTraces_.push_back(std::move(r)); });
}

void Session::handle(PickRequest& r) {
  changeState(StateNeeded::kScene, [&] { pendingTraces_.push_back(std::move(r)); });
}

void Session::handle(LightsRequest& r) {
  // Through the parameters' queue: applied in order with set_params, between frames.
  changeState(StateNeeded::kScene, [&] { pendingParams_.push_back({{"lights", std::move(r.lights)}}); });
}

void Session::handle(SliceRequest& r) {
  changeState(StateNeeded::kScene, [&] { pendingTraces_.push_back(std::move(r)); });
}

bool Session::popOutgoing(OutMessage& m) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (out_.empty()) return false;
  m = std::move(out_.front());
  out_.pop_front();
  if (!m.binary) textBytes_ -= m.size();
  return true;
}

size_t Session::queuedTextBytes() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return textBytes_;
}

void Session::onWritten(const OutMessage& m) {
  ctx_.metrics.bytesSent += m.size();
  if (m.binary) ++ctx_.metrics.tilesSent;
  if (!m.lastOfFrame) return;
  if (m.timed) ctx_.metrics.latencySeconds.observe(std::chrono::duration<double>(Clock::now() - m.requested).count());
  {
    std::lock_guard<std::mutex> lock(mutex_);
    --framesQueued_;
  }
  ctx_.wakeWorkers();  // room for the next frame
}

bool Session::hasOutgoing() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return !out_.empty();
}

void Session::onClosed() {
  std::lock_guard<std::mutex> lock(mutex_);
  closed_ = true;
  if (refining_) cancelRender_.store(true);  // nobody waits for it
  out_.clear();
  textBytes_ = 0;
}

// ---- workers -----------------------------------------------------------------------------

bool Session::needsWork(Clock::time_point now, Clock::time_point& wakeAt) const {
  std::lock_guard<std::mutex> lock(mutex_);
  if (closed_) return false;
  if (pendingOpen_ || !pendingParams_.empty()) return true;
  if (sceneReady_ && (!pendingSummaries_.empty() || !pendingTraces_.empty() || pendingPlay_)) return true;
  if (!sceneReady_ || framesQueued_ >= kMaxQueuedFrames) return false;
  const auto minInterval = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(1.0 / ctx_.config.limits.maxFps));
  if (path_) {  // path frames too are at most limits.max_fps
    const Clock::time_point ready = lastRender_ + minInterval;
    if (now >= ready) return true;
    wakeAt = std::min(wakeAt, ready);
    return false;
  }
  if (!camera_) return false;
  bool playDue = false;
  if (play_) {
    Clock::time_point next = Clock::time_point::max();
    playDue = play_->due(now, &next, nullptr) != play_->shown;
    if (!playDue) wakeAt = std::min(wakeAt, next);
  }
  const bool fresh =
      !haveRendered_ || camera_->seq != renderedSeq_ || fullRequested_ || paramsChanged_ || playDue;
  const bool refine = haveRendered_ && renderedRung_ > 0;
  if (!fresh && !refine && bricksWaiting_ && camera_->seq == bricksSeq_) {
    // A full frame lacked bricks: again once one arrived, polled.
    const Clock::time_point ready =
        lastRender_ + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double, std::milli>(kBrickRefreshMs));
    if (now >= ready && bricksGenerationLocked() != bricksGeneration_) return true;
    wakeAt = std::min(wakeAt, std::max(ready, now + std::chrono::milliseconds(20)));
    return false;
  }
  if (!fresh && !refine) return false;
  Clock::time_point ready = lastRender_ + minInterval;
  // Budget frames refine at once in steps; the last step (full quality, the costly one)
  // waits until the camera rested refine_after_ms, as the fixed coarse frames do.
  if (!fresh && refine && nextRefineRung_ == 0) {
    ready = std::max(ready, camera_->at + std::chrono::duration_cast<Clock::duration>(
                                              std::chrono::duration<double, std::milli>(ctx_.config.refineAfterMs)));
  }
  if (now >= ready) return true;
  wakeAt = std::min(wakeAt, ready);
  return false;
}

void Session::work() {
  // 1. A new scene.
  std::optional<std::pair<SceneDesc, std::optional<std::array<int, 2>>>> open;
  std::vector<json> params;
  std::vector<SummaryRequest> summaries;
  std::vector<std::variant<TraceRequest, ParticlesRequest, PickRequest, SliceRequest>> traces;
  std::optional<PlayRequest> playRequest;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (closed_) return;
    open.swap(pendingOpen_);
    if (open) opening_ = true;
    if (!open) params.swap(pendingParams_);
    // The first frame of a scene goes before its summaries (the page shows the data first).
    const bool firstFrameDue = camera_ && !haveRendered_ && framesQueued_ < kMaxQueuedFrames;
    if (!open && params.empty() && sceneReady_ && !firstFrameDue) {
      summaries.swap(pendingSummaries_);
      traces.swap(pendingTraces_);
    }
    if (!open && params.empty() && summaries.empty() && traces.empty() && sceneReady_) playRequest.swap(pendingPlay_);
  }
  if (open) {
    openScene(std::move(open->first), open->second);
    std::vector<SummaryRequest> orphans;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      opening_ = false;
      if (!sceneReady_) {  // the open failed and there is no scene: nothing to answer with
        orphans.swap(pendingSummaries_);
        pendingParams_.clear();
        pendingTraces_.clear();
        path_.reset();
      }
    }
    for (size_t i = 0; i < orphans.size(); ++i)
      sendError("no_scene", "the scene failed to open", "type", "get_summary");
    return;
  }
  if (!params.empty()) {
    applyParams(params);
    return;
  }
  if (!summaries.empty() || !traces.empty()) {
    for (const SummaryRequest& r : summaries) sendSummary(r);
    for (const auto& q : traces) {
      if (const auto* t = std::get_if<TraceRequest>(&q)) sendTracks(*t);
      else if (const auto* p = std::get_if<ParticlesRequest>(&q)) sendParticles(*p);
      else if (const auto* k = std::get_if<PickRequest>(&q)) sendPick(*k);
      else sendSlice(std::get<SliceRequest>(q));
    }
    return;
  }
  if (playRequest) {
    startPlayback(*playRequest);
    return;
  }
  // 2. The next frame of a camera path, else the latest camera.
  std::optional<CameraDesc> pathCamera;
  json pathId;
  size_t pathIndex = 0, pathCount = 0;
  int pathW = 0, pathH = 0;
  std::optional<CameraRequest> cam;
  std::shared_ptr<const DepthBound> bound;
  bool resend = false, resendEmpty = false;
  bool refinement = false;
  int previousRung = 0;
  int rung = 0;             // kChooseRung: the budget picks
  bool legacyCoarse = false;
  BudgetSettings budget;
  int playObject = -1, playStep = -1;
  bool playEnded = false;
  StreamSettings stream;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (closed_ || !sceneReady_ || framesQueued_ >= kMaxQueuedFrames) return;
    stream = stream_.stream;
    budget = stream_.budget;
    resend = resendAll_;
    resendEmpty = resendEmpty_;
    resendAll_ = resendEmpty_ = false;
    if (path_) {
      pathCamera = path_->cameras[path_->next];
      pathId = path_->id;
      pathIndex = path_->next;
      pathCount = path_->cameras.size();
      pathW = path_->width;
      pathH = path_->height;
      if (++path_->next >= path_->cameras.size()) path_.reset();
    } else if (camera_) {
      cam = camera_;
      const bool fresh = !haveRendered_ || camera_->seq != renderedSeq_;
      // Bricks arrived for the full frame of a resting camera: render it again.
      if (!fresh && bricksWaiting_ && camera_->seq == bricksSeq_ && renderedRung_ == 0 &&
          bricksGenerationLocked() != bricksGeneration_)
        fullRequested_ = true;
      if (budget.active()) {
        // Frames under a time budget: a new camera (moving, or the first after a pause)
        // gets what the budget allows, a resting one the next refinement step.
        // A new camera goes first even when the one before had asked for a full frame.
        if (fresh || (paramsChanged_ && !fullRequested_)) rung = kChooseRung;
        else if (fullRequested_) rung = 0;
        else rung = renderedRung_ > 0 ? nextRefineRung_ : 0;
      } else {
        // Moving: another camera arrived shortly before this one.
        const bool moving = fresh && !fullRequested_ && previousCameraAt_ != Clock::time_point{} &&
                            camera_->at - previousCameraAt_ <
                                std::chrono::duration<double, std::milli>(ctx_.config.refineAfterMs);
        legacyCoarse = stream_.progressive && moving;
        rung = legacyCoarse ? kLegacyCoarseRung : 0;
      }
      // Full quality needs the client's bound of this very camera; budget frames take the
      // newest bound of the viewport (the one before during motion: approximate, replaced
      // by the full frame once the camera rests).
      if (bound_ && bound_->width == camera_->width && bound_->height == camera_->height &&
          (bound_->seq == camera_->seq || rung != 0))
        bound = bound_;
      if (play_) {
        const Clock::time_point now = Clock::now();
        const int step = play_->due(now, nullptr, &playEnded);
        if (step != play_->shown) {
          play_->shown = step;
          play_->shownAt = now;
          playObject = play_->object;
          playStep = step;
          if (playEnded) play_.reset();
        } else {
          playEnded = false;
        }
      }
      // Frames of a camera rendered before (refinements, new parameters, a full frame with
      // the client's bound) are dropped when the next camera arrives.
      refinement = budget.active() && !fresh;
      paramsChanged_ = false;
      refining_ = refinement;
      renderingCamera_ = true;
      cancelRender_.store(false);
      previousRung = renderedRung_;
      fullRequested_ = false;
      renderedSeq_ = camera_->seq;
      renderedRung_ = rung == kChooseRung ? kBudgetRungs - 1 : rung;  // set again once chosen
      nextRefineRung_ = 0;
      haveRendered_ = true;
    }
    lastRender_ = Clock::now();
  }
  if (resend) history_.clear(resendEmpty);
  if (playStep >= 0 && scene_->desc.objects[size_t(playObject)].timeStep != playStep) {
    scene_->desc.objects[size_t(playObject)].timeStep = playStep;
    ++descVersion_;
  }
  try {
    if (pathCamera) {
      const Camera camera = resolveCamera(*pathCamera, scene_->bounds, pathW, pathH);
      json extra = {{"path", {{"id", pathId}, {"index", pathIndex}, {"count", pathCount}}}};
      if (pathIndex == 0) history_.clear();
      renderAndQueue(camera, 0, FrameQuality{}, extra, std::nullopt, nullptr, {}, false, true);
      ++ctx_.metrics.framesPath;
      if (pathIndex + 1 == pathCount) sendJson({{"type", "path_done"}, {"id", pathId}, {"frames", pathCount}});
    } else if (cam) {
      const FrameBudget::Scene budgetScene = budgetSceneFor(*cam);
      if (rung == kChooseRung) rung = budgetModel_.choose(budget, cam->width, cam->height, budgetScene);
      FrameQuality quality = budgetModel_.rungQuality(rung, budgetScene);
      if (quality.sameAsFull()) quality = FrameQuality{};  // rung 1 with nothing to drop
      if (legacyCoarse) quality.pyramidLevel = 0;  // the fixed coarse frames: scale 2, MIP 32 levels
      const int w = scaledSize(cam->width, quality.scale), h = scaledSize(cam->height, quality.scale);
      const Camera camera = Camera::fromMatrices(cam->modelview, cam->projection, w, h);
      DepthBound scaledBound;
      if (bound && (w != bound->width || h != bound->height)) {
        // A frame pixel covers several viewport pixels: the nearest bound among them.
        scaledBound.width = w;
        scaledBound.height = h;
        scaledBound.depth.resize(size_t(w) * size_t(h));
        for (int y = 0; y < h; ++y) {
          const int y0 = int(int64_t(y) * bound->height / h), y1 = std::max(y0 + 1, int(int64_t(y + 1) * bound->height / h));
          for (int x = 0; x < w; ++x) {
            const int x0 = int(int64_t(x) * bound->width / w), x1 = std::max(x0 + 1, int(int64_t(x + 1) * bound->width / w));
            float d = std::numeric_limits<float>::infinity();
            for (int sy = y0; sy < std::min(y1, bound->height); ++sy)
              for (int sx = x0; sx < std::min(x1, bound->width); ++sx)
                d = std::min(d, bound->depth[size_t(sy) * size_t(bound->width) + size_t(sx)]);
            scaledBound.depth[size_t(y) * size_t(w) + size_t(x)] = d;
          }
        }
      }
      json chosen = {{"rung", quality.rung},
                     {"scale", quality.scale},
                     {"mip_levels", quality.mipLevels},
                     {"pyramid_level", quality.pyramidLevel}};
      if (budget.targetFps > 0.0) chosen["budget_ms"] = 1000.0 / budget.targetFps;
      if (budget.active()) chosen["predicted_ms"] = budgetModel_.predictMs(quality.rung, cam->width, cam->height);
      json extra = {{"viewport", {cam->width, cam->height}}, {"chosen", chosen}};
      // The error is estimated with the frame's own slope (the first frame has no other).
      auto estimate = [&](const Frame& frame, json& header) {
        // Budget frames keep the slope current; full frames are measured for the first prior only.
        if (!quality.full() || budgetModel_.slope() < 0.0) budgetModel_.observeFrame(frame, double(cam->width) / double(w));
        header["estimated_error"] = budgetModel_.estimatedError(quality.rung, budgetScene);
        if (budget.active() && !quality.full())
          header["chosen"]["error_source"] = budgetModel_.calibrated(quality.rung) ? "measured" : "prior";
      };
      RenderedFrame rendered = renderAndQueue(camera, cam->seq, quality, extra, cam->at,
                                              bound ? (scaledBound.width ? &scaledBound : bound.get()) : nullptr,
                                              estimate, refinement);
      if (rendered.frame.stats.cancelled) {  // a new camera came: it is rendered next
        std::lock_guard<std::mutex> lock(mutex_);
        refining_ = false;
        renderingCamera_ = false;
        if (renderedSeq_ == cam->seq) renderedRung_ = previousRung;
        ++ctx_.metrics.framesCancelled;
        return;
      }
      budgetModel_.observeCost(quality.rung, w * h, rendered.frame.stats.ms + rendered.encodeMs);
      // The error of budget frames, measured when the same camera reaches full quality.
      if (calibrationSeq_ != cam->seq) {
        calibrationFrames_.clear();
        calibrationSeq_ = cam->seq;
      }
      if (quality.full()) {
        for (auto& [r, f] : calibrationFrames_) budgetModel_.calibrate(r, upsampledError(f, rendered.frame));
        calibrationFrames_.clear();
      } else if (calibrationFrames_.size() < size_t(kBudgetRungs) && !calibrationFrames_.count(quality.rung)) {
        calibrationFrames_.emplace(quality.rung, std::move(rendered.frame));
      }
      {
        std::lock_guard<std::mutex> lock(mutex_);
        refining_ = false;
        renderingCamera_ = false;
        if (quality.full()) {
          bricksWaiting_ = rendered.missingBricks > 0;
          bricksSeq_ = cam->seq;
          bricksGeneration_ = rendered.bricksGeneration;
        }
        shownRung_ = quality.rung;
        shownSeq_ = cam->seq;
        // The client's bound of this camera arrived while its full frame was rendered
        // without it: render it again with the bound.
        if (quality.full() && bound_ && bound_ != bound && bound_->seq == cam->seq && camera_ &&
            camera_->seq == cam->seq)
          fullRequested_ = true;
        if (renderedSeq_ == cam->seq) {
          renderedRung_ = quality.rung;
          // Refinement steps that end before full quality is due (refine_after_ms of rest).
          const double restMs = std::chrono::duration<double, std::milli>(Clock::now() - cam->at).count();
          nextRefineRung_ = quality.rung > 0 && budget.active()
                                ? budgetModel_.refineStep(quality.rung, cam->width, cam->height,
                                                          ctx_.config.refineAfterMs - restMs)
                                : 0;
        }
      }
      (quality.full() ? ctx_.metrics.framesFull : ctx_.metrics.framesCoarse)++;
      if (playEnded) stopPlayback(true);
    }
  } catch (const Error& e) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      refining_ = false;
      renderingCamera_ = false;
    }
    sendError("render_failed", e.what(), "", pathCamera ? "render_path" : "set_camera");
  }
}

namespace {

// The frame header's "bricks" (null without bricked objects): what the cut drew and lacked,
// and the caches; missing and generation (per bricked data set, the oldest cut's) for the refresh.
json brickFrameJson(const std::vector<const ObjectRenderer*>& objects, int& missing, uint64_t& generation) {
  std::map<const BrickedVolume*, uint64_t> seen;
  int regions = 0, finest = -1, coarsest = -1;
  missing = 0;
  for (const ObjectRenderer* o : objects) {
    const auto* b = dynamic_cast<const BrickedRenderer*>(o);
    if (!b) continue;
    const BrickFrameStats st = b->lastFrame();
    missing += st.missing;
    regions += st.instances;
    if (st.finestLevel >= 0) finest = finest < 0 ? st.finestLevel : std::min(finest, st.finestLevel);
    coarsest = std::max(coarsest, st.coarsestLevel);
    auto [it, fresh] = seen.emplace(&b->bricks(), st.generation);
    if (!fresh) it->second = std::min(it->second, st.generation);
  }
  generation = 0;
  if (seen.empty()) return nullptr;
  uint64_t bytes = 0, budget = 0, loads = 0, evictions = 0, refused = 0;
  int64_t resident = 0, queued = 0;
  for (const auto& [v, g] : seen) {
    generation += g;
    const BrickCacheStats c = v->stats();
    bytes += c.bytes;
    budget += c.budget;
    loads += c.loads;
    evictions += c.evictions;
    refused += c.refused;
    resident += c.resident;
    queued += c.queued;
  }
  return {{"missing", missing}, {"regions", regions},    {"finest_level", finest}, {"coarsest_level", coarsest},
          {"resident", resident}, {"queued", queued},    {"loads", loads},         {"evictions", evictions}, {"refused", refused}, {"cache_bytes", bytes},
          {"cache_budget", budget}};
}

}  // namespace

uint64_t Session::bricksGenerationLocked() const {
  uint64_t g = 0;
  for (const auto& b : bricked_) g += b->generation();
  return g;
}

FrameBudget::Scene Session::budgetSceneFor(const CameraRequest& cam) const {
  FrameBudget::Scene s;
  for (size_t i = 0; i < scene_->desc.objects.size(); ++i) {
    const ObjectDesc& d = scene_->desc.objects[i];
    if (scene_->data[i].volume && !scene_->data[i].bricked && d.mode == RenderMode::kMip && d.mip.levels == 0)
      s.exactMip = true;
    for (int r = 1; r < kBudgetRungs; ++r)
      s.pyramidLevel[size_t(r)] = std::max(s.pyramidLevel[size_t(r)], pyramidLevelFor(i, cam, kBudgetScales[size_t(r)]));
  }
  return s;
}

// The coarsest pyramid level whose cells are no larger than a frame pixel at the object's
// centre (0 for tet meshes, label objects, playback and cameras inside the object's depth).
int Session::pyramidLevelFor(size_t object, const CameraRequest& cam, double scale) const {
  const std::shared_ptr<const Volume>& volume = scene_->data[object].volume;
  const ObjectDesc& d = scene_->desc.objects[object];
  if (!volume || scene_->data[object].bricked || !d.labels.empty() || !d.labelData.empty() || int(object) == stepObject_)
    return 0;
  const int levels = pyramidLevels(*volume);
  if (levels == 0) return 0;
  const Box3d box = volume->bounds();
  const Vec3d centre = volume->worldFromGrid ? Vec3d(*volume->worldFromGrid * Vec4d(box.center(), 1.0)) : box.center();
  const bool perspective = cam.projection[3][3] == 0.0;
  const double zEye = -(cam.modelview * Vec4d(centre, 1.0)).z;
  if (perspective && !(zEye > 0.0)) return 0;
  const int h = scaledSize(cam.height, scale);
  const double p11 = std::abs(cam.projection[1][1]);
  if (!(p11 > 0.0)) return 0;
  const double pixelWorld = (perspective ? 2.0 * zEye : 2.0) / (p11 * double(h));
  double cell = 0.0;  // the largest mean cell edge
  for (int a = 0; a < 3; ++a)
    cell = std::max(cell, (box.hi[a] - box.lo[a]) / double(volume->dims[size_t(a)] - 1));
  if (!(cell > 0.0) || !(pixelWorld > cell)) return 0;
  return std::clamp(int(std::floor(std::log2(pixelWorld / cell))), 0, levels);
}

std::vector<const ObjectRenderer*> Session::objectsFor(const FrameQuality& q, const Camera& camera) {
  std::vector<const ObjectRenderer*> objects = scene_->objects();
  for (size_t i = 0; i < scene_->desc.objects.size(); ++i) {
    const ObjectDesc& d = scene_->desc.objects[i];
    const std::shared_ptr<const Volume>& volume = scene_->data[i].volume;
    // Bricked objects pick their levels by the frame's pixels themselves.
    if (!volume || scene_->data[i].bricked || int(i) == stepObject_ || q.full() || d.mode == RenderMode::kSlice) continue;
    const int mip = d.mode == RenderMode::kMip && d.mip.levels == 0 ? q.mipLevels : 0;
    int level = 0;
    if (q.pyramidLevel > 0) {
      CameraRequest c;
      c.modelview = camera.eyeFromWorld();
      c.projection = camera.clipFromEye();
      c.width = camera.width();
      c.height = camera.height();
      level = pyramidLevelFor(i, c, 1.0);
    }
    if (mip == 0 && level == 0) continue;
    objects[i] = variantRenderer(i, level, mip);
  }
  if (stepObject_ >= 0) {  // playing: the renderer of the object's current step
    const int step = scene_->desc.objects[size_t(stepObject_)].timeStep;
    if (step >= 0 && size_t(step) < stepRenderers_.size() && stepRenderers_[size_t(step)])
      objects[size_t(stepObject_)] = stepRenderers_[size_t(step)].get();
    // Its slices (drawn beside another mode) at the step shown: cheap to make, kept per step.
    const std::vector<size_t> owners = scene_->sliceOwners();
    const auto it = std::find(owners.begin(), owners.end(), size_t(stepObject_));
    if (it != owners.end()) {
      auto& r = stepSliceRenderers_[step];
      if (!r) {
        ObjectDesc d = scene_->desc.objects[size_t(stepObject_)];
        d.timeStep = step;
        r = makeSliceRenderer(*scene_, size_t(stepObject_), d, ctx_.accel);
      }
      objects[scene_->desc.objects.size() + size_t(it - owners.begin())] = r.get();
    }
  }
  return objects;
}

const ObjectRenderer* Session::variantRenderer(size_t i, int level, int mip) {
  const ObjectDesc& d = scene_->desc.objects[i];
  const std::shared_ptr<const Volume>& volume = scene_->data[i].volume;
  const uint64_t key = (uint64_t(i) << 32) | (uint64_t(level) << 16) | uint64_t(mip);
  auto it = variantRenderers_.find(key);
  if (it == variantRenderers_.end()) {
    ObjectDesc v = d;
    v.mip.levels = mip ? mip : d.mip.levels;
    it = variantRenderers_.emplace(key, makeGridLevelRenderer(volume, v, scene_->desc.lights, ctx_.accel, level)).first;
  }
  return it->second.get();
}

// Budget frames will want the pyramid levels and their trees: built with the scene's own
// (a cold open takes longer, the first drag does not stall on a build).
void Session::prepareVariants() {
  for (size_t i = 0; i < scene_->desc.objects.size(); ++i) {
    const ObjectDesc& d = scene_->desc.objects[i];
    const std::shared_ptr<const Volume>& volume = scene_->data[i].volume;
    if (!volume || scene_->data[i].bricked || !d.labels.empty() || !d.labelData.empty() || int(i) == stepObject_ ||
        d.mode == RenderMode::kSlice)
      continue;
    const int mip = d.mode == RenderMode::kMip && d.mip.levels == 0 ? kBudgetMipLevels : 0;
    for (int level = 0; level <= pyramidLevels(*volume); ++level)
      if (level > 0 || mip > 0) variantRenderer(i, level, mip);
  }
}

Session::RenderedFrame Session::renderAndQueue(const Camera& camera, uint32_t seq, const FrameQuality& quality,
                                               const json& extra, std::optional<Clock::time_point> requested,
                                               const DepthBound* bound,
                                               const std::function<void(const Frame&, json&)>& finish,
                                               bool cancellable, bool completeBricks) {
  std::vector<const ObjectRenderer*> objects = objectsFor(quality, camera);
  RenderOptions options;
  if (bound) options.farBound = bound->depth.data();
  StreamSettings stream;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stream = stream_.stream;
    options.screenInterpolation = stream_.screenInterpolation;
  }
  if (cancellable) options.cancel = &cancelRender_;
  RenderedFrame out;
  out.frame = completeBricks && !bricked_.empty() ? renderFrameWithBricks(objects, camera, options, 60.0)
                                                  : renderFrame(objects, camera, options);
  if (out.frame.stats.cancelled) return out;  // nothing sent, the tile history unchanged
  json bricks = brickFrameJson(objects, out.missingBricks, out.bricksGeneration);
  const Frame& frame = out.frame;
  // The tile header's byte holds the scale rounded; the frame message has it exactly.
  const uint8_t scaleByte = uint8_t(std::clamp(std::lround(quality.scale), 1l, 255l));
  const uint32_t frameId = ++frameId_;
  EncodedFrame encoded = encodeFrame(frame, stream, frameId, seq, scaleByte, &history_);
  out.encodeMs = encoded.encodeMs;
  ctx_.metrics.renderSeconds.observe(frame.stats.ms / 1000.0);
  ctx_.metrics.encodeSeconds.observe(encoded.encodeMs / 1000.0);
  json header = {{"type", "frame"},
                 {"frame", frameId},
                 {"seq", seq},
                 {"width", camera.width()},
                 {"height", camera.height()},
                 {"scale", quality.scale},
                 {"quality", quality.full() ? "full" : "coarse"},
                 {"estimated_error", 0.0},
                 {"tiles", encoded.tiles.size()},
                 {"tiles_total", encoded.tilesTotal},
                 {"tile_size", stream.tileSize},
                 {"modelview", matrixJson(camera.eyeFromWorld())},
                 {"projection", matrixJson(camera.clipFromEye())},
                 {"near", camera.zNear()},
                 {"far", camera.zFar()},
                 {"render_ms", frame.stats.ms},
                 {"encode_ms", encoded.encodeMs},
                 {"rays", frame.stats.rays},
                 {"interpolated", frame.stats.interpolatedPixels},
                 {"bytes", encoded.bytes},
                 {"depth_bound", bound != nullptr}};
  header["viewport"] = {camera.width(), camera.height()};
  json times = json::array();
  for (const ObjectDesc& o : scene_->desc.objects) times.push_back(o.timeStep);
  header["time"] = times;
  if (!bricks.is_null()) header["bricks"] = bricks;
  for (auto it = extra.begin(); it != extra.end(); ++it) header[it.key()] = it.value();
  if (finish) finish(frame, header);
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (closed_) return out;
    queueJsonLocked(header);
    if (encoded.tiles.empty()) out_.back().frame = frameId;
    for (auto& t : encoded.tiles) {
      OutMessage m;
      m.binary = true;
      m.frame = frameId;
      m.bytes.resize(kWirePadding + t.size());
      std::memcpy(m.bytes.data() + kWirePadding, t.data(), t.size());
      out_.push_back(std::move(m));
    }
    out_.back().frame = frameId;
    out_.back().lastOfFrame = true;
    if (requested) {
      out_.back().timed = true;
      out_.back().requested = *requested;
    }
    ++framesQueued_;
  }
  ctx_.wakeNetwork();
  return out;
}

void Session::checkBudgetForTrees(const SceneDesc& desc) {
  // Trees not built yet would exceed the budget: refuse before building.
  uint64_t needed = 0;
  for (size_t i = 0; i < scene_->data.size(); ++i)
    if (scene_->data[i].volume) needed += gridTreeBytesEstimate(*scene_->data[i].volume, desc.objects[i]);
  const uint64_t used = ctx_.data.bytes() + ctx_.accel.bytes();
  if (used + needed > ctx_.memoryBudget)
    throw ProtocolError("over_budget", "the scene's acceleration structures need about " + formatBytes(needed) +
                                           "; with " + formatBytes(used) + " in use that exceeds the memory budget of " +
                                           formatBytes(ctx_.memoryBudget));
}

void Session::rebuildRenderers() {
  SceneDesc& desc = scene_->desc;
  checkBudgetForTrees(desc);
  // Trees are shared (AccelCache): progress messages around builds that are not cached.
  const size_t before = ctx_.accel.entries().size();
  const auto start = Clock::now();
  sendJson({{"type", "progress"}, {"stage", "build"}, {"fraction", 0.0}, {"message", "acceleration structures"}});
  // While trees are built, a reporter sends the running build's fraction and an estimate of
  // the time left, every 250 ms (accel/tree_store.h: BuildProgress).
  BuildProgress progress;
  std::mutex reporterMutex;
  std::condition_variable reporterWake;
  bool reporterStop = false;
  std::thread reporter([&] {
    std::unique_lock<std::mutex> lock(reporterMutex);
    while (!reporterWake.wait_for(lock, std::chrono::milliseconds(250), [&] { return reporterStop; })) {
      const uint64_t total = progress.totalCells, done = progress.doneCells;
      if (total == 0 || done == 0) continue;
      const double fraction = std::min(0.99, double(done) / double(total));
      const double ranMs = double(Clock::now().time_since_epoch().count() - progress.startNs) / 1e6;
      const double etaMs = ranMs / fraction * (1.0 - fraction);
      std::string name;
      {
        std::lock_guard<std::mutex> n(progress.mutex);
        name = progress.name;
      }
      sendJson({{"type", "progress"}, {"stage", "build"}, {"fraction", fraction}, {"eta_ms", etaMs},
                {"message", name + ": " + std::to_string(int(fraction * 100)) + " %, about " +
                                std::to_string(int(std::ceil(etaMs / 1000.0))) + " s left"}});
    }
  });
  const auto stopReporter = [&] {
    {
      std::lock_guard<std::mutex> lock(reporterMutex);
      reporterStop = true;
    }
    reporterWake.notify_all();
    if (reporter.joinable()) reporter.join();
  };
  try {
    BuildProgressScope scope(&progress);
    makeRenderers(*scene_, ctx_.accel);
    variantRenderers_.clear();  // budget-frame variants of the old parameters
    calibrationFrames_.clear();  // rendered with the old parameters
    bool budgetActive;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      budgetActive = stream_.budget.active();
    }
    if (budgetActive) prepareVariants();
  } catch (...) {
    stopReporter();
    throw;
  }
  stopReporter();
  const double ms = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
  json done = {{"type", "progress"}, {"stage", "build"}, {"fraction", 1.0}, {"elapsed_ms", ms}};
  done["message"] = std::to_string(ctx_.accel.entries().size() - before) + " structures built";
  if (progress.mapped > 0) done["message"] = done["message"].get<std::string>() + " (" + std::to_string(progress.mapped) + " trees mapped from their stored files)";
  done["trees_built"] = progress.built.load();
  done["trees_mapped"] = progress.mapped.load();
  sendJson(done);
}

void Session::openScene(SceneDesc desc, std::optional<std::array<int, 2>> viewport) {
  const auto start = Clock::now();
  try {
    sendJson({{"type", "progress"}, {"stage", "load"}, {"fraction", 0.0}, {"message", "loading data"}});
    const uint64_t used = ctx_.data.bytes() + ctx_.accel.bytes();
    if (used >= ctx_.memoryBudget) {
      ctx_.data.evictUnused();
      ctx_.accel.purgeExpired();
    }
    auto built = std::make_unique<BuiltScene>(loadScene(desc, ctx_.data));
    if (ctx_.data.bytes() + ctx_.accel.bytes() > ctx_.memoryBudget) {
      built.reset();
      ctx_.data.evictUnused();
      ctx_.accel.purgeExpired();
      throw ProtocolError("over_budget", "the scene's data exceed the memory budget of " + formatBytes(ctx_.memoryBudget));
    }
    sendJson({{"type", "progress"},
              {"stage", "load"},
              {"fraction", 1.0},
              {"elapsed_ms", std::chrono::duration<double, std::milli>(Clock::now() - start).count()}});
    {
      std::lock_guard<std::mutex> lock(mutex_);
      play_.reset();
      pendingPlay_.reset();
    }
    stepRenderers_.clear();
    stepObject_ = -1;
    stepSliceRenderers_.clear();
    scene_ = std::move(built);
    pickLocators_.clear();
    ++descVersion_;
    rebuildRenderers();
    history_.clear();
    const int w = viewport ? (*viewport)[0] : scene_->desc.width;
    const int h = viewport ? (*viewport)[1] : scene_->desc.height;
    json opened = openedMessage(w, h);
    {
      // Ready before "opened" goes out: the client may send render_path at once.
      std::lock_guard<std::mutex> lock(mutex_);
      sceneReady_ = true;
      haveRendered_ = false;
      bricked_.clear();
      for (const DataSet& d : scene_->data)
        if (d.bricked && std::find(bricked_.begin(), bricked_.end(), d.bricked) == bricked_.end())
          bricked_.push_back(d.bricked);
      bricksWaiting_ = false;
      if (scene_->desc.screenInterpolation) stream_.screenInterpolation = *scene_->desc.screenInterpolation;
      opened["screen_interpolation"] = stream_.screenInterpolation;
    }
    sendJson(opened);
  } catch (const ProtocolError& e) {
    sendError(e.code(), e.what(), e.field(), "open");
  } catch (const BudgetError& e) {
    ctx_.data.evictUnused();
    sendError("over_budget", e.what(), "", "open");
  } catch (const Error& e) {
    sendError("load_failed", e.what(), "", "open");
  }
}

void Session::applyParams(const std::vector<json>& updates) {
  if (!scene_) return;
  ++descVersion_;
  SceneDesc backup = scene_->desc;
  try {
    bool stop = false;  // a new time step for the played object ends the playback
    bool objectParams = false, lights = false;
    for (const json& u : updates) {
      if (u.contains("lights")) {  // set_lights
        std::vector<Light> ls;
        const json holder = {{"lights", u["lights"]}};  // JsonObject keeps a pointer to it
        JsonObject wrap(holder, "");
        for (JsonObject& l : wrap.objects("lights", 8)) ls.push_back(parseLight(l));
        scene_->desc.lights = std::move(ls);
        lights = true;
        continue;
      }
      objectParams = true;
      const size_t object = u["object"].get<size_t>();
      if (object >= scene_->desc.objects.size())
        throw ProtocolError("invalid_field", "object: the scene has " + std::to_string(scene_->desc.objects.size()) +
                                                 " objects", "object");
      JsonObject p(u["params"], "");
      applyObjectParams(scene_->desc.objects[object], p);
      p.finish();
      if (int(object) == stepObject_ && u["params"].contains("time")) stop = true;
    }
    rebuildRenderers();
    if (stop) stopPlayback(true);
    if (stepObject_ >= 0) buildStepRenderers();  // the new parameters at every step
    if (lights) {
      json list = json::array();
      for (const Light& l : scene_->desc.lights) list.push_back(lightJson(l));
      sendJson({{"type", "lights"}, {"lights", list}});
    }
    if (objectParams) sendJson({{"type", "params"}, {"objects", nlohmann::json::array()}});
    std::lock_guard<std::mutex> lock(mutex_);
    // A new image of the current camera: within the budget first (a slider being dragged
    // is interaction too), else at full quality.
    if (stream_.budget.active()) paramsChanged_ = true;
    else fullRequested_ = true;
  } catch (const Error& e) {
    // Back to the parameters that worked; the client hears what was wrong.
    scene_->desc = backup;
    try {
      rebuildRenderers();
      if (stepObject_ >= 0) buildStepRenderers();
    } catch (const Error&) {
    }
    const auto* pe = dynamic_cast<const ProtocolError*>(&e);
    const bool wasLights = std::any_of(updates.begin(), updates.end(), [](const json& u) { return u.contains("lights"); });
    sendError(pe ? pe->code() : "invalid_params", e.what(), pe ? pe->field() : "", wasLights ? "set_lights" : "set_params");
  }
}

}  // namespace rs
