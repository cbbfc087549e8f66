// One WebSocket client of the render server: its requests, its scene, its outgoing messages.
//
// Thread contract:
//   - The libwebsockets service thread calls onText, popOutgoing, onWritten, onClosed.
//   - A render worker calls work() — never two workers at once for one session (the
//     Scheduler guarantees it) — and needsWork from any worker.
//   - Everything both sides touch is guarded by mutex_; the scene, tile history and frame
//     counter belong to the worker inside work().
// Requests are parsed and validated on the service thread (net/requests.h: errors are
// answered at once) and change the guarded state through changeState; slow work
// (loading, tree builds, rendering, encoding) happens in work(). The latest camera wins:
// a new camera replaces one not yet rendered. At most kMaxQueuedFrames frames wait in the
// outbox; a session whose client does not read is not rendered for, so memory stays bounded.
// Files: session.cpp (requests, the outbox, the worker), session_playback.cpp (time
// series), session_replies.cpp (opened, summary); replies.h builds the other answers.
#pragma once

#include <atomic>
#include <chrono>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "accel/accel_cache.h"
#include "accel/tet/tet_locator.h"
#include "data/data_cache.h"
#include "encode/depth_bound.h"
#include "encode/tile_codec.h"
#include "net/data_access.h"
#include "net/metrics.h"
#include "net/playback.h"
#include "net/requests.h"
#include "net/server_config.h"
#include "render/frame_budget.h"
#include "render/scene_builder.h"
#include "util/json_reader.h"
#include "util/version.h"

namespace rs {

inline constexpr size_t kWirePadding = 16;  // LWS_PRE: libwebsockets writes its header there

// What a session needs from the server.
struct ServerContext {
  const ServerConfig& config;
  const DataAccess& access;
  DataCache& data;
  AccelCache& accel;
  Metrics& metrics;
  std::function<void()> wakeNetwork;  // lws_cancel_service: outgoing messages are ready
  std::function<void()> wakeWorkers;  // the scheduler: a session may have work
  uint64_t memoryBudget = 0;
};

struct OutMessage {
  bool binary = false;
  std::vector<uint8_t> bytes;  // kWirePadding bytes of headroom, then the payload
  int64_t frame = -1;          // >= 0: belongs to this frame
  bool lastOfFrame = false;
  bool timed = false;          // lastOfFrame of a frame answering a camera message
  Clock::time_point requested; // when that camera message arrived
  size_t size() const { return bytes.size() - kWirePadding; }
};

class Session {
 public:
  static constexpr int kMaxQueuedFrames = 2;  // one being sent, one rendered ahead (2.5.3)

  Session(uint64_t id, ServerContext& context, std::string origin);
  uint64_t id() const { return id_; }

  // --- service thread ---
  void onText(const std::string& text);
  void onBinary(const std::string& bytes);  // the client's depth bound ("RSDB")
  void onTooLarge(size_t bytes);
  bool popOutgoing(OutMessage& m);
  void onWritten(const OutMessage& m);
  void onClosed();
  bool hasOutgoing() const;
  // Bytes of text messages queued and not yet sent (answers, errors, pongs). The server
  // stops reading from a client whose answers pile up (kMaxQueuedTextBytes): a client
  // that sends without reading is pushed back by TCP instead of buffered without bound.
  static constexpr size_t kMaxQueuedTextBytes = 1u << 20;
  size_t queuedTextBytes() const;

  // --- workers ---
  bool needsWork(Clock::time_point now, Clock::time_point& wakeAt) const;
  void work();

