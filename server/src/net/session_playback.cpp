// The session's time-series playback (thesis 3.14): a renderer per time step of the played
// object, built before the first frame within the memory budget; Playback (net/playback.h)
// says which step is due.
#include <algorithm>

#include "net/session.h"
#include "render/kernels/grid/grid_factory.h"
#include "render/kernels/grid/grid_object.h"
#include "util/format.h"

namespace rs {

using nlohmann::json;

std::shared_ptr<const Volume> Session::timeVolume(size_t object) const {
  const DataSet& d = scene_->data[object];
  if (d.volume) return d.volume;
  return d.surface ? scene_->colorData[object] : nullptr;
}

void Session::buildStepRenderers() {
  const size_t o = size_t(stepObject_);
  int first, last;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (!play_) return;
    first = play_->first;
    last = play_->last;
  }
  std::vector<std::unique_ptr<ObjectRenderer>> renderers(size_t(timeVolume(o)->timeSteps()));
  // The steps share what their kernel keeps across frames (casting: the mold's first pass).
  const auto share = makeStepShare(*scene_, o, scene_->desc.objects[o]);
  for (int k = first; k <= last; ++k) {
    ObjectDesc d = scene_->desc.objects[o];
    d.timeStep = k;
    renderers[size_t(k)] = makeObjectRenderer(*scene_, o, d, ctx_.accel, share);
  }
  stepRenderers_ = std::move(renderers);
  stepSliceRenderers_.clear();
}

void Session::stopPlayback(bool notify) {
  if (stepObject_ < 0) return;
  const int object = stepObject_;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    play_.reset();
  }
  stepRenderers_.clear();
  stepSliceRenderers_.clear();
  stepObject_ = -1;
  variantRenderers_.clear();  // they were made for the step before the playback
  // The scene's own renderer shows the step the playback stopped at (trees are cached).
  const ObjectDesc& d = scene_->desc.objects[size_t(object)];
  scene_->renderers[size_t(object)] = makeObjectRenderer(*scene_, size_t(object), d, ctx_.accel);
  if (notify)
    sendJson({{"type", "playing"}, {"object", object}, {"playing", false}, {"step", d.timeStep},
              {"steps", timeVolume(size_t(object))->timeSteps()}});
}

void Session::startPlayback(const PlayRequest& r) {
  auto fail = [&](const std::string& code, const std::string& message, const std::string& field) {
    sendError(code, message, field, "play");
  };
  if (r.object >= int(scene_->data.size()))
    return fail("invalid_field", "object: the scene has " + std::to_string(scene_->data.size()) + " objects", "object");
  const DataSet& data = scene_->data[size_t(r.object)];
  const std::shared_ptr<const Volume> volume = timeVolume(size_t(r.object));
  if (!volume || volume->timeSteps() < 2)
    return fail("invalid_params",
                "object " + std::to_string(r.object) +
                    " has no time steps to play (a grid with time steps is needed, or a surface's color_data with them)",
                "object");
  if (r.rate == 0.0) {
    if (stepObject_ >= 0) {
      stopPlayback(true);
    } else {
      const ObjectDesc& d = scene_->desc.objects[size_t(r.object)];
      sendJson({{"type", "playing"}, {"object", r.object}, {"playing", false}, {"step", d.timeStep},
                {"steps", volume->timeSteps()}});
    }
    return;
  }
  const int steps = volume->timeSteps();
  const int first = r.from.value_or(0), last = r.to.value_or(steps - 1);
  if (first >= steps) return fail("invalid_field", "from: the object has " + std::to_string(steps) + " time steps", "from");
  if (last >= steps) return fail("invalid_field", "to: the object has " + std::to_string(steps) + " time steps", "to");
  stopPlayback(false);
  ObjectDesc& desc = scene_->desc.objects[size_t(r.object)];
  // One tree per time step (thesis 3.14), built before the first frame.
  // Surfaces keep per step the casting mode's float copies and cell masks (about 8 bytes per
  // point and 9 per cell); the BVH is shared by every step.
  const uint64_t perStep = data.volume ? gridTreeBytesEstimate(*data.volume, desc)
                                       : uint64_t(volume->pointCount()) * 8 + uint64_t(volume->cellCount()) * 9;
  const uint64_t needed = perStep * uint64_t(last - first);
  const uint64_t used = ctx_.data.bytes() + ctx_.accel.bytes();
  if (used + needed > ctx_.memoryBudget)
    return fail("over_budget", "playing " + std::to_string(last - first + 1) + " time steps needs trees of about " +
                                   formatBytes(needed) + " more; with " + formatBytes(used) +
                                   " in use that exceeds the memory budget of " + formatBytes(ctx_.memoryBudget),
                "");
  Playback p;
  p.object = r.object;
  p.first = first;
  p.last = last;
  p.startStep = std::clamp(desc.timeStep, first, last);
  p.rate = r.rate;
  p.loop = r.loop;
  p.skip = r.skip;
  const size_t before = ctx_.accel.entries().size();
  const auto start = Clock::now();
  sendJson({{"type", "progress"}, {"stage", "build"}, {"fraction", 0.0}, {"message", "trees of every time step"}});
  try {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      play_ = p;  // buildStepRenderers reads the range
    }
    stepObject_ = r.object;
    buildStepRenderers();
  } catch (const Error& e) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      play_.reset();
    }
    stepRenderers_.clear();
    stepObject_ = -1;
    return fail("invalid_params", e.what(), "");
  }
  const double ms = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
  sendJson({{"type", "progress"}, {"stage", "build"}, {"fraction", 1.0}, {"elapsed_ms", ms},
            {"message", std::to_string(ctx_.accel.entries().size() - before) + " structures built"}});
  // Memory per step: the step's field and the trees its renderer uses.
  const FieldData& f = data.volume ? data.volume->fieldStep(desc.field, p.startStep)
                                   : volume->fieldStep(desc.tet.colorField, p.startStep);
  uint64_t accelPerStep = 0;
  {
    // Cache names end in "'<source>' field '<field>' step <k>" (render/kernels/grid/grid_factory.cpp).
    const std::string needle =
        "'" + volume->source + "' field '" + desc.field + "' step " + std::to_string(p.startStep);
    for (const AccelInfo& a : ctx_.accel.entries())
      if (a.name.size() >= needle.size() && a.name.compare(a.name.size() - needle.size(), needle.size(), needle) == 0)
        accelPerStep += a.bytes;
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    play_->started = Clock::now();
  }
  sendJson({{"type", "playing"},
            {"object", r.object},
            {"playing", true},
            {"rate", r.rate},
            {"loop", r.loop},
            {"skip", r.skip},
            {"from", first},
            {"to", last},
            {"step", p.startStep},
            {"steps", steps},
            {"data_bytes_per_step", f.bytes()},
            {"accel_bytes_per_step", accelPerStep}});
}

}  // namespace rs