 private:
  // Service-thread helpers (mutex_ held by the caller where noted).
  // One handler per request type (net/requests.h); each changes the guarded state through
  // changeState or sends its answer.
  void handle(HelloRequest& r);
  void handle(PingRequest& r);
  void handle(OpenRequest& r);
  void handle(CameraRequest& r);
  void handle(ParamsRequest& r);
  void handle(StreamRequest& r);
  void handle(FrameRequest& r);
  void handle(PathRequest& r);
  void handle(SummaryRequest& r);
  void handle(PlayRequest& r);
  void handle(StatsRequest& r);
  void handle(TraceRequest& r);
  void handle(ParticlesRequest& r);
  void handle(PickRequest& r);
  void handle(SliceRequest& r);
  void handle(LightsRequest& r);
  // What a request needs before it may change the state: no_scene / no_camera otherwise.
  enum class StateNeeded { kNothing, kScene, kCamera };
  // Under mutex_: checks what is needed, runs change(), then wakes the workers.
  template <class Change>
  void changeState(StateNeeded needed, Change&& change);
  void sendJson(const nlohmann::json& j);  // takes mutex_
  void queueJsonLocked(const nlohmann::json& j);
  void sendError(const std::string& code, const std::string& message, const std::string& field,
                 const std::string& request);
  void sendErrorLocked(const std::string& code, const std::string& message, const std::string& field,
                       const std::string& request);

  // Worker helpers.
  void openScene(SceneDesc desc, std::optional<std::array<int, 2>> viewport);
  void applyParams(const std::vector<nlohmann::json>& updates);
  void rebuildRenderers();
  struct RenderedFrame {
    Frame frame;
    double encodeMs = 0.0;
    int missingBricks = 0;          // bricked objects: bricks the frame lacked
    uint64_t bricksGeneration = 0;  // the caches' generation its cuts saw
  };
  // Renders with the quality's renderers, encodes and queues the frame; extra keys go into
  // its header, then finish (if any) sees the frame and completes the header.
  RenderedFrame renderAndQueue(const Camera& camera, uint32_t seq, const FrameQuality& quality,
                               const nlohmann::json& extra, std::optional<Clock::time_point> requested,
                               const DepthBound* bound = nullptr,
                               const std::function<void(const Frame&, nlohmann::json&)>& finish = {},
                               bool cancellable = false, bool completeBricks = false);
  // The renderers of a frame of this quality: the scene's, the playing step's, or budget
  // variants (grey levels, pyramid levels; built on first use, kept until parameters change).
  std::vector<const ObjectRenderer*> objectsFor(const FrameQuality& quality, const Camera& camera);
  const ObjectRenderer* variantRenderer(size_t object, int pyramidLevel, int mipLevels);
  void prepareVariants();
  FrameBudget::Scene budgetSceneFor(const CameraRequest& cam) const;
  int pyramidLevelFor(size_t object, const CameraRequest& cam, double scale) const;
  void sendSummary(const SummaryRequest& r);
  void sendTracks(const TraceRequest& r);
  void sendParticles(const ParticlesRequest& r);
  void sendPick(const PickRequest& r);  // net/session_pick.cpp
  void sendSlice(const SliceRequest& r);  // net/session_pick.cpp
  // A JSON reply and the binary message that follows it, queued together (nothing between).
  void queueReplyWithBinary(const nlohmann::json& reply, std::vector<uint8_t> binary);
  void startPlayback(const PlayRequest& r);
  void stopPlayback(bool notify);
  void buildStepRenderers();
  // The grid that holds an object's time steps: its own, or a surface's color_data (null: none).
  std::shared_ptr<const Volume> timeVolume(size_t object) const;
  void checkBudgetForTrees(const SceneDesc& desc);
  nlohmann::json openedMessage(int width, int height) const;

  const uint64_t id_;
  ServerContext& ctx_;
  const std::string origin_;

  mutable std::mutex mutex_;  // guards the members down to "worker-only"
  std::deque<OutMessage> out_;
  size_t textBytes_ = 0;  // of the text messages in out_
  int framesQueued_ = 0;
  bool closed_ = false;
  bool helloDone_ = false;
  const TokenGrant* grant_ = nullptr;
  std::optional<std::pair<SceneDesc, std::optional<std::array<int, 2>>>> pendingOpen_;
  std::vector<nlohmann::json> pendingParams_;
  std::vector<SummaryRequest> pendingSummaries_;
  // Questions about the loaded scene answered by the worker, in arrival order.
  std::vector<std::variant<TraceRequest, ParticlesRequest, PickRequest, SliceRequest>> pendingTraces_;
  // Picks: the tet locators of the scene's meshes, built at the first pick that needs one, and
  // the reference objects of the scene's description as of descVersion_ (bumped whenever the
  // description changes: a scene, set_params, a played step), rebuilt when it moved on.
  std::map<const TetMesh*, std::shared_ptr<const TetLocator>> pickLocators_;
  std::vector<std::unique_ptr<ReferenceObject>> pickRefs_;
  uint64_t descVersion_ = 0, pickRefsVersion_ = ~uint64_t(0);
  std::shared_ptr<const DepthBound> bound_;  // the client's latest depth bound, if any
  std::optional<CameraRequest> camera_;
  Clock::time_point previousCameraAt_{};
  uint32_t renderedSeq_ = 0;
  // The rung of the last frame rendered (0: full quality) and the next refinement step of a
  // resting camera (render/frame_budget.h).
  static constexpr int kChooseRung = -1;       // work(): the budget picks
  static constexpr int kLegacyCoarseRung = 5;  // budget off: the fixed coarse frames (scale 2)
  static_assert(kBudgetScales[kLegacyCoarseRung] == 2.0);
  int renderedRung_ = 0;
  int shownRung_ = 0;  // the rung of the last frame queued (renderedRung_ is set before rendering)
  uint32_t shownSeq_ = 0;         // and its camera
  bool renderingCamera_ = false;  // a worker renders a frame of camera_ (or of the one before)
  int nextRefineRung_ = 0;
  bool paramsChanged_ = false;  // budget on: set_params renders a budget frame, then refines
  bool refining_ = false;  // a worker renders a refinement of a resting camera (cancellable)
  std::atomic<bool> cancelRender_{false};  // set by set_camera while refining_
  bool haveRendered_ = false;
  bool fullRequested_ = false;
  bool resendAll_ = false;
  bool resendEmpty_ = false;  // request_frame all: the empty tiles too
  std::optional<PathRequest> path_;
  std::optional<PlayRequest> pendingPlay_;
  std::optional<Playback> play_;
  // Encodings, progressive, screen interpolation and budget: the config's, then set_stream
  // (screen interpolation also from the opened scene).
  StreamState stream_;
  bool sceneReady_ = false;
  // Out-of-core objects (render/bricked_renderer.h): the scene's bricked data, and the camera
  // whose full frame lacked bricks with the caches' generation then; when a brick arrives the
  // frame is rendered again (at most every kBrickRefreshMs).
  std::vector<std::shared_ptr<const BrickedVolume>> bricked_;
  bool bricksWaiting_ = false;
  uint32_t bricksSeq_ = 0;
  uint64_t bricksGeneration_ = 0;
  static constexpr double kBrickRefreshMs = 100.0;
  uint64_t bricksGenerationLocked() const;
  bool opening_ = false;  // a worker is loading a scene (pendingOpen_ already taken)
  Clock::time_point lastRender_{};

  // worker-only
  std::unique_ptr<BuiltScene> scene_;
  // Budget-frame renderers by (object << 32 | pyramid level << 16 | MIP grey levels).
  std::map<uint64_t, std::unique_ptr<ObjectRenderer>> variantRenderers_;
  FrameBudget budgetModel_;
  // Budget frames of camera calibrationSeq_ by rung, compared with its full frame.
  std::map<int, Frame> calibrationFrames_;
  uint32_t calibrationSeq_ = 0;
  // While playing: the played object's renderer per time step (null outside the range);
  // their trees stay in the AccelCache while these hold them.
  std::vector<std::unique_ptr<ObjectRenderer>> stepRenderers_;
  std::map<int, std::unique_ptr<ObjectRenderer>> stepSliceRenderers_;  // its slices per step, as drawn
  int stepObject_ = -1;
  TileHistory history_;
  uint32_t frameId_ = 0;
};

}  // namespace rs
